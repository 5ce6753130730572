import json

import numpy as np
import pytest
from typer.testing import CliRunner

from conftest import DISASSEMBLY
from hrcplan.cli import app
from hrcplan.human import motions
from hrcplan.human.predictor import Predictor
from hrcplan.workspace import HumanSpec, MotionSource

runner = CliRunner()


def _run(*args):
    return runner.invoke(app, [str(a) for a in args])


@pytest.fixture
def capture(tmp_path):
    """A 100 Hz CSV capture with an extra time column first."""
    x = motions.resample(motions.synthetic_motion("B", seed=11), motions.RATE_HZ, 100.0)
    table = np.concatenate([np.arange(len(x))[:, None] / 100.0, x.reshape(len(x), 9)], axis=1)
    path = tmp_path / "capture.csv"
    np.savetxt(path, table, delimiter=",", header="t," + ",".join(f"j{i}" for i in range(9)), comments="")
    return path


def test_predict_motion_file_json_shape(capture, tmp_path):
    png = tmp_path / "p.png"
    res = _run("predict", "--motion", capture, "--rate", 100, "--columns", "1,2,3,4,5,6,7,8,9",
               "--at", 6.0, "--samples", 4, "--seed", 2, "--plot", png)
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["schema"] == "hrcplan.predict/1"
    assert doc["samples_k"] == 4 and doc["steps"] == 50 and doc["dt_s"] == pytest.approx(0.04)
    assert np.array(doc["mean"]).shape == (50, 3, 3)
    assert np.array(doc["std_m"]).shape == (50, 3)
    assert np.array(doc["interval_radius_m"]).shape == (50, 3) and doc["interval_level"] == 0.95
    assert np.array(doc["capsule_radius_m"]).shape == (50, 2) and doc["capsules"] == ["upper_arm", "forearm"]
    assert (np.array(doc["capsule_radius_m"]) >= np.array(doc["interval_radius_m"])[:, 1:] - 1e-12).all()
    assert doc["at_s"] == pytest.approx(6.0) and doc["inference_time_s"] > 0
    assert doc["lengths_m"]["upper_arm"] == pytest.approx(0.30)
    assert png.read_bytes()[:4] == b"\x89PNG"
    again = json.loads(_run("predict", "--motion", capture, "--rate", 100, "--columns", "1 2 3 4 5 6 7 8 9",
                            "--at", 6.0, "--samples", 4, "--seed", 2).stdout)
    assert again["mean"] == doc["mean"]


def test_predict_workspace(tmp_path):
    ws = tmp_path / "ws.yaml"
    ws.write_text("task: {start: [0, 0, 0, 0, 0, 0], goal: [0.1, 0, 0, 0, 0, 0]}\n"
                  "human:\n  shoulder: [0.8, 0.0, 0.4]\n  motion: {synthetic: A, seed: 3, at_s: 4.0}\n")
    res = _run("predict", ws, "--samples", 3)
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["workspace"] == str(ws) and np.array(doc["mean"]).shape == (50, 3, 3)
    human = HumanSpec(shoulder=(0.8, 0.0, 0.4), motion=MotionSource(synthetic="A", seed=3, at_s=4.0))
    np.testing.assert_allclose(doc["current_pose"], motions.current_pose(human))


@pytest.mark.parametrize("content, message", [
    ("1,2,3,4,5,6,7,8\n" * 60, "expected 9 columns"),
    ("0.1,0,0,0,0,-0.3,0,0,nan\n" * 60, "NaN"),
    ("0.1,0,0,0,0,-0.3,0,0,-0.55\n" * 20, "at least 2.00 s"),
    (b"\x00\xff\xfe binary", "cannot read"),
])
def test_bad_motion_files_exit_2_with_one_line(tmp_path, content, message):
    path = tmp_path / "bad.csv"
    path.write_bytes(content if isinstance(content, bytes) else content.encode())
    res = _run("predict", "--motion", path)
    assert res.exit_code == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and str(path) in lines[0]
    assert "Traceback" not in res.output and res.stdout == ""


def test_predict_needs_exactly_one_source(tmp_path):
    assert _run("predict").exit_code == 2
    assert _run("predict", "--motion", tmp_path / "missing.csv").exit_code == 2


