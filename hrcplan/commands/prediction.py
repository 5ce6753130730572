"""Human-motion commands: dataset motions, train predictor, predict, eval predictor."""

from __future__ import annotations

import time
from dataclasses import asdict
from pathlib import Path
from typing import Optional

import numpy as np
import typer

from hrcplan import workspace as wsmod
from hrcplan.commands import options
from hrcplan.errors import InputError
from hrcplan.io import command_line, console, emit_json

JOINT_NAMES = ["shoulder", "elbow", "wrist"]


def register(app: typer.Typer, groups: dict[str, typer.Typer]) -> None:
    groups["dataset"].command("motions")(dataset_motions)
    groups["train"].command("predictor")(train_predictor)
    groups["eval"].command("predictor")(eval_predictor)
    app.command("predict")(predict)


def _columns(text: Optional[str]) -> Optional[list[int]]:
    if text is None:
        return None
    try:
        cols = [int(c) for c in text.replace(",", " ").split()]
    except ValueError:
        raise InputError(f"--columns must be 9 integers, got {text!r}", key="--columns") from None
    if len(cols) != 9:
        raise InputError(f"--columns must list 9 indices (shoulder, elbow, wrist xyz), got {len(cols)}",
                         key="--columns")
    return cols


def _human(workspace: Optional[Path] | wsmod.Workspace):
    from hrcplan.human.motions import DEFAULT_HUMAN

    if workspace is None:
        return DEFAULT_HUMAN
    ws = workspace if isinstance(workspace, wsmod.Workspace) else wsmod.load(workspace)
    if ws.human is None:
        raise wsmod.key_error(ws, (), "the workspace has no human")
    return ws.human


def dataset_motions(
    out: Path = typer.Option(..., "--out", callback=options.output_file, help="the .npz file to write"),
    per_kind: int = typer.Option(120, "--per-kind", min=1, max=100_000, help="trajectories of each motion kind (A, B)"),
    seed: int = typer.Option(0, "--seed", **options.SEED, help="seed of the trial generator"),
    workspace: Optional[Path] = typer.Option(None, "--workspace", help="take the arm (shoulder, lengths) from this file"),
) -> None:
    """Write synthetic disassembly motions A and B (25 Hz, world-frame joints) to an .npz file."""
    from hrcplan.human.motions import DURATION_S, motion_dataset, save_dataset

    human = _human(workspace)
    data = motion_dataset(per_kind, human, seed)
    save_dataset(out, data)
    console.print(f"[green]wrote[/green] {out}: {len(data['kinds'])} trajectories of {DURATION_S:g} s")
    emit_json({"schema": "hrcplan.dataset.motions/1", "file": str(out), "trajectories": len(data["kinds"]),
               "per_kind": per_kind, "seed": seed, "frames": data["trajectories"].shape[1], "rate_hz": 25.0,
               "upper_arm_length_m": human.upper_arm_length, "forearm_length_m": human.forearm_length})


