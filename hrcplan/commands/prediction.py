"""Human-motion commands: dataset motions, train predictor, predict, eval predictor."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from hrcplan import workspace as wsmod
from hrcplan.commands import options
from hrcplan.errors import InputError
from hrcplan.io import command_line, console, emit_json


def register(app: typer.Typer, groups: dict[str, typer.Typer]) -> None:
    groups["dataset"].command("motions")(dataset_motions)
    groups["train"].command("predictor")(train_predictor)
    groups["train"].command("calibration")(train_calibration)
    groups["eval"].command("predictor")(eval_predictor)
    app.command("predict")(predict)


def dataset_motions(
    out: Path = typer.Option(..., "--out", callback=options.output_file, help="the .npz file to write"),
    per_kind: int = typer.Option(120, "--per-kind", min=0, max=100_000, help="trajectories of each named task (A, B)"),
    varied: int = typer.Option(0, "--varied", min=0, max=100_000, help="trajectories of varied scenes (random benches, people, tasks)"),
    seed: int = typer.Option(0, "--seed", **options.SEED, help="seed of the trial generator"),
    workspace: Optional[Path] = typer.Option(None, "--workspace", help="take the arm (shoulder, lengths) from this file"),
) -> None:
    """Write synthetic motions (tasks A and B, varied scenes; 25 Hz, world-frame joints) to an .npz file."""
    from hrcplan.human.motions import DURATION_S
    from hrcplan.human.pipeline import motion_dataset_file

    doc = motion_dataset_file(out, per_kind, varied, seed, workspace)
    console.print(f"[green]wrote[/green] {out}: {doc['trajectories']} trajectories of {DURATION_S:g} s")
    emit_json(doc)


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
    motion_share: Optional[float] = typer.Option(None, "--motion-share", min=0.0, max=1.0,
                                                 help="share of each epoch's windows whose observed arm is moving "
                                                 "(default: as drawn, about a seventh)"),
    lr: Optional[float] = typer.Option(None, "--lr", help="learning rate (default 2e-3, 5e-4 with --init)"),
    lr_schedule: str = typer.Option("plateau", "--lr-schedule",
                                    help="'plateau': halve the learning rate after --lr-patience epochs without a "
                                    "validation gain; 'cosine': decay it to zero over --epochs"),
    lr_patience: int = typer.Option(3, "--lr-patience", min=1, help="with --lr-schedule plateau"),
    val_weights: Optional[str] = typer.Option(None, "--val-weights", callback=options.weights,
                                              help="weights of the split groups (each .npz file in order, then the "
                                              "capture files together) in the validation loss that picks the epoch "
                                              "(default: equal)"),
    rate: Optional[float] = typer.Option(None, "--rate", help="sampling rate of capture files, Hz (default 25)"),
    columns: Optional[str] = typer.Option(None, "--columns", callback=options.columns, help="9 column indices of capture files"),
    augment: bool = typer.Option(True, "--augment/--no-augment", help="noise, dropout, rate, speed, size, mirror"),
    radius: Optional[str] = typer.Option(None, "--radius", callback=options.radius_variant,
                                         help=options.RADIUS_HELP + " (default: as the --init; pooled without one)"),
    notes: Optional[Path] = typer.Option(None, "--notes", help="a text file of notes for the model card (one per "
                                         "non-empty line)"),
    cue_head: Optional[bool] = typer.Option(None, "--cue-head/--linear-head", help="the sigma head is an MLP fed by "
                                            "motion cues (trained after the mean; replaces an --init's linear head; "
                                            "measured, not shipped: see the README) or linear on the LSTM state (as "
                                            "shipped; not with an --init whose head is cue-fed) (default: as the "
                                            "--init; linear without one)"),
    head_only: bool = typer.Option(False, "--head-only", help="with --init and --cue-head: keep its LSTMs and mean "
                                   "head, train the cue-fed sigma head alone"),
    mean_hidden: int = typer.Option(0, "--mean-hidden", min=0, max=4096, help="with --cue-head: add to the mean head an "
                                    "MLP of this width on the LSTM state and the motion cues (kept from an --init "
                                    "that has one; a new one starts at zero: the init's predictions)"),
    path_frames: int = typer.Option(0, "--path-frames", min=0, max=49, help="add a non-recurrent encoder (an MLP with "
                                    "dropout) of the last N frames' joint path beside the LSTM state (kept from an "
                                    "--init that has one; a new one starts at zero: the init's predictions)"),
    threads: int = typer.Option(1, "--threads", min=1, help="torch CPU threads"),
) -> None:
    """Train the arm-motion predictor, calibrate it (split conformal) and write it with its model card."""
    from hrcplan.human import pipeline, training
    from hrcplan.human.predictor import load_model

    from hrcplan.learning import SCHEDULES

    if lr_schedule not in SCHEDULES:
        raise InputError(f"expected {' or '.join(SCHEDULES)}, got {lr_schedule!r}", key="--lr-schedule")
    start = load_model(init) if init else None
    cue_head = bool(start is not None and start.config.cues) if cue_head is None else cue_head
    variant = radius or (start.variant if start is not None and start.variant else "combined")
    settings = training.TrainSettings(epochs=epochs, seed=seed, hidden=hidden, augment=augment, threads=threads,
                                      windows_per_epoch=windows, max_minutes=minutes or float("inf"), patience=patience,
                                      capture_share=capture_share, motion_share=motion_share,
                                      cue_head=cue_head, head_only=head_only, mean_hidden=mean_hidden,
                                      schedule=lr_schedule, lr_patience=lr_patience, val_weights=val_weights,
                                      path_frames=path_frames,
                                      lr=lr if lr is not None else (5e-4 if init is not None else 2e-3))
    lines = _notes(notes)  # before the (long) training
    doc = pipeline.train_predictor(data, out, settings, command_line(), start, init,
                                   rate, columns, test, variant=variant, notes=lines)
    for name, score in doc["scores"].items():
        _accuracy_table(name, score["accuracy"])
    emit_json(doc)


def train_calibration(
    data: list[Path] = typer.Option(..., "--data", help="every file the model was trained on (motion datasets and "
                                    "capture files, as given to train predictor); repeatable"),
    out: Path = typer.Option(..., "--out", callback=options.output_folder, help="folder for model.pt and model_card.md"),
    model: Optional[str] = typer.Option(None, "--model", help="model folder (default: the shipped one)"),
    test: Optional[list[Path]] = typer.Option(None, "--test", help="capture files never trained on, scored for the "
                                              "model card (same --rate and --columns); repeatable"),
    rate: Optional[float] = typer.Option(None, "--rate", help="sampling rate of capture files (--data and --test), Hz "
                                         "(default: as recorded in training, else 25)"),
    columns: Optional[str] = typer.Option(None, "--columns", callback=options.columns, help="9 column indices of "
                                          "capture files (default: as recorded in training)"),
    seed: int = typer.Option(0, "--seed", **options.SEED, help="seeds the dropout masks and the 200-pose selection"),
    notes: Optional[Path] = typer.Option(None, "--notes", help="a text file of notes for the model card (one per "
                                         "non-empty line), replacing the record's notes"),
    radius: Optional[str] = typer.Option(None, "--radius", callback=options.radius_variant,
                                         help=options.RADIUS_HELP + " (default: as the --model's)"),
    threads: int = typer.Option(1, "--threads", min=1, help="torch CPU threads"),
) -> None:
    """Re-calibrate trained weights (split conformal per motion state) on the calibration split of their training files
    (the windows train predictor calibrated on), re-score them and write them with a new model card; the weights are
    unchanged."""
    import torch

    from hrcplan.human import pipeline

    torch.set_num_threads(threads)
    lines = _notes(notes)
    doc = pipeline.recalibrate_predictor(model or "shipped", data, out, command_line(), test, rate, columns, seed,
                                         lines, variant=radius)
    for name, score in doc["scores"].items():
        _accuracy_table(name, score["accuracy"])
    emit_json(doc)


def _notes(path: Path | None) -> list[str] | None:
    """The non-empty lines of a ``--notes`` file (None without one); InputError if it cannot be read."""
    if path is None:
        return None
    try:
        return [line.strip() for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read the notes: {exc}", path, "--notes") from None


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


def predict(
    workspace: Optional[Path] = typer.Argument(None, help="workspace YAML whose human motion is observed"),
    motion: Optional[Path] = typer.Option(None, "--motion", help="a captured motion file ('-': text on standard input) instead of a workspace"),
    rate: Optional[float] = typer.Option(None, "--rate", callback=options.bounded(wsmod.MIN_RATE_HZ, wsmod.MAX_RATE_HZ, " Hz"),
                                         help="sampling rate of --motion, Hz (default 25)"),
    columns: Optional[str] = typer.Option(None, "--columns", callback=options.columns, help="9 column indices of --motion"),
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
    from hrcplan.human.pipeline import predict_document

    doc = predict_document(workspace, motion, rate_hz=rate, columns=columns, at_s=at, samples=samples, seed=seed,
                           model=model, upper_arm_m=upper_arm, forearm_m=forearm, include_samples=include_samples,
                           plot=plot, threads=threads)
    if plot is not None:
        console.print(f"[green]wrote[/green] {plot}")
    emit_json(doc)


def eval_predictor(
    data: Optional[list[Path]] = typer.Option(None, "--data", help="capture files or motion datasets to score (default: "
                                              "the test split of the model's synthetic dataset, rebuilt); repeatable"),
    model: Optional[str] = typer.Option(None, "--model", help="model folder (default: the shipped one)"),
    seed: int = typer.Option(0, "--seed", **options.SEED, help="seeds the dropout masks and the 200-pose selection"),
    rate: Optional[float] = typer.Option(None, "--rate", help="sampling rate of capture files, Hz (default 25)"),
    columns: Optional[str] = typer.Option(None, "--columns", callback=options.columns, help="9 column indices of capture files"),
    plot: Optional[Path] = typer.Option(None, "--plot", callback=options.output_file,
                                        help="PNG of the error-vs-uncertainty study (Fig. 6)"),
    threads: int = typer.Option(1, "--threads", min=1, help="torch CPU threads"),
) -> None:
    """ADE/FDE vs zero and constant velocity, uncertainty-error correlation and interval coverage."""
    import torch

    from hrcplan.human import pipeline
    from hrcplan.human.predictor import load_model

    torch.set_num_threads(threads)
    doc = pipeline.evaluate_files(load_model(model), data, rate, columns, seed, plot=plot)
    if plot is not None:
        console.print(f"[green]wrote[/green] {plot}")
    _accuracy_table("data", doc["accuracy"])
    for name, v in doc["uncertainty"]["variants"].items():
        every, ci = v["pearson_r_all_windows"], v["pearson_r_all_windows_ci95"]
        console.print(f"{name}: r elbow {v['pearson_r']['elbow']:.3f} wrist {v['pearson_r']['wrist']:.3f} "
                      f"({doc['uncertainty']['poses']} poses), {every['elbow']:.3f} [{ci['elbow'][0]:.3f}, "
                      f"{ci['elbow'][1]:.3f}] / {every['wrist']:.3f} [{ci['wrist'][0]:.3f}, {ci['wrist'][1]:.3f}] "
                      f"(all windows, 95 % CI); coverage {v.get('coverage')}")
    for variant, groupings in doc["uncertainty"].get("radius_by_group", {}).items():
        for by, groups in groupings.items():
            for group, v in groups.items():
                steps = ", ".join(f"{t:.2f} s {r:.3f}/{e:.3f}" for t, r, e in
                                  zip(v["steps_s"], v["mean_radius_m"]["wrist"], v["error_95_m"]["wrist"]))
                console.print(f"{variant} {by} {group} ({v['windows']} windows): wrist coverage "
                              f"{v['coverage']['wrist']:.3f}, radius/95 % error m {steps}")
    emit_json({**doc, "model": model or "shipped"})