def test_dataset_and_eval_on_a_capture_file(tmp_path, capture):
    data = tmp_path / "m.npz"
    res = _run("dataset", "motions", "--out", data, "--per-kind", 1, "--varied", 2, "--seed", 1)
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["trajectories"] == 4
    png = tmp_path / "fig4.png"
    res = _run("eval", "predictor", "--data", capture, "--rate", 100, "--columns", "1,2,3,4,5,6,7,8,9", "--plot", png)
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["schema"] == "hrcplan.eval.predictor/1" and doc["windows"] > 0
    assert doc["data"][0]["scored"].startswith("all windows") and len(doc["data"][0]["sha256"]) == 64
    assert set(doc["accuracy"]["methods"]) == {"model_mc_mean", "constant_velocity", "zero_velocity"}
    assert set(doc["uncertainty"]["variants"]) == {"mc_dropout", "heteroscedastic", "combined", "combined_by_state",
                                                   "combined_state_and_pooled"}
    assert 0.0 <= doc["uncertainty"]["variants"]["combined"]["coverage"]["wrist"] <= 1.0
    by_state = doc["uncertainty"]["radius_by_group"]["combined"]["state"]
    assert sum(v["windows"] for v in by_state.values()) == doc["windows"] and set(by_state) <= {"still", "slow", "moving"}
    assert max(r["wrist_drift_2s_m"] for r in doc["still_arm"]) <= 0.02
    assert png.exists() and "windows" in res.stderr  # the progress bar


def _captures(tmp_path, n=4):
    paths = []
    for i in range(n):
        x = motions.synthetic_motion("AB"[i % 2], seed=40 + i) + np.random.default_rng(i).normal(0, 0.005, (300, 3, 3))
        paths.append(tmp_path / f"cap{i}.txt")
        np.savetxt(paths[-1], x.reshape(300, 9))
    return paths


def test_train_predict_and_eval_a_new_model(tmp_path):
    data = tmp_path / "m.npz"
    assert _run("dataset", "motions", "--out", data, "--per-kind", 3, "--varied", 4, "--seed", 2).exit_code == 0
    paths = _captures(tmp_path)
    out = tmp_path / "model"
    (tmp_path / "notes.txt").write_text("why these weights\n\nand what was tried\n")
    res = _run("train", "predictor", "--data", data, *[a for p in paths[:3] for a in ("--data", p)],
               "--test", paths[3], "--epochs", 1, "--windows-per-epoch", 64, "--hidden", 8, "--out", out, "--seed", 3,
               "--notes", tmp_path / "notes.txt")
    assert res.exit_code == 0, res.output
    assert Predictor.load(out).meta["notes"] == ["why these weights", "and what was tried"]
    doc = json.loads(res.stdout)
    assert doc["schema"] == "hrcplan.train.predictor/1"
    assert doc["trajectories"] == 13 and (out / "model.pt").exists()
    card = (out / "model_card.md").read_text()
    assert "- seed: 3" in card and "m.npz" in card and "test files (never trained on)" in card
    assert "Accuracy by window type: test split of m.npz" in card  # the dataset carries reach labels
    assert "1000 draws of trajectories" in card and "95 % CI" in card  # r over all windows with its interval
    every = doc["scores"]["test split of m.npz"]["uncertainty"]["variants"]["combined"]
    lo, hi = every["pearson_r_all_windows_ci95"]["wrist"]
    assert lo - 1e-9 <= every["pearson_r_all_windows"]["wrist"] <= hi + 1e-9
    assert "by_window_type" not in doc["scores"]["test files (never trained on)"]["accuracy"]  # captures do not
    res = _run("predict", "--motion", paths[0], "--model", out)
    assert res.exit_code == 0, res.output
    res = _run("eval", "predictor", "--model", out, "--data", paths[0])
    assert res.exit_code == 2 and "trained on this capture file" in res.stderr and res.stdout == ""
    res = _run("eval", "predictor", "--model", out, "--data", data)
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["data"][0]["scored"] == "test split of the training dataset"
    by_type = json.loads(res.stdout)["accuracy"]["by_window_type"]
    assert by_type["all"]["reach_oracle_ratio_to_zero_velocity"] <= 1.0
    res = _run("eval", "predictor", "--model", out)  # the synthetic dataset rebuilt from the model's record
    assert res.exit_code == 0, res.output
    rebuilt = json.loads(res.stdout)
    assert rebuilt["windows"] == json.loads(_run("eval", "predictor", "--model", out, "--data", data).stdout)["windows"]
    assert {k: pytest.approx(v) for k, v in rebuilt["accuracy"]["by_window_type"].items()} == by_type


