"""What bounds the predictor's ADE on a synthetic test split: the model beside the plan oracle.

Run: ``python benchmarks/predictor_ade_bound.py --model shipped --data MOTIONS.npz``. The dataset
must be the model's training dataset (same trial seeds): its test split (the model's split seed) is
scored, and the plan oracle's onset-delay prior is counted on the validation and calibration
trajectories only (:mod:`hrcplan.human.bounds`). Prints JSON on stdout: per window type (all, in
motion, onset, idle, all but onset) the windows, their share of the zero-velocity error and the
ADE (elbow + wrist) of the model's MC mean, of the reach oracle (the reach under way known, nothing
else), of the plan oracle and of the plan oracle that also knows the onset of a reach starting within
the lead-in (0.4 s) over zero velocity and over the better of zero and constant velocity;
and a line per type on stderr.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from hrcplan.errors import InputError
from hrcplan.human import bounds
from hrcplan.human.evaluation import baselines, predict_windows, reach_oracle, window_types
from hrcplan.human.motions import load_dataset, load_moves
from hrcplan.human.pipeline import EVAL_STRIDE as STRIDE, _synthetic_record
from hrcplan.human.predictor import load_model
from hrcplan.human.training import cut_windows, split
from hrcplan.io import console, emit_json

SAME_TRIALS = ("per_kind", "varied", "seed")  # what fixes a dataset's trial seeds
ORACLES = {"plan_oracle": 0, "plan_oracle_with_lead_in": bounds.LEAD_IN_STEPS}  # onsets known exactly this far ahead


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="shipped", help="'shipped' or a model folder")
    parser.add_argument("--data", required=True, type=Path, help="the model's training motion dataset (.npz)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    try:
        model = load_model(args.model)
        if not args.data.is_file():
            raise InputError("motion dataset not found", args.data)
        record, trained = _synthetic_record(args.data), [r for r in model.meta.get("synthetic", []) if r]
        if record is None or not trained or any(record[k] != trained[0][k] for k in SAME_TRIALS):
            raise InputError("not drawn with the trial seeds of the model's training dataset (its test split could "
                             "hold trained trials)", args.data)
        trajs, _ = load_dataset(args.data)
        moves = load_moves(args.data)
        if moves is None:
            raise InputError("no reach labels ('moving')", args.data)
    except InputError as exc:
        console.print(str(exc))
        sys.exit(2)
    parts = split(len(trajs), int(model.meta["split_seed"]))
    n, horizon = model.config.observed, model.config.predicted
    held = np.sort(np.concatenate([parts["val"], parts["calib"]]))
    clocks = [bounds.window_clock(moves[i], n, STRIDE, n + horizon) for i in held]
    under_way, delay, dwell = (np.concatenate(c) for c in zip(*clocks))
    prior = bounds.onset_prior(delay[~under_way], dwell[~under_way], horizon)
    test = np.sort(parts["test"])
    windows = cut_windows([trajs[i] for i in test], STRIDE)
    labels = cut_windows([moves[i] for i in test], STRIDE)
    obs, truth = windows[:, :n], windows[:, n:]
    base = baselines(obs, horizon)
    methods = {"model": predict_windows(model, obs, seed=args.seed)[0].mean(axis=1),
               "reach_oracle": reach_oracle(obs, truth, labels),
               **{name: bounds.plan_oracle_windows([trajs[i] for i in test], [moves[i] for i in test], n, horizon,
                                                   STRIDE, prior, exact) for name, exact in ORACLES.items()}, **base}
    ade = {k: bounds.ade(v, truth) for k, v in methods.items()}
    types = window_types(labels, n)
    subsets = {"all": np.ones(len(types), bool), **{t: types == t for t in ("in_motion", "onset", "idle")},
               "all_but_onset": types != "onset"}
    better = min(("zero_velocity", "constant_velocity"), key=lambda k: ade[k].sum())
    rows = {}
    for name, m in subsets.items():
        rows[name] = {"windows": int(m.sum()),
                      "share_of_zero_velocity_error": float(ade["zero_velocity"][m].sum() / ade["zero_velocity"].sum()),
                      **{f"{k}_ratio_to_zero_velocity": float(ade[k][m].sum() / ade["zero_velocity"][m].sum())
                         for k in ("model", "reach_oracle", *ORACLES)},
                      **{f"{k}_ratio_to_{better}": float(ade[k][m].sum() / ade[better][m].sum())
                         for k in ("model", "reach_oracle", *ORACLES)}}
        r = rows[name]
        console.print(f"{name} ({r['windows']} windows, {r['share_of_zero_velocity_error']:.0%} of the zero-velocity "
                      f"error): model {r['model_ratio_to_zero_velocity']:.3f}x, reach oracle "
                      f"{r['reach_oracle_ratio_to_zero_velocity']:.3f}x, plan oracle "
                      f"{r['plan_oracle_ratio_to_zero_velocity']:.3f}x (with the lead-in "
                      f"{r['plan_oracle_with_lead_in_ratio_to_zero_velocity']:.3f}x) zero velocity")
    emit_json({"schema": "hrcplan.bench.predictor_ade_bound/1", "model": args.model, "data": str(args.data),
               "seed": args.seed, "test_windows": len(windows), "better_baseline": better,
               "onset_prior_windows": int((~under_way).sum()), "dwell_edges_frames": list(bounds.DWELL_EDGES),
               "types": rows})


if __name__ == "__main__":
    main()
