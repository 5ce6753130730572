"""Group-conditional (Mondrian) calibration by motion state, and training that favours moving windows."""

import json
import math

import numpy as np
import pytest
import torch

from conftest import swinging_arms
from hrcplan.errors import InputError
from hrcplan.human import calibration, evaluation, motions, training
from hrcplan.human.predictor import (STATES, ArmLSTM, Predictor, PredictorConfig, combined_uncertainty, motion_state,
                                     recent_speed)

torch.set_num_threads(1)


def test_each_group_gets_its_own_finite_sample_quantile_and_small_groups_the_pooled_one():
    rng = np.random.default_rng(1)
    groups = np.array(["still"] * 40 + ["slow"] * 25 + ["moving"] * 10)  # 10 < 19: no finite 95 % quantile
    error = rng.exponential(size=(75, 4, 3)) * np.where(groups == "moving", 5.0, 1.0)[:, None, None]
    u = rng.uniform(0.5, 2.0, size=(75, 4, 3))
    got, pooled = calibration.calibrate_by_group(error, u, groups, STATES, 0.95)
    for name in ("still", "slow"):
        s = np.sort(error[groups == name] / u[groups == name], axis=0)
        n = len(s)
        np.testing.assert_array_equal(got[name], s[math.ceil((n + 1) * 0.95) - 1])
    np.testing.assert_array_equal(got["moving"], calibration.calibrate(error, u, 0.95))
    assert pooled == ["moving"]


def test_group_conditional_intervals_cover_every_group_where_pooled_ones_do_not():
    rng = np.random.default_rng(0)
    scale = {"still": 0.02, "slow": 0.05, "moving": 0.3}  # m: the error's spread in each state
    draw = lambda n: rng.choice(STATES, size=n, p=[0.5, 0.35, 0.15])  # noqa: E731
    cal_g, test_g = draw(20000), draw(30000)  # ~3000 moving calibration windows: coverage within ~0.4 %
    err = lambda g: np.array([scale[s] for s in g])[:, None, None] * rng.rayleigh(size=(len(g), 1, 1))  # noqa: E731
    cal_e, test_e = err(cal_g), err(test_g)
    ones = lambda e: np.ones_like(e)  # noqa: E731
    by_state, _ = calibration.calibrate_by_group(cal_e, ones(cal_e), cal_g, STATES, 0.95)
    pooled = calibration.calibrate(cal_e, ones(cal_e), 0.95)
    for s in STATES:
        m = test_g == s
        assert 0.94 <= calibration.coverage(test_e[m], by_state[s]).mean() <= 0.97
    assert calibration.coverage(test_e[test_g == "moving"], pooled).mean() < 0.8  # the pooled radius fails there
    assert by_state["still"].item() < 0.25 * pooled.item()  # and is far wider than a still arm needs


def _line(speed_m_s, frames=50):
    """Cleaned joints (1, N, 3, 3) of an arm whose joints all move at ``speed_m_s`` along x."""
    t = np.arange(frames) * motions.DT_S
    base = np.array([[0.0, 0.0, 1.4], [0.0, -0.1, 1.12], [0.25, -0.1, 1.0]])
    return (base[None] + speed_m_s * t[:, None, None] * np.array([1.0, 0.0, 0.0]))[None]


@pytest.mark.parametrize("speed, state", [(0.0, "still"), (0.02, "still"), (0.1, "slow"), (0.8, "moving")])
def test_motion_state_by_the_fastest_joints_recent_speed(speed, state):
    assert recent_speed(_line(speed))[0] == pytest.approx(speed)
    assert motion_state(_line(speed))[0] == state


def _calibrated_tiny_predictor():
    torch.manual_seed(0)
    model = ArmLSTM(PredictorConfig(hidden=8))
    for p in model.head.parameters():
        torch.nn.init.normal_(p, std=0.1)
    q = {name: np.full((50, 3), float(i + 1)).tolist() for i, name in enumerate(STATES)}
    cal = {"level": 0.95, "quantile": np.full((50, 3), 9.0).tolist(), "samples_k": 5, "n": 100,
           "variant": "combined_by_state", "variants": {},
           "states": {"edges_m_s": [0.05, 0.3], "quantile": q, "windows": {}, "pooled": []}}
    return Predictor(model, {}, cal)