def test_train_calibration_calibrates_on_train_predictors_windows(tmp_path):
    """One calibration set: given the files train predictor was (a motion dataset and captures, in any
    order; the recorded --rate), train calibration reproduces its calibration, the captures' calibration
    pieces included; a training file left out or another --rate is refused naming it, nothing written."""
    data = tmp_path / "m.npz"
    assert _run("dataset", "motions", "--out", data, "--per-kind", 3, "--varied", 4, "--seed", 2).exit_code == 0
    caps = _captures(tmp_path)  # 4 trajectories: one of them is the captures' calibration piece
    first = tmp_path / "first"
    res = _run("train", "predictor", *[a for p in [data, *caps] for a in ("--data", p)], "--rate", 25, "--epochs", 1,
               "--windows-per-epoch", 64, "--hidden", 8, "--out", first, "--seed", 3)
    assert res.exit_code == 0, res.output
    trained = Predictor.load(first).calibration
    res = _run("train", "calibration", "--model", first, *[a for p in [*caps[::-1], data] for a in ("--data", p)],
               "--out", tmp_path / "again", "--seed", 3)
    assert res.exit_code == 0, res.output
    doc, again = json.loads(res.stdout), Predictor.load(tmp_path / "again").calibration
    assert again["n"] == trained["n"] == doc["windows"]["calib"] and "test split of the captures" in doc["windows"]
    np.testing.assert_allclose(again["quantile"], trained["quantile"], rtol=1e-6)
    for name, q in trained["variants"].items():
        np.testing.assert_allclose(again["variants"][name], q, rtol=1e-6)
    for state, q in trained["states"]["quantile"].items():
        np.testing.assert_allclose(again["states"]["quantile"][state], q, rtol=1e-6)
    res = _run("train", "calibration", "--model", first, "--data", data, "--out", tmp_path / "bad", "--seed", 3)
    assert res.exit_code == 2 and "cap0.txt" in res.stderr and "--data" in res.stderr
    res = _run("train", "calibration", "--model", first, *[a for p in [data, *caps] for a in ("--data", p)],
               "--rate", 50, "--out", tmp_path / "bad")
    assert res.exit_code == 2 and "--rate" in res.stderr and "Traceback" not in res.output
    res = _run("train", "calibration", "--model", first, *[a for p in [data, *caps, tmp_path / "gone.txt"]
                                                           for a in ("--data", p)], "--out", tmp_path / "bad")
    assert res.exit_code == 2 and "gone.txt" in res.stderr and "not found" in res.stderr  # not an internal error
    assert not (tmp_path / "bad" / "model.pt").exists()


def test_train_predictor_with_unreadable_notes_exits_2_before_training(tmp_path):
    data = tmp_path / "m.npz"
    assert _run("dataset", "motions", "--out", data, "--per-kind", 2, "--seed", 2).exit_code == 0
    res = _run("train", "predictor", "--data", data, "--out", tmp_path / "model", "--notes", tmp_path / "missing.txt")
    assert res.exit_code == 2 and "missing.txt" in res.stderr and "--notes" in res.stderr and res.stdout == ""
    assert not (tmp_path / "model" / "model.pt").exists()


def test_fine_tune_shipped_on_capture_files(tmp_path):
    paths = _captures(tmp_path)
    out = tmp_path / "tuned"
    args = [a for p in paths for a in ("--data", p)]
    res = _run("train", "predictor", *args, "--init", "shipped", "--epochs", 1, "--windows-per-epoch", 64,
               "--out", out, "--seed", 3)
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    assert doc["trajectories"] == 4 and (out / "model.pt").exists() and (out / "model_card.md").exists()
    res = _run("predict", "--motion", paths[0], "--model", out)
    assert res.exit_code == 0, res.output


