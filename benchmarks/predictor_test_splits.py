"""Predictors side by side on the test splits of several motion datasets (e.g. two generator versions)
and on capture files.

Run: ``python benchmarks/predictor_test_splits.py --model shipped --model DIR --data OLD.npz --data NEW.npz
[--files F... --rate HZ]``. Each dataset must be drawn with the same trial seeds (``dataset motions``
with the same ``--per-kind``, ``--varied`` and ``--seed``) as every model's training dataset, so that
its test split (rebuilt with the model's split seed) holds only trials no model trained on, whatever
generator drew them; capture files (``--files``, scored by all their windows together) must be
none of the models' training files. Prints JSON on stdout (per model and set: the ADE ratio to the
better baseline, per window type, Pearson r of each uncertainty variant (over the sampled poses, and
over all windows with a bootstrap 95 % interval over trajectories), coverage; for every model
after the first, the difference of its ADE ratio to the first model's with a paired bootstrap 95 %
interval over windows) and a line per result on stderr.

``--split selection`` scores the held-out parts of the TRAINING data instead, to choose between
candidate weights without touching a test set: the validation and calibration trajectories of each
``--data`` dataset and, for ``--files``, the validation and calibration pieces of the training
capture files (e.g. CMU subjects 1 and 2, never 5 and 6), split as ``train predictor`` splits them
(the files in the order the models were trained on them, all models with one split seed). A
model that trained on capture files must have trained on exactly these, in this order; one that
trained on none of them sees all of them for the first time. Coverage there is not a test: the
calibration trajectories set the radius.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from hrcplan.errors import InputError
from hrcplan.human.arm import ELBOW, WRIST
from hrcplan.human.evaluation import baselines, evaluate_windows, predict_windows
from hrcplan.human.motions import OBSERVED_STEPS, load_dataset, load_moves
from hrcplan.human.pipeline import EVAL_STRIDE as STRIDE, _synthetic_record  # stride: as in the model card
from hrcplan.human.predictor import Predictor, load_model
from hrcplan.human.training import cut_windows, distinct_sources, load_file, split, window_sources
from hrcplan.io import console, emit_json
from hrcplan.learning import file_record

HELD_OUT = ("val", "calib")  # the parts of a training dataset the selection split scores
SAME_TRIALS = ("per_kind", "varied", "seed")  # what fixes a dataset's trial seeds


def _test_split(predictor: Predictor, name: str, path: Path, parts: tuple[str, ...] = ("test",)
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Windows (B, 100, 3, 3), reach labels (B, 100) and source trajectories (B,) of the ``parts`` (default the test split) of
    ``path``; InputError if the dataset's trials are not those the model's training dataset was drawn with."""
    if not path.is_file():
        raise InputError("motion dataset not found", path)
    record, trained = _synthetic_record(path), [r for r in predictor.meta.get("synthetic", []) if r]
    if record is None or not trained or any(record[k] != trained[0][k] for k in SAME_TRIALS):
        raise InputError(f"not drawn with the trial seeds of model {name}'s training dataset "
                         f"({', '.join(f'{k} {trained[0][k]}' for k in SAME_TRIALS) if trained else 'none recorded'})",
                         path)
    trajs, _ = load_dataset(path)
    moves = load_moves(path)
    if moves is None:
        raise InputError("no reach labels ('moving')", path)
    split_parts = split(len(trajs), int(predictor.meta["split_seed"]))
    part = np.sort(np.concatenate([split_parts[p] for p in parts]))
    return (cut_windows([trajs[i] for i in part], STRIDE), cut_windows([moves[i] for i in part], STRIDE),
            window_sources([trajs[i] for i in part], STRIDE))


def _capture_windows(models: dict[str, Predictor], paths: list[Path], rate_hz: float | None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """All windows (B, 100, 3, 3) of capture files no model trained on and the piece (B,) each is cut
    from; InputError naming the first file that a model trained on."""
    windows, pieces = [], []
    for path in paths:
        sha = file_record(path)["sha256"]
        for name, predictor in models.items():
            if any(src.get("sha256") == sha for src in predictor.meta.get("data", [])):
                raise InputError(f"model {name} was trained on this file", path)
        trajs = load_file(path, rate_hz)
        windows.append(cut_windows(trajs, STRIDE))
        pieces.append(window_sources(trajs, STRIDE))
    return np.concatenate(windows), distinct_sources(pieces)


def _selection_captures(models: dict[str, Predictor], paths: list[Path], rate_hz: float | None
                        ) -> tuple[np.ndarray, np.ndarray]:
    """Windows (B, 100, 3, 3) and their source pieces (B,) of the validation and calibration pieces of the training capture files
    ``paths``, split as training splits them; InputError if a model trained on other capture files,
    on these in another order or with another split seed, if no model trained on them (their pieces
    are then no training data's held-out part: files never trained on, such as CMU 5/6, are a test
    set) or if there are too few pieces for training to have held any out."""
    shas = [file_record(path)["sha256"] for path in paths]
    seeds = {int(p.meta["split_seed"]) for p in models.values()}
    if len(seeds) != 1:
        raise InputError(f"the models were split with different seeds {sorted(seeds)}: no common selection split")
    trained_on = []
    for name, predictor in models.items():
        trained = [src["sha256"] for src in predictor.meta.get("data", []) if not src["file"].endswith(".npz")]
        if trained and trained != shas:
            raise InputError(f"model {name} was trained on other capture files (or in another order) than --files")
        trained_on += [name] if trained else []
    if not trained_on:
        raise InputError("no model was trained on the --files: with --split selection they must be training capture "
                         "files (files never trained on are a test set)", key="--files")
    pieces = [piece for path in paths for piece in load_file(path, rate_hz)]
    if len(pieces) < 4:  # training kept a group this small whole (grouped_split): nothing was held out
        raise InputError(f"{len(pieces)} capture pieces: training held none out, no selection split", key="--files")
    part = split(len(pieces), seeds.pop())
    held = np.sort(np.concatenate([part[p] for p in HELD_OUT]))
    return cut_windows([pieces[i] for i in held], STRIDE), window_sources([pieces[i] for i in held], STRIDE)


def _paired_difference(a: np.ndarray, b: np.ndarray, base: np.ndarray, seed: int, draws: int = 2000) -> dict:
    """ADE ratio of ``b`` minus that of ``a`` (per-window ADE (B,), m, over the baseline's ``base``),
    with a paired bootstrap 95 % interval over windows."""
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, len(a), (draws, len(a)))
    diff = (b[idx].sum(1) - a[idx].sum(1)) / base[idx].sum(1)
    return {"difference": float((b.sum() - a.sum()) / base.sum()),
            "ci95": [float(np.quantile(diff, 0.025)), float(np.quantile(diff, 0.975))]}


