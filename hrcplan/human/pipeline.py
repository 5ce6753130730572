"""The predictor's workflows, each one library call for its command.

* :func:`motion_dataset_file` — write a synthetic motion dataset (``dataset motions``).
* :func:`train_predictor` — load the data, train (:mod:`hrcplan.human.training`), calibrate on the
  calibration split, score the test split of every motion dataset, any extra test files (e.g. CMU
  subjects never trained on) and the still-arm check; save the weights and the model card.
* :func:`recalibrate_predictor` — re-calibrate trained weights on the calibration split of their
  training files, the same windows as ``train predictor`` calibrated on (:func:`_held_out`), by
  motion state or pooled, re-score them and rewrite the model card (``train calibration``).
* :func:`predict_document` — predict the arm after an observation from a workspace or a captured
  motion file (``predict``).
* :func:`evaluate_files` — score a model on any files: a motion dataset it was trained on by its
  test split only, a capture file it was never trained on by all its windows (``eval predictor``).

Training and evaluation show a progress bar on stderr (rich); each returns a JSON-able document.
"""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hrcplan.errors import InputError
from hrcplan.human import evaluation, model_card, training
from hrcplan.human.motions import RATE_HZ, load_moves
from hrcplan.human.predictor import Predictor
from hrcplan.learning import file_record

if TYPE_CHECKING:
    from hrcplan.workspace import HumanSpec, Workspace

EVAL_STRIDE = 10  # frames between evaluated windows (0.4 s)


def _progress(enabled: bool, unit: str = "windows"):
    from hrcplan.io import progress_bar

    return progress_bar("{task.description}", unit, elapsed=True, enabled=enabled)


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
           moving: dict[str, np.ndarray] | None = None, sources: dict[str, np.ndarray] | None = None) -> dict:
    """Scores of each named set of windows; ``moving``: reach labels (B, 100) of the sets that have them;
    ``sources``: the trajectory (B,) each window is cut from (what r's bootstrap interval resamples)."""
    out, moving, sources = {}, moving or {}, sources or {}
    with _progress(progress) as bar:
        for name, windows in sets.items():
            if not len(windows):
                continue
            task = bar.add_task(f"eval {name}", total=len(windows))
            out[name] = evaluation.evaluate_windows(predictor, windows, seed=seed, moving=moving.get(name),
                                                    groups=sources.get(name), advance=lambda n, t=task: bar.advance(t, n))
    return out


def _calibrated(predictor: Predictor, calib: np.ndarray, seed: int, progress: bool, variant: str) -> dict:
    """The predictor's split-conformal calibration on the windows ``calib``, with a progress bar."""
    with _progress(progress) as bar:
        task = bar.add_task("calibrate", total=len(calib))
        return evaluation.calibrate(predictor, calib, seed=seed, advance=lambda n: bar.advance(task, n),
                                    variant=variant)


def _calibration_summary(cal: dict) -> dict:
    """What a document reports of a calibration: level, samples, windows, variant and (if per motion
    state) the states' speed edges, window counts and the states that took the pooled quantile."""
    out = {k: cal[k] for k in ("level", "samples_k", "n", "variant")}
    if cal.get("states"):
        out["states"] = {k: cal["states"][k] for k in ("edges_m_s", "windows", "pooled")}
    return out


def _test_files(paths: list[Path] | None, rate_hz: float | None, columns: list[int] | None, trained: set[str]
                ) -> tuple[list[np.ndarray], list[dict]]:
    """The trajectories of the ``--test`` capture files and a record of each; InputError naming the
    first that cannot be read or whose sha256 is one of the ``trained`` files'."""
    extra, records = [], []
    for path in paths or []:
        found = training.load_file(Path(path), rate_hz, columns)
        record = file_record(path, trajectories=len(found))
        if record["sha256"] in trained:
            raise InputError("this --test file is training data of the model", path, "--test")
        extra += found
        records.append(record)
    return extra, records