def test_bad_checkpoint_exits_2_with_one_line(tmp_path, capture):
    bad = tmp_path / "model.pt"
    bad.write_bytes(b"garbage")
    res = _run("predict", "--motion", capture, "--rate", 100, "--columns", "1,2,3,4,5,6,7,8,9", "--model", bad)
    assert res.exit_code == 2 and len(res.stderr.strip().splitlines()) == 1 and str(bad) in res.stderr


def test_a_spike_in_the_last_frame_does_not_move_the_current_pose(tmp_path):
    """A 10 m capture spike in the last observed frame (issue 11): the current pose the robot avoids
    stays within a few centimetres of where the arm really is."""
    x = motions.synthetic_motion("A", seed=3)[:75]
    spiked = x.copy()
    spiked[-1, 2] += 10.0  # the wrist, 10 m off in every axis
    path = tmp_path / "spike.csv"
    np.savetxt(path, spiked.reshape(len(x), 9), delimiter=",")
    res = _run("predict", "--motion", path, "--rate", motions.RATE_HZ, "--samples", 2)
    assert res.exit_code == 0, res.stderr
    pose = np.array(json.loads(res.stdout)["current_pose"])
    assert np.linalg.norm(pose - x[-1], axis=-1).max() < 0.03


def _edited_shipped_model(tmp_path, edit) -> "Path":
    """A copy of the shipped checkpoint with ``edit(blob)`` applied."""
    import torch

    from hrcplan.human.predictor import CHECKPOINT, SHIPPED_DIR

    blob = torch.load(SHIPPED_DIR / CHECKPOINT, map_location="cpu", weights_only=True)
    edit(blob)
    path = tmp_path / "model.pt"
    torch.save(blob, path)
    return path


@pytest.mark.parametrize("what, edit", [
    ("dropout", lambda b: b["config"].update(dropout=2)),
    ("calibration", lambda b: b["meta"]["calibration"].update(quantile="wide")),
    ("not finite", lambda b: b["state_dict"]["in_std"].zero_()),
    ("path encoder", lambda b: b["config"].update(path_frames=20)),  # its weights are not in the file
])
def test_bad_model_files_exit_2_with_one_line(tmp_path, what, edit):
    """Model files that load but cannot predict (issue 11, item 7): one line, exit 2, never nulls."""
    model = _edited_shipped_model(tmp_path, edit)
    res = _run("predict", DISASSEMBLY, "--model", model, "--samples", 2)
    assert res.exit_code == 2, (what, res.exit_code, res.stdout[:200], res.stderr)
    assert len(res.stderr.strip().splitlines()) == 1 and res.stdout == ""


@pytest.mark.parametrize("option, value, message", [("--lr-schedule", "step", "expected plateau or cosine"),
                                                     ("--val-weights", "1,x", "numbers separated by commas"),
                                                     ("--val-weights", "1,-1", ">= 0"),
                                                     ("--val-weights", "1,2", "one weight per split group")])
def test_bad_training_schedule_options_exit_2_with_one_line(tmp_path, option, value, message):
    data = tmp_path / "m.npz"
    assert _run("dataset", "motions", "--out", data, "--per-kind", 2, "--seed", 2).exit_code == 0
    res = _run("train", "predictor", "--data", data, "--out", tmp_path / "model", "--epochs", 1, option, value)
    assert res.exit_code == 2 and message in res.stderr and option in res.stderr, res.output
    assert len(res.stderr.strip().splitlines()) == 1 and not (tmp_path / "model" / "model.pt").exists()


def test_fine_tuning_with_another_path_encoder_than_the_inits_exits_2(tmp_path):
    from hrcplan.human.predictor import ArmLSTM, PredictorConfig

    Predictor(ArmLSTM(PredictorConfig(hidden=8, path_frames=10))).save(tmp_path / "init")
    data = tmp_path / "m.npz"
    assert _run("dataset", "motions", "--out", data, "--per-kind", 2, "--seed", 2).exit_code == 0
    res = _run("train", "predictor", "--data", data, "--out", tmp_path / "model", "--init", tmp_path / "init",
               "--path-frames", 12, "--epochs", 1)
    assert res.exit_code == 2 and res.stdout == "" and len(res.stderr.strip().splitlines()) == 1
    assert "--path-frames" in res.stderr and "reads 10 frames, not 12" in res.stderr
    assert not (tmp_path / "model" / "model.pt").exists()