def test_the_radius_predict_reports_is_the_quantile_of_the_observations_state(tmp_path):
    pred = _calibrated_tiny_predictor()
    pred.save(tmp_path)
    back = Predictor.load(tmp_path)
    for speed, factor, state in ((0.0, 1.0, "still"), (0.1, 2.0, "slow"), (0.8, 3.0, "moving")):
        p = back.predict(_line(speed)[0], samples=3, seed=1)
        np.testing.assert_allclose(p.radius_m, factor * combined_uncertainty(p.joints, p.sigma_m), rtol=1e-12)
        assert p.state == state
    back.calibration["variant"] = "combined"  # pooled: the states' quantiles are only reported
    p = back.predict(_line(0.8)[0], samples=3, seed=1)
    np.testing.assert_allclose(p.radius_m, 9.0 * combined_uncertainty(p.joints, p.sigma_m), rtol=1e-12)
    assert p.state == "moving"
    back.calibration.update(variant="combined_state_and_pooled", quantile=np.full((50, 3), 2.5).tolist())
    back.save(tmp_path / "larger")
    back = Predictor.load(tmp_path / "larger")
    for speed, factor in ((0.0, 2.5), (0.1, 2.5), (0.8, 3.0)):  # the larger of the state's and the pooled quantile
        p = back.predict(_line(speed)[0], samples=3, seed=1)
        np.testing.assert_allclose(p.radius_m, factor * combined_uncertainty(p.joints, p.sigma_m), rtol=1e-12)


@pytest.mark.parametrize("edit, message", [
    (lambda c: c["states"].update(edges_m_s=[0.3, 0.05]), "ascending"),
    (lambda c: c["states"]["quantile"].pop("slow"), "a quantile for each"),
    (lambda c: c["states"]["quantile"].update(moving=np.full((50, 3), -1.0).tolist()), "'moving' must be positive"),
    (lambda c: c.pop("states"), "variant must be"),
    (lambda c: c.update(variant="mc_dropout"), "variant must be"),
])
def test_bad_state_calibrations_are_refused_with_the_key(tmp_path, edit, message):
    pred = _calibrated_tiny_predictor()
    edit(pred.calibration)
    pred.save(tmp_path)
    with pytest.raises(InputError, match=message):
        Predictor.load(tmp_path)


def test_oversampling_gives_moving_windows_the_asked_share_and_keeps_their_relative_weights():
    still = np.repeat(_line(0.0), 30, axis=0)
    moving = np.repeat(_line(0.8), 10, axis=0)
    observed = np.concatenate([still, moving])
    weights = np.concatenate([np.full(30, 1.0), np.linspace(1.0, 2.0, 10)])
    weights /= weights.sum()
    out = training.oversample_motion(weights, observed, 0.6)
    assert out[30:].sum() == pytest.approx(0.6)
    np.testing.assert_allclose(out[30:] / out[30:].sum(), weights[30:] / weights[30:].sum())
    np.testing.assert_array_equal(training.oversample_motion(weights, observed, None), weights)



def test_training_with_moving_windows_oversampled_beats_zero_velocity_on_moving_windows():
    settings = training.TrainSettings(epochs=10, hidden=16, windows_per_epoch=256, batch=32, patience=10, seed=1,
                                      lr=5e-3, augment=False, motion_share=0.7)
    result = training.train(swinging_arms(12, seed=5, rest_first=True), settings, progress=False)
    held_out = training.cut_windows(swinging_arms(4, seed=99, rest_first=True), 5)
    moving = result.predictor.states(held_out[:, :50]) == "moving"
    assert moving.sum() >= 20
    acc = evaluation.evaluate_windows(result.predictor, held_out[moving], samples=3)["accuracy"]
    zero = acc["methods"]["zero_velocity"]["wrist"]["ade_m"]
    assert acc["methods"]["model_mc_mean"]["wrist"]["ade_m"] < 0.8 * zero