def train_predictor(
    data: list[Path] = typer.Option(..., "--data", help="motion datasets (.npz) and/or capture files; repeatable"),
    out: Path = typer.Option(..., "--out", callback=options.output_folder, help="folder for model.pt and model_card.md"),
    epochs: int = typer.Option(60, "--epochs", min=1),
    seed: int = typer.Option(0, "--seed", **options.SEED, help="seeds the split, initialisation, augmentation and batches"),
    init: Optional[str] = typer.Option(None, "--init", help="fine-tune from 'shipped' or a model folder"),
    hidden: int = typer.Option(64, "--hidden", min=4, help="LSTM hidden size (ignored with --init)"),
    lr: Optional[float] = typer.Option(None, "--lr", help="learning rate (default 2e-3, 5e-4 with --init)"),
    rate: Optional[float] = typer.Option(None, "--rate", help="sampling rate of capture files, Hz (default 25)"),
    columns: Optional[str] = typer.Option(None, "--columns", help="9 column indices of capture files"),
    augment: bool = typer.Option(True, "--augment/--no-augment", help="noise, spike, rate and speed augmentation"),
    threads: int = typer.Option(1, "--threads", min=1, help="torch CPU threads"),
) -> None:
    """Train the arm-motion predictor (70/15/15 split by trajectory, early stopping on validation)."""
    import torch

    from hrcplan.human import evaluation, model_card, training
    from hrcplan.human.predictor import load_model

    trajs, sources = training.load_training_data(data, rate, _columns(columns))
    start_model = load_model(init) if init is not None else None
    settings = training.TrainSettings(epochs=epochs, seed=seed, hidden=hidden, augment=augment, threads=threads,
                                      lr=lr if lr is not None else (5e-4 if init is not None else 2e-3))
    start = time.perf_counter()
    result = training.train(trajs, settings, start_model)
    elapsed = time.perf_counter() - start
    predictor = result.predictor
    rep = evaluation.report(predictor, trajs, seed, seed)
    synthetic = _synthetic_record(data)
    predictor.meta = {
        "command": command_line(),
        "seed": seed, "split_seed": seed, "data": sources, "synthetic": synthetic, "init": init,
        "settings": asdict(settings), "config": asdict(predictor.config),
        "parameters": sum(p.numel() for p in predictor.model.parameters()), "torch": str(torch.__version__),
        "best_epoch": result.best_epoch, "history": result.history, "training_time_s": elapsed,
        "report": _without_arrays(rep), "calibration": rep["calibration"],
    }
    predictor.save(out)
    model_card.write(out, predictor.meta)
    _accuracy_table(rep["accuracy"])
    emit_json({"schema": "hrcplan.train.predictor/1", "out": str(out), "seed": seed, "epochs_run": len(result.history),
               "best_epoch": result.best_epoch, "training_time_s": elapsed, "trajectories": len(trajs),
               "accuracy": rep["accuracy"], "calibration": rep["calibration"]})


def _synthetic_record(paths: list[Path]) -> Optional[dict]:
    """The generator settings when the only data is one synthetic motion dataset, so eval can rebuild it."""
    if len(paths) != 1 or Path(paths[0]).suffix.lower() != ".npz":
        return None
    with np.load(paths[0], allow_pickle=False) as f:
        if "per_kind" not in f:
            return None
        return {"per_kind": int(f["per_kind"]), "seed": int(f["seed"]),
                "shoulder": f["shoulder"].tolist(), "upper_arm_length": float(f["upper_arm_length"]),
                "forearm_length": float(f["forearm_length"])}


def _without_arrays(doc):
    if isinstance(doc, dict):
        return {k: _without_arrays(v) for k, v in doc.items() if not isinstance(v, np.ndarray)}
    if isinstance(doc, list):
        return [_without_arrays(v) for v in doc]
    return doc


def _accuracy_table(acc: dict) -> None:
    from rich.table import Table

    table = Table(title=f"test split: {acc['windows']} windows, K = {acc['samples_k']}")
    for col in ("method", "elbow ADE m", "elbow FDE m", "wrist ADE m", "wrist FDE m"):
        table.add_column(col, justify="right" if col != "method" else "left")
    for name, m in acc["methods"].items():
        table.add_row(name, *(f"{m[j][k]:.4f}" for j in ("elbow", "wrist") for k in ("ade_m", "fde_m")))
    console.print(table)


def _observation_from_file(motion: Path, rate: Optional[float], columns: Optional[list[int]],
                           at: Optional[float], steps: int):
    from hrcplan.human.arm import measure_lengths
    from hrcplan.human.motions import RATE_HZ, load_motion

    joints = load_motion(motion, rate, columns, min_frames=steps)
    end = len(joints) - 1 if at is None else int(round(at * RATE_HZ))
    if not steps - 1 <= end < len(joints):
        raise InputError(f"--at {at:g} s must lie in [{(steps - 1) / RATE_HZ:.2f}, "
                         f"{(len(joints) - 1) / RATE_HZ:.2f}] s of the motion", motion, "--at")
    return joints[end - steps + 1:end + 1], measure_lengths(joints), end / RATE_HZ