def train_predictor(data: list[Path], out: Path, settings: training.TrainSettings, command: str,
                    init: Predictor | None = None, init_name: str | None = None, rate_hz: float | None = None,
                    columns: list[int] | None = None, test: list[Path] | None = None,
                    progress: bool = True, variant: str = "combined", notes: list[str] | None = None) -> dict:
    """Train, calibrate, evaluate and save a predictor to ``out`` (model.pt, model_card.md).

    ``test``: capture files never trained on (same ``rate_hz`` and ``columns``), scored for the card.
    ``variant``: the calibration variant the radius uses (:data:`~hrcplan.human.predictor.RADIUS_VARIANTS`:
    the pooled quantile, the observation's motion state's, or the larger of the two).
    ``notes``: lines for the card's notes.
    """
    import torch

    trajs, sources, groups = training.load_training_data(data, rate_hz, columns)
    extra, extra_sources = _test_files(test, rate_hz, columns, {s["sha256"] for s in sources})
    start = time.perf_counter()
    npz = sum(Path(p).suffix.lower() == ".npz" for p in data)
    result = training.train(trajs, settings, init, progress, groups, capture_group=npz)
    seconds = time.perf_counter() - start
    predictor = result.predictor
    calib, sets, moving, cut_from = _held_out(data, sources, trajs, groups, settings.seed, extra)
    predictor.calibration = _calibrated(predictor, calib, settings.seed, progress, variant)
    scores = _score(predictor, sets, settings.seed, progress, moving, cut_from)
    still = evaluation.still_arm(predictor, seed=settings.seed)
    first = next(iter(sets.values()))
    predictor.meta = _plain({
        "command": command, "seed": settings.seed, "split_seed": settings.seed, "data": sources,
        "capture_format": {"rate_hz": rate_hz, "columns": columns},
        "test_files": extra_sources, "synthetic": [_synthetic_record(Path(p)) for p in data
                                                   if Path(p).suffix.lower() == ".npz"],
        "init": init_name, "settings": asdict(settings), "config": asdict(predictor.config),
        "parameters": sum(p.numel() for p in predictor.model.parameters()), "torch": str(torch.__version__),
        "best_epoch": result.fit.best_epoch, "history": result.fit.history, "training_time_s": seconds,
        "uncertainty_head": result.head,
        "windows": {"calib": len(calib), **{k: len(v) for k, v in sets.items()}},
        "scores": {k: {"accuracy": v["accuracy"], "uncertainty": v["uncertainty"]} for k, v in scores.items()},
        "still_arm": still,
        "table_ii": evaluation.sampling_table(predictor, first[:200], seed=settings.seed) if len(first) else [],
        **({"notes": list(notes)} if notes else {}),
    })
    out = Path(out)
    predictor.save(out)
    model_card.write(out, predictor.meta, predictor.calibration)
    return {"schema": "hrcplan.train.predictor/1", "out": str(out), "seed": settings.seed,
            "epochs_run": len(result.fit.history), "best_epoch": result.fit.best_epoch, "training_time_s": seconds,
            "trajectories": len(trajs), "windows": predictor.meta["windows"], "scores": predictor.meta["scores"],
            "still_arm": still, "calibration": {k: predictor.calibration[k] for k in ("level", "samples_k", "n")}}


