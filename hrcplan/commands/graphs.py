"""Graph commands: build-graph, dataset paths."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer

from hrcplan import workspace as wsmod
from hrcplan.commands.core import parse_q
from hrcplan.errors import InputError
from hrcplan.io import atomic_save, command_line, emit_json


def register(app: typer.Typer, groups: dict[str, typer.Typer]) -> None:
    app.command("build-graph")(build_graph_cmd)
    groups["dataset"].command("paths")(dataset_paths)


def build_graph_cmd(
        path: Path = typer.Argument(..., help="workspace YAML file"),
        with_prediction: bool = typer.Option(False, "--with-prediction",
                                             help="add the predicted arm samples (shipped predictor)"),
        q: str = typer.Option(None, "--q", help="current configuration 'q1,...,q6' rad (default: the task's start)"),
        samples: int = typer.Option(5, "--samples", min=2, help="Monte Carlo samples K with --with-prediction"),
        seed: int = typer.Option(0, "--seed", help="seed of the Monte Carlo dropout masks"),
        npz: Path = typer.Option(None, "--npz", help="also write H (N, 6) and A (N, N) to this .npz")) -> None:
    """Print the workspace graph (nodes with their six features, edges) as JSON."""
    from hrcplan.graph import build_graph, graph_arm
    from hrcplan.scene import current_arm, load_scene, predicted_arm

    ws = wsmod.load(path)
    arm = predicted_arm(ws, samples, seed) if with_prediction else current_arm(ws)
    scene = load_scene(ws, human=arm, check_task=False)
    config = np.asarray(parse_q(q) if q is not None else ws.task.start, float)
    if len(config) != scene.robot.dof:
        raise InputError(f"expected {scene.robot.dof} joint values, got {len(config)}", key="--q")
    g = build_graph(scene.robot, config, scene.goal, ws.obstacles, graph_arm(arm))
    if npz is not None:
        atomic_save(npz, lambda tmp: np.savez(tmp, H=g.h, A=g.a, kinds=np.array(g.kinds)))
    emit_json(g.to_json())


def dataset_paths(
        workspaces: list[Path] = typer.Option(None, "--workspaces", help="workspace files (repeat the option)"),
        random: int = typer.Option(0, "--random", min=0, help="also this many random workspaces"),
        per_workspace: int = typer.Option(20, "--per-workspace", min=1, help="start/goal pairs per workspace"),
        human_fraction: float = typer.Option(0.5, "--human-fraction", min=0.0, max=1.0,
                                             help="share of problems with a person (current or predicted)"),
        straight_fraction: float = typer.Option(0.2, "--straight-fraction", min=0.0, max=1.0,
                                                help="share of pairs kept whose straight motion is free"),
        out: Path = typer.Option(..., "--out", help="output .npz; shards in OUT.parts/ make reruns resume"),
        workers: int = typer.Option(1, "--workers", min=1, help="processes"),
        seed: int = typer.Option(0, "--seed")) -> None:
    """Plan expert paths (RRT-Connect + shortcutting) for the graph planner's training."""
    from hrcplan.experiments.datasets import DatasetSettings, make_dataset, random_workspace

    wss = [wsmod.load(p) for p in workspaces or []]
    rng = np.random.default_rng(seed)
    wss += [random_workspace(rng, i) for i in range(random)]
    if not wss:
        raise InputError("give --workspaces files or --random N", key="--workspaces")
    settings = DatasetSettings(per_workspace=per_workspace, seed=seed, human_fraction=human_fraction,
                               straight_fraction=straight_fraction)
    command = command_line()
    emit_json(make_dataset(wss, out, settings, workers, meta={"workspaces": [w.name for w in wss], "command": command}))
