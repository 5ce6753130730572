import numpy as np
import pytest
import torch

from hrcplan.human import arm, evaluation, motions, training
from hrcplan.human.predictor import ArmLSTM, Predictor, PredictorConfig, load_shipped, mc_statistics

torch.set_num_threads(1)  # a shared 2-core machine: one thread is faster than two fighting


@pytest.fixture(scope="module")
def shipped():
    return load_shipped()


@pytest.fixture(scope="module")
def held_out_windows():
    """Trials the shipped model never saw (another generator seed), cut into 2 s + 2 s windows."""
    trajs = list(motions.motion_dataset(8, seed=12345)["trajectories"])
    return training.cut_windows(trajs, 20)


def _tiny_predictor(hidden=16):
    torch.manual_seed(0)
    norm = {"in_mean": np.zeros(6), "in_std": np.ones(6), "out_std": np.full(6, 0.1)}
    return Predictor(ArmLSTM(PredictorConfig(hidden=hidden)), norm)


def test_one_batched_pass_equals_per_sample_passes_with_the_same_masks():
    model = _tiny_predictor().model
    x = torch.randn(1, 50, 6)
    k = 7
    masks = model.sample_masks(k, torch.Generator().manual_seed(3))
    batched = model(x.repeat(k, 1, 1), masks)
    single = torch.cat([model(x, [m[i:i + 1] for m in masks]) for i in range(k)])
    torch.testing.assert_close(batched, single, rtol=1e-5, atol=1e-6)


def test_dropout_follows_every_layer_including_the_last():
    model = _tiny_predictor().model
    masks = model.sample_masks(2)
    assert len(masks) == 3 and masks[-1].shape == (2, 16)
    x = torch.randn(1, 50, 6)
    ones = [torch.ones_like(m[:1]) for m in masks]
    last_only = [*ones[:2], masks[-1][:1] * 0]  # dropping every unit of the last layer leaves the bias
    torch.testing.assert_close(model(x, last_only)[0].flatten(), model.head.bias.detach())


def test_sampling_is_stochastic_in_eval_mode_and_seeded():
    pred = _tiny_predictor()
    obs = motions.synthetic_motion("A", seed=0)[:50]
    a = pred.sample_bones(obs[None], 5, seed=1)
    assert not pred.model.training
    np.testing.assert_array_equal(a, pred.sample_bones(obs[None], 5, seed=1))
    assert np.abs(a - pred.sample_bones(obs[None], 5, seed=2)).max() > 0
    assert np.abs(a[0, 0] - a[0, 1]).max() > 0


def test_mc_statistics_is_eq_4():
    samples = np.random.default_rng(0).normal(size=(9, 50, 6))
    mean, var = mc_statistics(samples)
    np.testing.assert_allclose(mean, samples.mean(0))
    np.testing.assert_allclose(var, samples.var(0, ddof=1), atol=1e-12)


def test_prediction_keeps_anthropometric_lengths(shipped):
    obs = motions.synthetic_motion("B", seed=7)[50:100]
    p = shipped.predict(obs, samples=5, lengths=(0.31, 0.26))
    assert p.samples.shape == (5, 50, 6) and p.joints.shape == (5, 50, 3, 3)
    assert p.mean.shape == p.variance.shape == (50, 6) and p.std_m.shape == (50, 3)
    np.testing.assert_allclose(arm.bone_lengths(p.joints), np.broadcast_to([0.31, 0.26], (5, 50, 2)), atol=1e-6)


def test_shipped_samples_differ_and_spread_grows_with_horizon(shipped, held_out_windows):
    obs = held_out_windows[::4, :50]
    joints = evaluation.sample_joints(shipped, obs, 10, seed=0)  # (B, K, M, 3, 3)
    assert np.abs(joints[:, 0] - joints[:, 1]).max() > 1e-4
    std = np.sqrt(joints.var(axis=1, ddof=1).sum(-1)).mean(0)  # (M, 3)
    for j in (arm.ELBOW, arm.WRIST):
        assert std[-10:, j].mean() > 1.5 * std[:10, j].mean()


def test_shipped_beats_the_better_baseline_on_held_out_trials(shipped, held_out_windows):
    acc = evaluation.accuracy(shipped, held_out_windows, samples=5)
    assert acc["ade_ratio_to_best_baseline"] < 1.0
    lstm = acc["methods"]["lstm_mc_mean"]
    best = acc["methods"][acc["best_baseline"]]
    assert lstm["wrist"]["ade_m"] < best["wrist"]["ade_m"]


def test_save_and_load_round_trip(tmp_path):
    pred = _tiny_predictor()
    pred.meta = {"seed": 3}
    pred.save(tmp_path)
    back = Predictor.load(tmp_path)
    obs = motions.synthetic_motion("A", seed=1)[:50]
    np.testing.assert_array_equal(pred.sample_bones(obs[None], 3), back.sample_bones(obs[None], 3))
    assert back.meta == {"seed": 3}


def test_training_on_tiny_data_makes_the_loss_fall():
    trajs = list(motions.motion_dataset(3, seed=5)["trajectories"])
    settings = training.TrainSettings(epochs=6, hidden=16, windows_per_epoch=256, batch=32, patience=10, seed=1,
                                      lr=1e-2, augment=False)
    result = training.train(trajs, settings, progress=False)
    losses = [h["train_loss_m2"] for h in result.history]
    assert losses[-1] < 0.75 * losses[0]
    assert result.best_epoch >= 1


def test_split_is_70_15_15_seeded_and_disjoint():
    parts = training.split(240, seed=0)
    assert [len(parts[k]) for k in ("train", "val", "test")] == [168, 36, 36]
    assert len(set(np.concatenate(list(parts.values())))) == 240
    np.testing.assert_array_equal(parts["test"], training.split(240, seed=0)["test"])


def test_cleaning_removes_spikes_and_keeps_the_current_pose():
    from hrcplan.human.filtering import clean_observation

    obs = motions.synthetic_motion("A", seed=2)[100:150]
    noisy = obs.copy()
    noisy[20, 2] += [0.2, 0.0, 0.0]
    noisy[30:32, 1] = 0.0  # a dropped marker
    clean = clean_observation(noisy)
    assert np.abs(clean - obs).max() < 0.01