def _held_out(data: list[Path], sources: list[dict], trajs: list[np.ndarray], groups: np.ndarray, split_seed: int,
              extra: list[np.ndarray]) -> tuple[np.ndarray, dict, dict, dict]:
    """The calibration windows and the named test sets of training data (:func:`training.load_training_data`
    of the files ``data``): the one definition ``train predictor`` and ``train calibration`` share.

    Each split group (every .npz file, all capture files together) is split on its own
    (:func:`training.grouped_split`, ``split_seed``); the calibration windows are those of every group's
    calibration trajectories, the test sets each group's test trajectories. Returns the calibration
    windows and, per test set, its windows, reach labels (motion datasets that carry them) and the
    trajectory each window is cut from; ``extra``, capture files never trained on, is one more test set."""
    parts = training.grouped_split(groups, split_seed)
    calib = training.cut_windows([trajs[i] for i in parts["calib"]], EVAL_STRIDE)
    if not len(calib):
        raise InputError("no calibration windows: give more trajectories")
    sets, moving, cut_from = {}, {}, {}
    for path, source in zip(data, sources):
        members = [i for i in parts["test"] if groups[i] == source["group"]]
        name = f"test split of {source['file']}" if Path(source["file"]).suffix == ".npz" else "test split of the captures"
        sets[name] = training.cut_windows([trajs[i] for i in members], EVAL_STRIDE)
        cut_from[name] = training.window_sources([trajs[i] for i in members], EVAL_STRIDE)
        moves = load_moves(path) if Path(path).suffix.lower() == ".npz" else None
        if moves is not None and members:
            first = int(np.flatnonzero(groups == source["group"])[0])
            moving[name] = training.cut_windows([moves[i - first] for i in members], EVAL_STRIDE)
    if extra:
        sets["test files (never trained on)"] = training.cut_windows(extra, EVAL_STRIDE)
        cut_from["test files (never trained on)"] = training.window_sources(extra, EVAL_STRIDE)
    return calib, sets, moving, cut_from


def _training_files(predictor: Predictor, model: str, data: list[Path], rate_hz: float | None,
                    columns: list[int] | None) -> tuple[list[Path], float | None, list[int] | None]:
    """``data`` in the order of the model's record of its training files, and the capture rate and
    columns to read them with (the record's where it has them); InputError naming the first file that
    is not training data, the first training file missing or a rate or columns other than training's,
    so that the calibration split is training's own."""
    record = predictor.meta.get("data", [])
    if not record:
        raise InputError("the model's record has no training data", model, "meta.record")
    if "split_seed" not in predictor.meta:
        raise InputError("the model's record has no split_seed", model, "meta.record")
    if "capture_format" in predictor.meta:  # recorded since train predictor stores it (None: the default)
        fmt = predictor.meta["capture_format"]
        for option, given, trained in (("--rate", rate_hz, fmt["rate_hz"] or RATE_HZ), ("--columns", columns, fmt["columns"])):
            if given is not None and given != trained:
                raise InputError(f"the model was trained with {option} {trained or 'default'}, not {given}", key=option)
        rate_hz, columns = fmt["rate_hz"], fmt["columns"]
    for path in data:
        if not Path(path).is_file():
            raise InputError("file not found", path, "--data")
    given = {file_record(path)["sha256"]: Path(path) for path in data}
    trained = [r["sha256"] for r in record]
    for sha, path in given.items():
        if sha not in trained:
            raise InputError("not training data of the model: give the files it was trained on (its calibration "
                             "split is the one no weight has seen)", path, "--data")
    for r in record:
        if r["sha256"] not in given:
            raise InputError(f"the model was also trained on {r['file']} (sha256 {r['sha256'][:16]}): give every "
                             "file it was trained on, as train predictor was given them", key="--data")
    return [given[sha] for sha in trained], rate_hz, columns


