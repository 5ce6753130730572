"""The graph planner's commands, contributed through the ``hrcplan.commands`` entry points:
build-graph, dataset paths, train planner."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import typer

from hrcplan import workspace as wsmod
from hrcplan.commands import options
from hrcplan.commands.core import joint_vector
from hrcplan.errors import InputError
from hrcplan.io import atomic_save, command_line, console, emit_json


def register(app: typer.Typer, groups: dict[str, typer.Typer]) -> None:
    app.command("build-graph")(build_graph_cmd)
    groups["dataset"].command("paths")(dataset_paths)
    groups["train"].command("planner")(train_planner)


def data_record(path: Path) -> dict:
    """What a model card says of one expert-path file: name, hash, counts and the command that made it."""
    from hrcplan.learning import file_record
    from hrcplan_gnn.datasets import load_expert_data

    d = load_expert_data(path)
    return file_record(path, paths=len(d.paths), scenes=len(d.scenes), command=d.meta.get("command"))


def train_planner(
        data: list[Path] = typer.Option(..., "--data", help="expert paths from `hrcplan dataset paths`; repeatable"),
        out: Path = typer.Option(..., "--out", help="folder for model.pt"),
        epochs: int = typer.Option(40, "--epochs", min=1),
        hidden: int = typer.Option(64, "--hidden", min=8),
        hypotheses: int = typer.Option(6, "--hypotheses", min=1, help="steps the network proposes per state"),
        time_budget: float = typer.Option(None, "--time-budget", min=1.0,
                                          help="stop after the epoch that passes this many seconds"),
        init: str = typer.Option(None, "--init", help="'shipped' or a checkpoint folder to fine-tune"),
        seed: int = typer.Option(0, "--seed", **options.SEED)) -> None:
    """Train the graph planner by imitation of expert paths (paper Eq. 7); validation on held-out workspaces."""
    from hrcplan_gnn.datasets import STEP_RAD, load_expert_files
    from hrcplan.robot import load_robot
    from hrcplan_gnn import training
    from hrcplan_gnn.planner import shipped_dir

    expert = load_expert_files(data)
    step = float(expert.meta.get("settings", {}).get("step_rad", STEP_RAD))
    net = None
    if init is not None:
        net, _ = training.load(shipped_dir() if init == "shipped" else init)
    settings = training.TrainSettings(epochs=epochs, seed=seed, hidden=hidden, hypotheses=hypotheses,
                                      time_budget_s=time_budget)
    result = training.train(expert, load_robot(), settings, step, init=net)
    meta = {"command": command_line(), "seed": seed,
            "data": [data_record(d) for d in data], "settings": settings.__dict__, "metrics": result.metrics}
    path = training.save(result.net, out, meta)
    console.print(f"saved {path}")
    emit_json({"schema": "hrcplan.train.planner/1", "out": str(path), **result.metrics, "history": result.history})


def build_graph_cmd(
        path: Path = typer.Argument(..., help="workspace YAML file ('-': standard input)"),
        with_prediction: bool = typer.Option(False, "--with-prediction",
                                             help="add the predicted arm samples (shipped predictor)"),
        q: str = typer.Option(None, "--q", help="current configuration 'q1,...,q6' rad (default: the task's start)"),
        samples: int = typer.Option(5, "--samples", min=2, max=options.SAMPLES["max"],
                                    help="Monte Carlo samples K with --with-prediction"),
        seed: int = typer.Option(0, "--seed", **options.SEED, help="seed of the Monte Carlo dropout masks"),
        npz: Path = typer.Option(None, "--npz", callback=options.output_file,
                                 help="also write H (N, 6) and A (N, N) to this .npz")) -> None:
    """Print the workspace graph (nodes with their six features, edges) as JSON."""
    from hrcplan_gnn.graph import build_graph, graph_arm
    from hrcplan.scene import current_arm, load_scene, predicted_arm

    ws = wsmod.load(path)
    arm = predicted_arm(ws, samples, seed) if with_prediction else current_arm(ws)
    scene = load_scene(ws, human=arm, check_task=False)
    config = joint_vector(q, scene.robot.lower, scene.robot.upper) if q is not None else np.asarray(ws.task.start)
    g = build_graph(scene.robot, config, scene.goal, ws.obstacles, graph_arm(arm))
    if npz is not None:
        atomic_save(npz, lambda tmp: np.savez(tmp, H=g.h, A=g.a, kinds=np.array(g.kinds)))
    emit_json(g.to_json())


def dataset_paths(
        workspaces: list[Path] = typer.Option(None, "--workspaces", help="workspace files (repeat the option)"),
        random: int = typer.Option(0, "--random", min=0, help="also this many random workspaces"),
        disassembly: int = typer.Option(0, "--disassembly", min=0,
                                        help="also this many variations of the disassembly layout, with a person"),
        per_workspace: int = typer.Option(20, "--per-workspace", min=1, help="start/goal pairs per workspace"),
        human_fraction: float = typer.Option(0.5, "--human-fraction", min=0.0, max=1.0,
                                             help="share of problems with a person (current or predicted)"),
        straight_fraction: float = typer.Option(0.2, "--straight-fraction", min=0.0, max=1.0,
                                                help="share of pairs kept whose straight motion is free"),
        oracle_runs: int = typer.Option(3, "--oracle-runs", min=1, help="oracle paths per query; the shortest is kept"),
        out: Path = typer.Option(..., "--out", help="output .npz; shards in OUT.parts/ make reruns resume"),
        workers: int = typer.Option(1, "--workers", min=1, help="processes"),
        seed: int = typer.Option(0, "--seed", **options.SEED)) -> None:
    """Plan expert paths (the shortest of several shortcut RRT-Connect paths) for the graph planner's training."""
    from hrcplan_gnn.datasets import DatasetSettings, disassembly_workspace, make_dataset, random_workspace

    wss = [wsmod.load(p) for p in workspaces or []]
    rng_random, rng_disassembly = np.random.default_rng([seed, 0]), np.random.default_rng([seed, 1])
    randoms = [random_workspace(rng_random, i) for i in range(random)]
    layouts = [disassembly_workspace(rng_disassembly, i) for i in range(disassembly)]
    # interleaved, so that a run stopped early has planned both families alike
    wss += [ws for i in range(max(random, disassembly)) for ws in (randoms[i:i + 1] + layouts[i:i + 1])]
    if not wss:
        raise InputError("give --workspaces files or --random N", key="--workspaces")
    settings = DatasetSettings(per_workspace=per_workspace, seed=seed, human_fraction=human_fraction,
                               straight_fraction=straight_fraction, oracle_runs=oracle_runs)
    command = command_line()
    emit_json(make_dataset(wss, out, settings, workers, meta={"workspaces": [w.name for w in wss], "command": command}))
