"""The predictor's two workflows, each one library call for its command.

* :func:`train_predictor` — load the data, train (:mod:`hrcplan.human.training`), calibrate on the
  calibration split, score the test split of every motion dataset, any extra test files (e.g. CMU
  subjects never trained on) and the still-arm check; save the weights and the model card.
* :func:`evaluate_files` — score a model on any files: a motion dataset it was trained on by its
  test split only, a capture file it was never trained on by all its windows.

Both show a progress bar on stderr (rich) and return a JSON-able document.
"""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from hrcplan.errors import InputError
from hrcplan.human import evaluation, model_card, training
from hrcplan.human.motions import load_moves
from hrcplan.human.predictor import Predictor
from hrcplan.learning import file_record

EVAL_STRIDE = 10  # frames between evaluated windows (0.4 s)


def _progress(enabled: bool):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, \
        TimeRemainingColumn

    from hrcplan.io import console

    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(), TextColumn("windows"),
                    TimeElapsedColumn(), TimeRemainingColumn(), console=console, disable=not enabled)


def _plain(doc):
    """``doc`` without numpy arrays' bulk: arrays become lists (for checkpoints and JSON)."""
    if isinstance(doc, dict):
        return {k: _plain(v) for k, v in doc.items()}
    if isinstance(doc, (list, tuple)):
        return [_plain(v) for v in doc]
    if isinstance(doc, np.ndarray):
        return doc.tolist()
    if isinstance(doc, np.generic):
        return doc.item()
    return doc


def _score(predictor: Predictor, sets: dict[str, np.ndarray], seed: int, progress: bool,
           moving: dict[str, np.ndarray] | None = None) -> dict:
    """Scores of each named set of windows; ``moving``: reach labels (B, 100) of the sets that have them."""
    out, moving = {}, moving or {}
    with _progress(progress) as bar:
        for name, windows in sets.items():
            if not len(windows):
                continue
            task = bar.add_task(f"eval {name}", total=len(windows))
            out[name] = evaluation.evaluate_windows(predictor, windows, seed=seed, moving=moving.get(name),
                                                    advance=lambda n, t=task: bar.advance(t, n))
    return out


def train_predictor(data: list[Path], out: Path, settings: training.TrainSettings, command: str,
                    init: Predictor | None = None, init_name: str | None = None, rate_hz: float | None = None,
                    columns: list[int] | None = None, test: list[Path] | None = None,
                    progress: bool = True) -> dict:
    """Train, calibrate, evaluate and save a predictor to ``out`` (model.pt, model_card.md).

    ``test``: capture files never trained on (same ``rate_hz`` and ``columns``), scored for the card.
    """
    import torch

    trajs, sources, groups = training.load_training_data(data, rate_hz, columns)
    test = list(test or [])
    overlap = {file_record(p)["sha256"] for p in test} & {s["sha256"] for s in sources}
    if overlap:
        raise InputError("a --test file is also training data", key="--test")
    start = time.perf_counter()
    npz = sum(Path(p).suffix.lower() == ".npz" for p in data)
    result = training.train(trajs, settings, init, progress, groups, capture_group=npz)
    seconds = time.perf_counter() - start
    predictor, parts = result.predictor, result.parts
    calib = training.cut_windows([trajs[i] for i in parts["calib"]], EVAL_STRIDE)
    if not len(calib):
        raise InputError("no calibration windows: give more trajectories")
    with _progress(progress) as bar:
        task = bar.add_task("calibrate", total=len(calib))
        predictor.calibration = evaluation.calibrate(predictor, calib, seed=settings.seed,
                                                     advance=lambda n: bar.advance(task, n))
    sets, moving = {}, {}
    for path, source in zip(data, sources):
        members = [i for i in parts["test"] if groups[i] == source["group"]]
        name = f"test split of {source['file']}" if Path(source["file"]).suffix == ".npz" else "test split of the captures"
        sets[name] = training.cut_windows([trajs[i] for i in members], EVAL_STRIDE)
        moves = load_moves(path) if Path(path).suffix.lower() == ".npz" else None
        if moves is not None and members:
            first = int(np.flatnonzero(groups == source["group"])[0])
            moving[name] = training.cut_windows([moves[i - first] for i in members], EVAL_STRIDE)
    extra, extra_sources = [], []
    for path in test:
        found = training.load_file(Path(path), rate_hz, columns)
        extra += found
        extra_sources.append(file_record(path, trajectories=len(found)))
    if extra:
        sets["test files (never trained on)"] = training.cut_windows(extra, EVAL_STRIDE)
    scores = _score(predictor, sets, settings.seed, progress, moving)
    still = evaluation.still_arm(predictor, seed=settings.seed)
    first = next(iter(sets.values()))
    predictor.meta = _plain({
        "command": command, "seed": settings.seed, "split_seed": settings.seed, "data": sources,
        "test_files": extra_sources, "synthetic": [_synthetic_record(Path(p)) for p in data
                                                   if Path(p).suffix.lower() == ".npz"],
        "init": init_name, "settings": asdict(settings), "config": asdict(predictor.config),
        "parameters": sum(p.numel() for p in predictor.model.parameters()), "torch": str(torch.__version__),
        "best_epoch": result.fit.best_epoch, "history": result.fit.history, "training_time_s": seconds,
        "windows": {"calib": len(calib), **{k: len(v) for k, v in sets.items()}},
        "scores": {k: {"accuracy": v["accuracy"], "uncertainty": v["uncertainty"]} for k, v in scores.items()},
        "still_arm": still,
        "table_ii": evaluation.sampling_table(predictor, first[:200], seed=settings.seed) if len(first) else [],
    })
    out = Path(out)
    predictor.save(out)
    model_card.write(out, predictor.meta, predictor.calibration)
    return {"schema": "hrcplan.train.predictor/1", "out": str(out), "seed": settings.seed,
            "epochs_run": len(result.fit.history), "best_epoch": result.fit.best_epoch, "training_time_s": seconds,
            "trajectories": len(trajs), "windows": predictor.meta["windows"], "scores": predictor.meta["scores"],
            "still_arm": still, "calibration": {k: predictor.calibration[k] for k in ("level", "samples_k", "n")}}