def predict(
    workspace: Optional[Path] = typer.Argument(None, help="workspace YAML whose human motion is observed"),
    motion: Optional[Path] = typer.Option(None, "--motion", help="a captured motion file instead of a workspace"),
    rate: Optional[float] = typer.Option(None, "--rate", callback=options.bounded(wsmod.MIN_RATE_HZ, wsmod.MAX_RATE_HZ, " Hz"),
                                         help="sampling rate of --motion, Hz (default 25)"),
    columns: Optional[str] = typer.Option(None, "--columns", help="9 column indices of --motion"),
    at: Optional[float] = typer.Option(None, "--at", callback=options.bounded(0.0, wsmod.MAX_AT_S, " s"),
                                       help="end of the observation, s (default: the file's end)"),
    samples: int = typer.Option(5, "--samples", "-k", **options.SAMPLES, help="Monte Carlo samples K"),
    seed: int = typer.Option(0, "--seed", **options.SEED, help="seeds the dropout masks"),
    model: Optional[str] = typer.Option(None, "--model", help="model folder (default: the shipped one)"),
    upper_arm: Optional[float] = typer.Option(None, "--upper-arm", callback=options.arm_length, help="upper-arm length, m"),
    forearm: Optional[float] = typer.Option(None, "--forearm", callback=options.arm_length, help="forearm length, m"),
    plot: Optional[Path] = typer.Option(None, "--plot", callback=options.output_file,
                                        help="PNG of observed, mean and uncertainty envelope"),
    include_samples: bool = typer.Option(False, "--include-samples", help="add the (K, 50, 3, 3) joint samples"),
    threads: int = typer.Option(1, "--threads", min=1, help="torch CPU threads"),
) -> None:
    """Predict the person's arm over the next 2 s with uncertainty (LSTM + Monte Carlo dropout)."""
    import torch

    from hrcplan.human.motions import OBSERVED_STEPS, observation
    from hrcplan.human.predictor import load_model

    if (workspace is None) == (motion is None):
        raise InputError("give a workspace file or --motion FILE (one of them)")
    steps = OBSERVED_STEPS  # Predictor.predict checks that the model takes as many
    if workspace is not None:
        if rate is not None or columns is not None or at is not None:
            raise InputError("--rate, --columns and --at go with --motion; a workspace sets them in human.motion")
        from hrcplan.scene import motion_errors

        ws = wsmod.load(workspace)
        human = _human(ws)
        with motion_errors(ws):
            obs = observation(human)
        lengths, at_s = (human.upper_arm_length, human.forearm_length), human.motion.at_s
        source = {"workspace": str(workspace)}
    else:
        obs, lengths, at_s = _observation_from_file(motion, rate, _columns(columns), at, steps)
        source = {"motion": str(motion)}
    lengths = (upper_arm or lengths[0], forearm or lengths[1])
    torch.set_num_threads(threads)
    predictor = load_model(model)
    result = predictor.predict(obs, samples, seed, lengths)
    doc = {"schema": "hrcplan.predict/1", **source, "seed": seed, "samples_k": samples,
           "steps": result.joints.shape[1], "dt_s": result.dt_s, "at_s": at_s, "joints": JOINT_NAMES,
           "lengths_m": {"upper_arm": lengths[0], "forearm": lengths[1]},
           "current_pose": obs[-1], "mean": result.mean_joints, "std_m": result.std_m,
           "inference_time_s": result.inference_time_s}
    calibration = predictor.meta.get("calibration")
    if calibration:
        scale = calibration["scale"]
        doc["interval_level"] = calibration["level"]
        doc["interval_radius_m"] = result.std_m * np.array([0.0, scale["elbow"], scale["wrist"]])
    if include_samples:
        doc["samples"] = result.joints
    if plot is not None:
        from hrcplan.human.plotting import plot_prediction

        plot_prediction(obs, result, plot)
        console.print(f"[green]wrote[/green] {plot}")
    emit_json(doc)


