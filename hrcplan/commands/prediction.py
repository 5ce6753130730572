"""Human-motion commands: dataset motions, train predictor, predict, eval predictor."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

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
    per_kind: int = typer.Option(120, "--per-kind", min=0, max=100_000, help="trajectories of each named task (A, B)"),
    varied: int = typer.Option(0, "--varied", min=0, max=100_000, help="trajectories of varied scenes (random benches, people, tasks)"),
    seed: int = typer.Option(0, "--seed", **options.SEED, help="seed of the trial generator"),
    workspace: Optional[Path] = typer.Option(None, "--workspace", help="take the arm (shoulder, lengths) from this file"),
) -> None:
    """Write synthetic motions (tasks A and B, varied scenes; 25 Hz, world-frame joints) to an .npz file."""
    from hrcplan.human.motions import DURATION_S, motion_dataset, save_dataset

    if per_kind + varied < 1:
        raise InputError("nothing to write: give --per-kind and/or --varied >= 1", key="--per-kind")
    human = _human(workspace)
    data = motion_dataset(per_kind, human, seed, varied)
    save_dataset(out, data)
    console.print(f"[green]wrote[/green] {out}: {len(data['kinds'])} trajectories of {DURATION_S:g} s")
    emit_json({"schema": "hrcplan.dataset.motions/1", "file": str(out), "trajectories": len(data["kinds"]),
               "per_kind": per_kind, "varied": varied, "seed": seed, "frames": data["trajectories"].shape[1], "rate_hz": 25.0,
               "upper_arm_length_m": human.upper_arm_length, "forearm_length_m": human.forearm_length})


def train_predictor(
    data: list[Path] = typer.Option(..., "--data", help="motion datasets (.npz) and/or capture files; repeatable"),
    out: Path = typer.Option(..., "--out", callback=options.output_folder, help="folder for model.pt and model_card.md"),
    test: Optional[list[Path]] = typer.Option(None, "--test", help="capture files never trained on, scored for the "
                                              "model card (same --rate and --columns); repeatable"),
    epochs: int = typer.Option(60, "--epochs", min=1),
    minutes: Optional[float] = typer.Option(None, "--minutes", min=0.1, help="stop after the epoch that passes this"),
    patience: int = typer.Option(8, "--patience", min=1, help="epochs without a validation gain before stopping"),
    seed: int = typer.Option(0, "--seed", **options.SEED, help="seeds the split, initialisation, augmentation and batches"),
    init: Optional[str] = typer.Option(None, "--init", help="fine-tune from 'shipped' or a model folder"),
    hidden: int = typer.Option(48, "--hidden", min=4, help="LSTM hidden size (ignored with --init)"),
    windows: int = typer.Option(4000, "--windows-per-epoch", min=32, help="training windows drawn per epoch"),
    capture_share: float = typer.Option(0.2, "--capture-share", min=0.0, max=1.0,
                                        help="share of each epoch's windows from capture files (with datasets too)"),
    lr: Optional[float] = typer.Option(None, "--lr", help="learning rate (default 2e-3, 5e-4 with --init)"),
    rate: Optional[float] = typer.Option(None, "--rate", help="sampling rate of capture files, Hz (default 25)"),
    columns: Optional[str] = typer.Option(None, "--columns", help="9 column indices of capture files"),
    augment: bool = typer.Option(True, "--augment/--no-augment", help="noise, dropout, rate, speed, size, mirror"),
    threads: int = typer.Option(1, "--threads", min=1, help="torch CPU threads"),
) -> None:
    """Train the arm-motion predictor, calibrate it (split conformal) and write it with its model card."""
    from hrcplan.human import pipeline, training
    from hrcplan.human.predictor import load_model

    settings = training.TrainSettings(epochs=epochs, seed=seed, hidden=hidden, augment=augment, threads=threads,
                                      windows_per_epoch=windows, max_minutes=minutes or float("inf"), patience=patience,
                                      capture_share=capture_share,
                                      lr=lr if lr is not None else (5e-4 if init is not None else 2e-3))
    doc = pipeline.train_predictor(data, out, settings, command_line(), load_model(init) if init else None, init,
                                   rate, _columns(columns), test)
    for name, score in doc["scores"].items():
        _accuracy_table(name, score["accuracy"])
    emit_json(doc)


def _accuracy_table(name: str, acc: dict) -> None:
    from rich.table import Table

    table = Table(title=f"{name}: {acc['windows']} windows, K = {acc['samples_k']}")
    for col in ("method", "elbow ADE m", "elbow FDE m", "wrist ADE m", "wrist FDE m"):
        table.add_column(col, justify="right" if col != "method" else "left")
    for method, m in acc["methods"].items():
        table.add_row(method, *(f"{m[j][k]:.4f}" for j in ("elbow", "wrist") for k in ("ade_m", "fde_m")))
    console.print(table)
    for kind, v in acc.get("by_window_type", {}).items():
        console.print(f"{kind}: {v['windows']} windows, {v['share_of_zero_velocity_error']:.0%} of the zero-velocity "
                      f"error; model {v['model_ratio_to_zero_velocity']:.3f}x, reach oracle "
                      f"{v['reach_oracle_ratio_to_zero_velocity']:.3f}x zero velocity")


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
    motion: Optional[Path] = typer.Option(None, "--motion", help="a captured motion file ('-': text on standard input) instead of a workspace"),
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

    from hrcplan.human.filtering import clean_observation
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
           "current_pose": clean_observation(obs)[-1], "mean": result.mean_joints, "std_m": result.std_m,
           "capsules": ["upper_arm", "forearm"],
           "inference_time_s": result.inference_time_s}
    doc["sigma_m"] = result.sigma_m.mean(axis=0)
    doc["uncertainty_m"] = result.uncertainty_m
    if result.radius_m is not None:
        doc["interval_level"] = result.level
        doc["interval_radius_m"] = result.radius_m
    doc["capsule_radius_m"] = result.capsule_radius_m
    if include_samples:
        doc["samples"] = result.joints
    if plot is not None:
        from hrcplan.human.plotting import plot_prediction

        plot_prediction(obs, result, plot)
        console.print(f"[green]wrote[/green] {plot}")
    emit_json(doc)


def eval_predictor(
    data: Optional[list[Path]] = typer.Option(None, "--data", help="capture files or motion datasets to score (default: "
                                              "the test split of the model's synthetic dataset, rebuilt); repeatable"),
    model: Optional[str] = typer.Option(None, "--model", help="model folder (default: the shipped one)"),
    seed: int = typer.Option(0, "--seed", **options.SEED, help="seeds the dropout masks and the 200-pose selection"),
    rate: Optional[float] = typer.Option(None, "--rate", help="sampling rate of capture files, Hz (default 25)"),
    columns: Optional[str] = typer.Option(None, "--columns", help="9 column indices of capture files"),
    plot: Optional[Path] = typer.Option(None, "--plot", callback=options.output_file,
                                        help="PNG of the error-vs-uncertainty study (Fig. 6)"),
    threads: int = typer.Option(1, "--threads", min=1, help="torch CPU threads"),
) -> None:
    """ADE/FDE vs zero and constant velocity, uncertainty-error correlation and interval coverage."""
    import torch

    from hrcplan.human import pipeline
    from hrcplan.human.predictor import load_model

    torch.set_num_threads(threads)
    doc = pipeline.evaluate_files(load_model(model), data, rate, _columns(columns), seed)
    fig4 = doc.pop("fig4")
    if plot is not None:
        from hrcplan.human.plotting import plot_study

        plot_study({**fig4, "poses": doc["uncertainty"]["poses"], "samples_k": doc["accuracy"]["samples_k"],
                    "pearson_r": doc["uncertainty"]["variants"]["combined"]["pearson_r"]}, plot)
        console.print(f"[green]wrote[/green] {plot}")
    _accuracy_table("data", doc["accuracy"])
    for name, v in doc["uncertainty"]["variants"].items():
        every = v["pearson_r_all_windows"]
        console.print(f"{name}: r elbow {v['pearson_r']['elbow']:.3f} wrist {v['pearson_r']['wrist']:.3f} "
                      f"({doc['uncertainty']['poses']} poses), {every['elbow']:.3f} / {every['wrist']:.3f} "
                      f"(all windows); coverage {v.get('coverage')}")
    emit_json({**doc, "model": model or "shipped"})