def recalibrate_predictor(model: str, data: list[Path], out: Path, command: str, test: list[Path] | None = None,
                          rate_hz: float | None = None, columns: list[int] | None = None, seed: int = 0,
                          notes: list[str] | None = None, progress: bool = True, variant: str | None = None) -> dict:
    """Re-calibrate the weights of ``model`` on the calibration split of ``data``, the files they were
    trained on (all of them: the calibration windows are :func:`train_predictor`'s, see :func:`_held_out`),
    score its test sets and the ``test`` capture files, and save the weights unchanged with the new
    calibration and card to ``out``. ``rate_hz`` / ``columns``: of the capture files (default: as recorded).

    ``notes`` replace the record's notes (their numbers may describe the old calibration);
    ``variant`` as in :func:`train_predictor`; None keeps the model's.
    """
    from hrcplan.human.predictor import load_model

    predictor = load_model(model)
    variant = (predictor.variant or "combined") if variant is None else variant
    data, rate_hz, columns = _training_files(predictor, model, list(data), rate_hz, columns)
    trajs, sources, groups = training.load_training_data(data, rate_hz, columns)
    for source, r in zip(sources, predictor.meta["data"]):
        if r.get("trajectories") not in (None, source["trajectories"]):
            raise InputError(f"gives {source['trajectories']} trajectories, {r['trajectories']} in training: read it "
                             "with the --rate and --columns of training", source["file"], "--rate")
    extra, extra_sources = _test_files(test, rate_hz, columns, {s["sha256"] for s in sources})  # before calibrating
    calib, sets, moving, cut_from = _held_out(data, sources, trajs, groups, int(predictor.meta["split_seed"]), extra)
    predictor.calibration = _calibrated(predictor, calib, seed, progress, variant)
    scores = _score(predictor, sets, seed, progress, moving, cut_from)
    meta = dict(predictor.meta)
    meta["scores"] = {k: {"accuracy": v["accuracy"], "uncertainty": v["uncertainty"]} for k, v in scores.items()}
    meta["windows"] = {"calib": len(calib), **{k: len(v) for k, v in sets.items()}}
    if extra_sources:
        meta["test_files"] = extra_sources
    meta["calibrated_by"] = {"command": command, "seed": seed, "data": sources}
    meta["still_arm"] = evaluation.still_arm(predictor, seed=seed)
    if notes is not None:
        meta["notes"] = list(notes)
    predictor.meta = _plain(meta)
    out = Path(out)
    predictor.save(out)
    model_card.write(out, predictor.meta, predictor.calibration)
    return {"schema": "hrcplan.train.calibration/1", "out": str(out), "seed": seed, "windows": predictor.meta["windows"],
            "scores": predictor.meta["scores"], "still_arm": predictor.meta["still_arm"],
            "calibration": _calibration_summary(predictor.calibration)}


def _synthetic_record(path: Path) -> dict | None:
    """The generator settings of a motion dataset, so that its test split can be rebuilt."""
    try:
        with np.load(path, allow_pickle=False) as f:
            if "per_kind" not in f:
                return None
            return {"file": path.name, "per_kind": int(f["per_kind"]), "seed": int(f["seed"]),
                    "varied": int(f["varied"]) if "varied" in f else 0, "shoulder": f["shoulder"].tolist(),
                    "upper_arm_length": float(f["upper_arm_length"]), "forearm_length": float(f["forearm_length"])}
    except (OSError, ValueError) as exc:  # as motions.load_dataset: one line, not a traceback
        raise InputError(f"cannot read motion dataset: {exc}", path) from None


def evaluate_files(predictor: Predictor, paths: list[Path] | None, rate_hz: float | None = None,
                   columns: list[int] | None = None, seed: int = 0, progress: bool = True,
                   plot: Path | None = None) -> dict:
    """Score ``predictor`` on files (see :func:`hrcplan.human.evaluation.held_out_windows`), or with no
    files on the test split of its synthetic training dataset, rebuilt from the model's record.

    Returns ``data`` (per file: name, sha256, what was scored, windows), the scores of all windows
    together, the still-arm check and the calibration the model carries. ``plot``: also write the
    paper's Fig. 6 (error against quantified uncertainty over the selected poses) as a PNG.
    """
    from hrcplan.human.motions import motion_dataset
    from hrcplan.human.training import cut_windows, distinct_sources, load_file, split, window_sources
    from hrcplan.workspace import HumanSpec, MotionSource

    windows, sources, moving, cut_from = [], [], [], []  # cut_from: per file or dataset, each window's trajectory
    if paths:
        for path in map(Path, paths):
            trajs = load_file(path, rate_hz, columns)
            record = file_record(path)
            found, part, used = evaluation.held_out_windows(predictor, path, trajs, record["sha256"], EVAL_STRIDE)
            sources.append({**record, "scored": part, "windows": len(found)})
            windows.append(found)
            cut_from.append(window_sources([trajs[i] for i in used], EVAL_STRIDE))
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
            cut_from.append(window_sources([trajs[i] for i in part], EVAL_STRIDE))
            moving.append(cut_windows([made["moving"][i] for i in part], EVAL_STRIDE))
    windows = np.concatenate(windows) if windows else np.empty((0, 100, 3, 3))
    if not len(windows):
        raise InputError("no windows of 4 s to score in the given files", key="--data")
    labelled = all(m is not None for m in moving) and len(moving) > 0
    scores = _score(predictor, {"data": windows}, seed, progress,
                    {"data": np.concatenate(moving)} if labelled else None, {"data": distinct_sources(cut_from)})["data"]
    fig6 = scores.pop("fig6")
    cal = predictor.calibration
    doc = {"schema": "hrcplan.eval.predictor/1", "data": sources, "seed": seed, "windows": len(windows),
           **_plain(scores), "still_arm": evaluation.still_arm(predictor, seed=seed),
           "table_ii": evaluation.sampling_table(predictor, windows[:200], seed=seed),
           "calibration": None if cal is None else _calibration_summary(cal)}
    if plot is not None:
        from hrcplan.human.plotting import plot_study

        plot_study({**fig6, "poses": doc["uncertainty"]["poses"], "samples_k": doc["accuracy"]["samples_k"],
                    "pearson_r": doc["uncertainty"]["variants"]["combined"]["pearson_r"]}, plot)
    return doc