def eval_predictor(
    data: Optional[list[Path]] = typer.Option(None, "--data", help="the data the model was trained on (default: "
                                              "the synthetic set rebuilt from the model's record)"),
    model: Optional[str] = typer.Option(None, "--model", help="model folder (default: the shipped one)"),
    seed: int = typer.Option(0, "--seed", **options.SEED, help="seeds the dropout masks and the 200-pose selection"),
    split_seed: Optional[int] = typer.Option(None, "--split-seed", help="default: the model's training seed"),
    rate: Optional[float] = typer.Option(None, "--rate", help="sampling rate of capture files, Hz"),
    columns: Optional[str] = typer.Option(None, "--columns", help="9 column indices of capture files"),
    plot: Optional[Path] = typer.Option(None, "--plot", callback=options.output_file,
                                        help="PNG of the error-vs-uncertainty study (Fig. 4)"),
    threads: int = typer.Option(1, "--threads", min=1, help="torch CPU threads"),
) -> None:
    """ADE/FDE vs baselines, Table II, the Fig. 4 study and calibration on the test split."""
    import torch

    from hrcplan.human import evaluation, training
    from hrcplan.human.motions import motion_dataset
    from hrcplan.human.predictor import load_model
    from hrcplan.workspace import HumanSpec, MotionSource

    torch.set_num_threads(threads)
    predictor = load_model(model)
    if data:
        trajs, sources = training.load_training_data(data, rate, _columns(columns))
    else:
        record = predictor.meta.get("synthetic")
        if not record:
            raise InputError("this model was not trained on one synthetic dataset; give --data", key="--data")
        human = HumanSpec(shoulder=tuple(record["shoulder"]), upper_arm_length=record["upper_arm_length"],
                          forearm_length=record["forearm_length"], motion=MotionSource(synthetic="A"))
        trajs = list(motion_dataset(record["per_kind"], human, record["seed"])["trajectories"])
        sources = [{"synthetic": record}]
    split = predictor.meta.get("split_seed", 0) if split_seed is None else split_seed
    rep = evaluation.report(predictor, trajs, split, seed)
    if plot is not None:
        from hrcplan.human.plotting import plot_study

        plot_study(rep["uncertainty_study"], plot)
        console.print(f"[green]wrote[/green] {plot}")
    _accuracy_table(rep["accuracy"])
    _study_tables(rep)
    emit_json({"schema": "hrcplan.eval.predictor/1", "model": model or "shipped", "data": sources, "seed": seed,
               **_without_arrays(rep)})


def _study_tables(rep: dict) -> None:
    from rich.table import Table

    t2 = Table(title="Table II: MC sampling size")
    for col in ("K", "elbow std m", "wrist std m", "inference s"):
        t2.add_column(col, justify="right")
    for r in rep["table_ii"]:
        t2.add_row(str(r["samples_k"]), f"{r['elbow_std_m']:.2e}", f"{r['wrist_std_m']:.2e}",
                   f"{r['inference_time_s']:.4f}")
    console.print(t2)
    r, cal = rep["uncertainty_study"]["pearson_r"], rep["calibration"]
    rs = rep["uncertainty_study"]["pearson_r_per_step"]
    console.print(f"Fig. 4 ({rep['uncertainty_study']['poses']} test poses): Pearson r across poses elbow "
                  f"{r['elbow']:.3f}, wrist {r['wrist']:.3f}; across (pose, step) elbow {rs['elbow']:.3f}, "
                  f"wrist {rs['wrist']:.3f}")
    console.print(f"calibration ({cal['level']:.0%}): scale elbow {cal['scale']['elbow']:.2f}, wrist "
                  f"{cal['scale']['wrist']:.2f}; test coverage {cal['coverage_test']}")