def _synthetic_record(path: Path) -> dict | None:
    """The generator settings of a motion dataset, so that its test split can be rebuilt."""
    with np.load(path, allow_pickle=False) as f:
        if "per_kind" not in f:
            return None
        return {"file": path.name, "per_kind": int(f["per_kind"]), "seed": int(f["seed"]),
                "varied": int(f["varied"]) if "varied" in f else 0, "shoulder": f["shoulder"].tolist(),
                "upper_arm_length": float(f["upper_arm_length"]), "forearm_length": float(f["forearm_length"])}


def evaluate_files(predictor: Predictor, paths: list[Path] | None, rate_hz: float | None = None,
                   columns: list[int] | None = None, seed: int = 0, progress: bool = True) -> dict:
    """Score ``predictor`` on files (see :func:`hrcplan.human.evaluation.held_out_windows`), or with no
    files on the test split of its synthetic training dataset, rebuilt from the model's record.

    Returns ``data`` (per file: name, sha256, what was scored, windows), the scores of all windows
    together, the still-arm check and the calibration the model carries.
    """
    from hrcplan.human.motions import motion_dataset
    from hrcplan.human.training import cut_windows, load_file, split
    from hrcplan.workspace import HumanSpec, MotionSource

    windows, sources, moving = [], [], []
    if paths:
        for path in map(Path, paths):
            trajs = load_file(path, rate_hz, columns)
            record = file_record(path)
            found, part, used = evaluation.held_out_windows(predictor, path, trajs, record["sha256"], EVAL_STRIDE)
            sources.append({**record, "scored": part, "windows": len(found)})
            windows.append(found)
            moves = load_moves(path) if path.suffix.lower() == ".npz" else None
            moving.append(None if moves is None else cut_windows([moves[i] for i in used], EVAL_STRIDE))
    else:
        records = [r for r in predictor.meta.get("synthetic", []) if r]
        if not records:
            raise InputError("this model records no synthetic training dataset; give --data FILE", key="--data")
        for r in records:
            human = HumanSpec(shoulder=tuple(r["shoulder"]), upper_arm_length=r["upper_arm_length"],
                              forearm_length=r["forearm_length"], motion=MotionSource(synthetic="A"))
            made = motion_dataset(r["per_kind"], human, r["seed"], r["varied"])
            trajs = list(made["trajectories"])
            part = split(len(trajs), int(predictor.meta["split_seed"]))["test"]
            found = cut_windows([trajs[i] for i in part], EVAL_STRIDE)
            sources.append({"synthetic": r, "scored": "test split of the training dataset (rebuilt)",
                            "windows": len(found)})
            windows.append(found)
            moving.append(cut_windows([made["moving"][i] for i in part], EVAL_STRIDE))
    windows = np.concatenate(windows) if windows else np.empty((0, 100, 3, 3))
    if not len(windows):
        raise InputError("no windows of 4 s to score in the given files", key="--data")
    labelled = all(m is not None for m in moving) and len(moving) > 0
    scores = _score(predictor, {"data": windows}, seed, progress,
                    {"data": np.concatenate(moving)} if labelled else None)["data"]
    fig4 = scores.pop("fig4")
    cal = predictor.calibration
    return {"schema": "hrcplan.eval.predictor/1", "data": sources, "seed": seed, "windows": len(windows),
            **_plain(scores), "still_arm": evaluation.still_arm(predictor, seed=seed),
            "table_ii": evaluation.sampling_table(predictor, windows[:200], seed=seed),
            "calibration": None if cal is None else {k: cal[k] for k in ("level", "samples_k", "n", "variant")},
            "fig4": fig4}
