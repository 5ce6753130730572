"""benchmarks/predictor_test_splits.py --split selection: it scores only the held-out parts of training data."""

import importlib.util
from pathlib import Path

import numpy as np
import pytest

from hrcplan.errors import InputError
from hrcplan.human import motions, training
from hrcplan.human.predictor import ArmLSTM, Predictor, PredictorConfig
from hrcplan.learning import file_record

SPEC = importlib.util.spec_from_file_location(
    "predictor_test_splits", Path(__file__).resolve().parents[1] / "benchmarks" / "predictor_test_splits.py")
bench = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(bench)


def _captures(tmp_path, n):
    paths = []
    for i in range(n):
        paths.append(tmp_path / f"cap{i}.txt")
        np.savetxt(paths[-1], motions.synthetic_motion("AB"[i % 2], seed=40 + i).reshape(-1, 9))
    return paths


def _model(data: list[Path]) -> Predictor:
    return Predictor(ArmLSTM(PredictorConfig(hidden=8)), {"split_seed": 3, "data": [file_record(p) for p in data]})


def test_the_selection_split_scores_the_held_out_pieces_of_training_captures_only(tmp_path):
    paths = _captures(tmp_path, 5)
    trained = _model(paths)
    windows, sources = bench._selection_captures({"trained": trained, "fresh": _model([])}, paths, None)
    pieces = [p for path in paths for p in training.load_file(path)]
    parts = training.split(len(pieces), 3)
    held = np.sort(np.concatenate([parts["val"], parts["calib"]]))
    np.testing.assert_array_equal(windows, training.cut_windows([pieces[i] for i in held], bench.STRIDE))
    np.testing.assert_array_equal(sources, training.window_sources([pieces[i] for i in held], bench.STRIDE))
    # files no model trained on (a test set, such as CMU subjects 5 and 6) never choose weights
    with pytest.raises(InputError, match="no model was trained on the --files"):
        bench._selection_captures({"fresh": _model([])}, paths, None)
    # too few pieces: training kept them all (grouped_split), nothing is held out
    with pytest.raises(InputError, match="training held none out"):
        bench._selection_captures({"trained": _model(paths[:3])}, paths[:3], None)


def test_an_unreadable_motion_dataset_is_one_line_not_a_traceback(tmp_path):
    bad = tmp_path / "m.npz"
    bad.write_text("not a dataset")
    with pytest.raises(InputError, match="cannot read motion dataset"):
        bench._test_split(_model([]), "m", bad)