JOINT_NAMES = ["shoulder", "elbow", "wrist"]


def workspace_human(workspace: "Path | Workspace") -> "HumanSpec":
    """The person of a workspace (or its file); an InputError if it has none."""
    from hrcplan import workspace as wsmod

    ws = workspace if isinstance(workspace, wsmod.Workspace) else wsmod.load(workspace)
    if ws.human is None:
        raise wsmod.key_error(ws, (), "the workspace has no human")
    return ws.human


def motion_dataset_file(out: Path, per_kind: int, varied: int = 0, seed: int = 0,
                        workspace: Path | None = None, progress: bool = True) -> dict:
    """Write ``per_kind`` synthetic trajectories of each named task (A, B) and ``varied`` of random
    scenes (25 Hz, world-frame joints, m) to the .npz file ``out``, with the arm (shoulder, lengths)
    of ``workspace``'s person (default :data:`hrcplan.human.motions.DEFAULT_HUMAN`); return the
    ``hrcplan.dataset.motions/1`` document. A progress bar on stderr unless ``progress`` is False."""
    from hrcplan.human.motions import DEFAULT_HUMAN, KINDS, RATE_HZ, motion_dataset, save_dataset

    if per_kind + varied < 1:
        raise InputError("nothing to write: give --per-kind and/or --varied >= 1", key="--per-kind")
    human = DEFAULT_HUMAN if workspace is None else workspace_human(workspace)
    with _progress(progress, "trajectories") as bar:
        task = bar.add_task("motions", total=per_kind * len(KINDS) + varied)
        data = motion_dataset(per_kind, human, seed, varied, advance=lambda: bar.advance(task))
    save_dataset(out, data)
    return {"schema": "hrcplan.dataset.motions/1", "file": str(out), "trajectories": len(data["kinds"]),
            "per_kind": per_kind, "varied": varied, "seed": seed, "frames": data["trajectories"].shape[1],
            "rate_hz": RATE_HZ, "upper_arm_length_m": human.upper_arm_length, "forearm_length_m": human.forearm_length}


def observation_from_file(motion: Path, rate_hz: float | None, columns: list[int] | None,
                          at_s: float | None) -> tuple[np.ndarray, tuple[float, float], float]:
    """The observed window of a captured motion file ending at ``at_s`` (default: the file's end):
    joints (OBSERVED_STEPS, 3, 3) m at 25 Hz, the arm lengths measured over the whole file (m) and
    the end of the window (s)."""
    from hrcplan.human.arm import measure_lengths
    from hrcplan.human.motions import OBSERVED_STEPS, RATE_HZ, load_motion

    steps = OBSERVED_STEPS  # Predictor.predict checks that the model takes as many
    joints = load_motion(motion, rate_hz, columns, min_frames=steps)
    end = len(joints) - 1 if at_s is None else int(round(at_s * RATE_HZ))
    if not steps - 1 <= end < len(joints):
        raise InputError(f"--at {at_s:g} s must lie in [{(steps - 1) / RATE_HZ:.2f}, "
                         f"{(len(joints) - 1) / RATE_HZ:.2f}] s of the motion", motion, "--at")
    return joints[end - steps + 1:end + 1], measure_lengths(joints), end / RATE_HZ