def _window_ade(mean: np.ndarray, windows: np.ndarray) -> np.ndarray:
    """Elbow + wrist ADE (B,), m, of predictions (B, M, 3, 3) against the windows' truth."""
    error = np.linalg.norm(mean - windows[:, -mean.shape[1]:], axis=-1)
    return error[..., [ELBOW, WRIST]].mean(axis=1).sum(axis=-1)


def _summary(scores: dict) -> dict:
    acc, unc = scores["accuracy"], scores["uncertainty"]
    return {"windows": acc["windows"], "ade_ratio_to_best_baseline": acc["ade_ratio_to_best_baseline"],
            "best_baseline": acc["best_baseline"], "per_joint": acc["ade_ratio_to_best_baseline_per_joint"],
            "by_window_type": acc.get("by_window_type"),
            "pearson_r": {v: {"poses": s["pearson_r"], "all_windows": s.get("pearson_r_all_windows"),
                              "all_windows_ci95": s.get("pearson_r_all_windows_ci95")}
                          for v, s in unc["variants"].items()},
            "coverage": {v: s.get("coverage") for v, s in unc["variants"].items()},
            "pearson_r_of_state_mean_error": unc.get("pearson_r_of_state_mean_error")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", action="append", required=True, help="'shipped' or a model folder; repeatable")
    parser.add_argument("--data", action="append", required=True, type=Path, help="motion dataset .npz; repeatable")
    parser.add_argument("--files", nargs="*", type=Path, default=[], help="capture files never trained on")
    parser.add_argument("--rate", type=float, default=None, help="sampling rate of the capture files, Hz")
    parser.add_argument("--split", choices=("test", "selection"), default="test",
                        help="the test splits, or the held-out parts of the training data (to choose weights)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    selection = args.split == "selection"
    try:
        models = {name: load_model(name) for name in args.model}
        parts = HELD_OUT if selection else ("test",)
        sets = {(m, str(p)): _test_split(models[m], m, p, parts) for m in models for p in args.data}
        if args.files:
            windows, pieces = (_selection_captures(models, args.files, args.rate) if selection
                               else _capture_windows(models, args.files, args.rate))
            files = (windows, None, pieces)
            sets.update({(m, f"{len(args.files)} capture files"): files for m in models})
    except InputError as exc:
        console.print(str(exc))
        sys.exit(2)
    results, ades = [], {}
    for (name, data), (windows, moving, pieces) in sets.items():
        scores = evaluate_windows(models[name], windows, seed=args.seed, moving=moving, groups=pieces)
        s = _summary(scores)
        mean = predict_windows(models[name], windows[:, :OBSERVED_STEPS], seed=args.seed)[0].mean(axis=1)
        best = baselines(windows[:, :OBSERVED_STEPS], windows.shape[1] - OBSERVED_STEPS)[s["best_baseline"]]
        ades[name, data] = (_window_ade(mean, windows), _window_ade(best, windows))
        first = ades.get((args.model[0], data))
        if name != args.model[0] and first is not None:
            s["minus_first_model"] = _paired_difference(first[0], ades[name, data][0], first[1], args.seed)
        results.append({"model": name, "data": data, **s})
        r, every, ci = (s["pearson_r"]["combined"][k] for k in ("poses", "all_windows", "all_windows_ci95"))
        console.print(f"{name} on {Path(data).name} ({args.split}): ADE {s['ade_ratio_to_best_baseline']:.3f}x "
                      f"{s['best_baseline']}, r combined elbow {r['elbow']:.3f} wrist {r['wrist']:.3f} "
                      f"(all windows {every['elbow']:.3f} [{ci['elbow'][0]:.3f}, {ci['elbow'][1]:.3f}] / "
                      f"{every['wrist']:.3f} [{ci['wrist'][0]:.3f}, {ci['wrist'][1]:.3f}])"
                      + "".join(f", {k} {v['model_ratio_to_zero_velocity']:.3f}x"
                                for k, v in (s["by_window_type"] or {}).items())
                      + (" (minus {}: {difference:+.4f}, 95 % [{ci95[0]:+.4f}, {ci95[1]:+.4f}])".format(
                          args.model[0], **s["minus_first_model"]) if "minus_first_model" in s else ""))
    emit_json({"schema": "hrcplan.bench.predictor_test_splits/1", "split": args.split, "seed": args.seed,
               "results": results})


if __name__ == "__main__":
    main()