def test_train_calibration_recalibrates_by_state_and_keeps_the_weights(tmp_path):
    from typer.testing import CliRunner

    from hrcplan.cli import app

    run = lambda *a: CliRunner().invoke(app, [str(x) for x in a])  # noqa: E731
    data = tmp_path / "m.npz"
    assert run("dataset", "motions", "--out", data, "--per-kind", 4, "--varied", 16, "--seed", 2).exit_code == 0
    first = tmp_path / "first"
    res = run("train", "predictor", "--data", data, "--epochs", 1, "--windows-per-epoch", 64, "--hidden", 8,
              "--out", first, "--seed", 3)
    assert res.exit_code == 0, res.output
    again = tmp_path / "again"
    (tmp_path / "notes.txt").write_text("recalibrated\n\nby state\n")
    res = run("train", "calibration", "--model", first, "--data", data, "--out", again, "--notes", tmp_path / "notes.txt",
              "--radius", "state")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["schema"] == "hrcplan.train.calibration/1" and doc["calibration"]["variant"] == "combined_by_state"
    a, b = Predictor.load(first), Predictor.load(again)
    for k, v in a.model.state_dict().items():
        torch.testing.assert_close(v, b.model.state_dict()[k])
    assert set(b.calibration["states"]["quantile"]) == set(STATES)
    card = (again / "model_card.md").read_text()
    assert b.meta["notes"] == ["recalibrated", "by state"]
    assert "calibrated by: `" in card and "Calibrated radius by state" in card and "recalibrated" in card
    res = run("train", "calibration", "--model", again, "--data", data, "--out", tmp_path / "kept")  # the default
    assert res.exit_code == 0, res.output
    assert Predictor.load(tmp_path / "kept").by_state is True  # keeps the model's choice
    res = run("train", "calibration", "--model", again, "--data", data, "--out", tmp_path / "pooled", "--radius", "pooled")
    assert res.exit_code == 0, res.output
    assert Predictor.load(tmp_path / "pooled").by_state is False and b.by_state is True
    res = run("train", "calibration", "--model", again, "--data", data, "--out", tmp_path / "wide", "--radius", "wide")
    assert res.exit_code == 2 and "--radius" in res.stderr and not (tmp_path / "wide" / "model.pt").exists()
    assert Predictor.load(first).by_state is False
    res = run("train", "predictor", "--data", data, "--epochs", 1, "--windows-per-epoch", 64, "--init", again,
              "--out", tmp_path / "tuned", "--seed", 3)  # fine-tuning keeps the init's calibration variant
    assert res.exit_code == 0, res.output
    assert Predictor.load(tmp_path / "tuned").by_state is True
    other = tmp_path / "other.npz"
    assert run("dataset", "motions", "--out", other, "--per-kind", 2, "--seed", 9).exit_code == 0
    res = run("train", "calibration", "--model", first, "--data", other, "--out", tmp_path / "bad")
    assert res.exit_code == 2 and "trained on" in res.stderr and not (tmp_path / "bad" / "model.pt").exists()


def test_shipped_radius_covers_held_out_trials_in_every_motion_state():
    """Trials of another generator seed, never trained on: the pooled radius (shipped), the per-state
    one and their larger cover 90-100 % of each state's windows (about 95 % expected; 56-217
    windows a state)."""
    from hrcplan.human.predictor import load_shipped

    trajs = list(motions.motion_dataset(4, seed=12345, varied=24)["trajectories"])
    doc = evaluation.evaluate_windows(load_shipped(), training.cut_windows(trajs, 20), samples=5)
    for variant in ("combined", "combined_by_state", "combined_state_and_pooled"):
        by_state = doc["uncertainty"]["radius_by_group"][variant]["state"]
        assert set(by_state) == set(STATES)
        for row in by_state.values():
            assert row["windows"] >= 30 and 0.90 <= min(row["coverage"].values()) <= 1.0


def test_a_test_file_that_is_training_data_or_missing_is_refused_naming_it(tmp_path):
    """train predictor / train calibration: a --test file that is missing or is training data gives one
    line naming it, exit 2, and nothing written (recalibration refuses it before calibrating)."""
    from typer.testing import CliRunner

    from hrcplan.cli import app

    run = lambda *a: CliRunner().invoke(app, [str(x) for x in a])  # noqa: E731
    data = tmp_path / "m.npz"
    assert run("dataset", "motions", "--out", data, "--per-kind", 4, "--varied", 16, "--seed", 2).exit_code == 0
    missing = tmp_path / "nope.csv"
    res = run("train", "predictor", "--data", data, "--epochs", 1, "--windows-per-epoch", 64, "--hidden", 8,
              "--out", tmp_path / "never", "--test", missing)
    assert res.exit_code == 2 and "nope.csv" in res.stderr and "Traceback" not in res.output
    first = tmp_path / "first"
    assert run("train", "predictor", "--data", data, "--epochs", 1, "--windows-per-epoch", 64, "--hidden", 8,
               "--out", first, "--seed", 3).exit_code == 0
    res = run("train", "calibration", "--model", first, "--data", data, "--out", tmp_path / "bad", "--test", data)
    assert res.exit_code == 2 and "m.npz" in res.stderr and "--test" in res.stderr
    assert not (tmp_path / "bad" / "model.pt").exists()
