"""The person's arm: kinematics (arm), motions (motions), cleaning (filtering), the MC-dropout LSTM
predictor (predictor), its training (training), studies (evaluation), pictures (plotting) and model card."""
