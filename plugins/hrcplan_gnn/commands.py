"""The graph planner's command, contributed through the ``hrcplan.commands`` entry points: train planner."""

from __future__ import annotations

from pathlib import Path

import typer

from hrcplan.io import command_line, console, emit_json


def register(app: typer.Typer, groups: dict[str, typer.Typer]) -> None:
    groups["train"].command("planner")(train_planner)


def data_record(path: Path) -> dict:
    """What a model card says of one expert-path file: name, size, hash and the command that made it."""
    import hashlib

    from hrcplan.experiments.datasets import load_expert_data

    d = load_expert_data(path)
    return {"file": path.name, "paths": len(d.paths), "scenes": len(d.scenes),
            "sha256": hashlib.sha256(path.read_bytes()).hexdigest(), "command": d.meta.get("command")}


def train_planner(
        data: list[Path] = typer.Option(..., "--data", help="expert paths from `hrcplan dataset paths`; repeatable"),
        out: Path = typer.Option(..., "--out", help="folder for model.pt"),
        epochs: int = typer.Option(60, "--epochs", min=1),
        hidden: int = typer.Option(64, "--hidden", min=8),
        init: str = typer.Option(None, "--init", help="'shipped' or a checkpoint folder to fine-tune"),
        seed: int = typer.Option(0, "--seed")) -> None:
    """Train the graph planner by imitation of expert paths (paper Eq. 7); validation on held-out workspaces."""
    import torch

    from hrcplan.experiments.datasets import STEP_RAD, load_expert_files
    from hrcplan.robot import load_robot
    from hrcplan_gnn import training
    from hrcplan_gnn.planner import shipped_dir

    torch.set_num_threads(2)
    expert = load_expert_files(data)
    step = float(expert.meta.get("settings", {}).get("step_rad", STEP_RAD))
    net = None
    if init is not None:
        net, _ = training.load(shipped_dir() if init == "shipped" else init)
    settings = training.TrainSettings(epochs=epochs, seed=seed, hidden=hidden)
    result = training.train(expert, load_robot(), settings, step, init=net)
    meta = {"command": command_line(), "seed": seed,
            "data": [data_record(d) for d in data], "settings": settings.__dict__, "metrics": result.metrics}
    path = training.save(result.net, out, meta)
    console.print(f"saved {path}")
    emit_json({"schema": "hrcplan.train.planner/1", "out": str(path), **result.metrics, "history": result.history})