def predict_document(workspace: Path | None = None, motion: Path | None = None, rate_hz: float | None = None,
                     columns: list[int] | None = None, at_s: float | None = None, samples: int = 5, seed: int = 0,
                     model: str | None = None, upper_arm_m: float | None = None, forearm_m: float | None = None,
                     include_samples: bool = False, plot: Path | None = None, threads: int = 1) -> dict:
    """Predict the person's arm over the next 2 s after an observation (``hrcplan predict``).

    The observation is a workspace's (its ``human.motion``, ending at ``at_s``, reconstructed with
    its arm lengths) or, with ``motion``, a captured file's (``rate_hz``, ``columns``, ``at_s``; arm
    lengths measured from it). ``upper_arm_m`` / ``forearm_m`` override the lengths. ``model``: a
    predictor folder (default: the shipped one), run on ``threads`` torch CPU threads.

    Returns the ``hrcplan.predict/1`` document: the cleaned current pose, the mean (M, 3, 3) m and
    per-step spread of the K samples, their calibrated interval radius and the capsule radius the
    planner uses; with ``include_samples`` the samples (K, M, 3, 3) m. ``plot``: also a PNG of the
    observed motion, the mean and the envelope.
    """
    import torch

    from hrcplan import workspace as wsmod
    from hrcplan.human.filtering import clean_observation
    from hrcplan.human.motions import observation
    from hrcplan.human.predictor import load_model

    if (workspace is None) == (motion is None):
        raise InputError("give a workspace file or --motion FILE (one of them)")
    if workspace is not None:
        if rate_hz is not None or columns is not None or at_s is not None:
            raise InputError("--rate, --columns and --at go with --motion; a workspace sets them in human.motion")
        from hrcplan.scene import motion_errors

        ws = wsmod.load(workspace)
        human = workspace_human(ws)
        with motion_errors(ws):
            obs = observation(human)
        lengths, at_s = (human.upper_arm_length, human.forearm_length), human.motion.at_s
        source = {"workspace": str(workspace)}
    else:
        obs, lengths, at_s = observation_from_file(motion, rate_hz, columns, at_s)
        source = {"motion": str(motion)}
    lengths = (upper_arm_m or lengths[0], forearm_m or lengths[1])
    torch.set_num_threads(threads)
    predictor = load_model(model)
    result = predictor.predict(obs, samples, seed, lengths)
    doc = {"schema": "hrcplan.predict/1", **source, "seed": seed, "samples_k": samples,
           "steps": result.joints.shape[1], "dt_s": result.dt_s, "at_s": at_s, "joints": JOINT_NAMES,
           "lengths_m": {"upper_arm": lengths[0], "forearm": lengths[1]},
           "current_pose": clean_observation(obs)[-1], "mean": result.mean_joints, "std_m": result.std_m,
           "capsules": ["upper_arm", "forearm"],
           "inference_time_s": result.inference_time_s}
    doc["sigma_m"] = result.sigma_m.mean(axis=0)
    doc["uncertainty_m"] = result.uncertainty_m
    if result.radius_m is not None:
        doc["interval_level"] = result.level
        doc["interval_radius_m"] = result.radius_m
        doc["interval_variant"] = predictor.calibration.get("variant", "combined")
        doc["motion_state"] = result.state
    doc["capsule_radius_m"] = result.capsule_radius_m
    if include_samples:
        doc["samples"] = result.joints
    if plot is not None:
        from hrcplan.human.plotting import plot_prediction

        plot_prediction(obs, result, plot)
    return doc
