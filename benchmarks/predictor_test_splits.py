"""Predictors side by side on the test splits of several motion datasets (e.g. two generator versions).

Run: ``python benchmarks/predictor_test_splits.py --model shipped --model DIR --data OLD.npz --data NEW.npz``.
Each dataset must be drawn with the same trial seeds (``dataset motions`` with the same
``--per-kind``, ``--varied`` and ``--seed``) as every model's training dataset, so that its test split
(rebuilt with the model's split seed) holds only trials no model trained on, whatever generator
drew them. Prints JSON on stdout (per model and dataset: the ADE ratio to the better baseline, per
window type, Pearson r of each uncertainty variant, coverage) and a table on stderr.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from hrcplan.errors import InputError
from hrcplan.human.evaluation import evaluate_windows
from hrcplan.human.motions import load_dataset, load_moves
from hrcplan.human.pipeline import EVAL_STRIDE as STRIDE, _synthetic_record  # stride: as in the model card
from hrcplan.human.predictor import Predictor, load_model
from hrcplan.human.training import cut_windows, split
from hrcplan.io import console, emit_json

SAME_TRIALS = ("per_kind", "varied", "seed")  # what fixes a dataset's trial seeds


def _test_split(predictor: Predictor, name: str, path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Windows (B, 100, 3, 3) and reach labels (B, 100) of the test split of ``path``; InputError if the
    dataset's trials are not those the model's training dataset was drawn with."""
    record, trained = _synthetic_record(path), [r for r in predictor.meta.get("synthetic", []) if r]
    if record is None or not trained or any(record[k] != trained[0][k] for k in SAME_TRIALS):
        raise InputError(f"not drawn with the trial seeds of model {name}'s training dataset "
                         f"({', '.join(f'{k} {trained[0][k]}' for k in SAME_TRIALS) if trained else 'none recorded'})",
                         path)
    trajs, _ = load_dataset(path)
    moves = load_moves(path)
    if moves is None:
        raise InputError("no reach labels ('moving')", path)
    part = split(len(trajs), int(predictor.meta["split_seed"]))["test"]
    return cut_windows([trajs[i] for i in part], STRIDE), cut_windows([moves[i] for i in part], STRIDE)


def _summary(scores: dict) -> dict:
    acc, unc = scores["accuracy"], scores["uncertainty"]
    return {"windows": acc["windows"], "ade_ratio_to_best_baseline": acc["ade_ratio_to_best_baseline"],
            "best_baseline": acc["best_baseline"], "per_joint": acc["ade_ratio_to_best_baseline_per_joint"],
            "by_window_type": acc["by_window_type"],
            "pearson_r": {v: {"poses": s["pearson_r"], "all_windows": s.get("pearson_r_all_windows")}
                          for v, s in unc["variants"].items()},
            "coverage": {v: s.get("coverage") for v, s in unc["variants"].items()},
            "pearson_r_of_state_mean_error": unc["pearson_r_of_state_mean_error"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", action="append", required=True, help="'shipped' or a model folder; repeatable")
    parser.add_argument("--data", action="append", required=True, type=Path, help="motion dataset .npz; repeatable")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    try:
        models = {name: load_model(name) for name in args.model}
        sets = {(m, str(p)): _test_split(models[m], m, p) for m in models for p in args.data}
    except InputError as exc:
        console.print(str(exc))
        sys.exit(2)
    results = []
    for (name, data), (windows, moving) in sets.items():
        s = _summary(evaluate_windows(models[name], windows, seed=args.seed, moving=moving))
        results.append({"model": name, "data": data, **s})
        r = s["pearson_r"]["combined"]["poses"]
        console.print(f"{name} on {Path(data).name}: ADE {s['ade_ratio_to_best_baseline']:.3f}x "
                      f"{s['best_baseline']}, r combined elbow {r['elbow']:.3f} wrist {r['wrist']:.3f}, "
                      + ", ".join(f"{k} {v['model_ratio_to_zero_velocity']:.3f}x"
                                  for k, v in s["by_window_type"].items()))
    emit_json({"schema": "hrcplan.bench.predictor_test_splits/1", "seed": args.seed, "results": results})


if __name__ == "__main__":
    main()
