"""The graph planner's commands, contributed through the ``hrcplan.commands`` entry points:
build-graph, dataset paths, train planner."""

from __future__ import annotations

from pathlib import Path

import typer

from hrcplan.commands import options
from hrcplan.io import command_line, console, emit_json


def register(app: typer.Typer, groups: dict[str, typer.Typer]) -> None:
    app.command("build-graph")(build_graph_cmd)
    groups["dataset"].command("paths")(dataset_paths)
    groups["dataset"].command("dagger")(dataset_dagger)
    groups["train"].command("planner")(train_planner)
    groups["train"].command("planner-ranking")(train_planner_ranking)


def train_planner(
        data: list[Path] = typer.Option(..., "--data", help="expert paths from `hrcplan dataset paths`; repeatable"),
        out: Path = typer.Option(..., "--out", help="folder for model.pt"),
        epochs: int = typer.Option(40, "--epochs", min=1),
        hidden: int = typer.Option(64, "--hidden", min=8),
        hypotheses: int = typer.Option(None, "--hypotheses", min=1,
                                       help="steps the network proposes per state (default: --init's, else 6; "
                                            "with --init: new step and score heads if it differs)"),
        coverage: int = typer.Option(0, "--coverage", min=0,
                                     help="train the hypotheses to cover this many checked candidate steps per "
                                          "state (set-coverage loss); 0: imitate the expert step (winner-takes-all)"),
        coverage_states: int = typer.Option(40000, "--coverage-states", min=1,
                                            help="training states labelled with --coverage (validation: a tenth)"),
        time_budget: float = typer.Option(None, "--time-budget", min=1.0,
                                          help="stop after the epoch that passes this many seconds"),
        init: str = typer.Option(None, "--init", help="'shipped' or a checkpoint folder to fine-tune"),
        threads: int = typer.Option(2, "--threads", min=1, help="torch CPU threads"),
        balance_data: bool = typer.Option(False, "--balance-data",
                                          help="each epoch draws as many samples from every --data file"),
        seed: int = typer.Option(0, "--seed", **options.SEED)) -> None:
    """Train the graph planner by imitation of expert paths (paper Eq. 7); validation on held-out workspaces."""
    from hrcplan_gnn import pipeline, training

    settings = training.TrainSettings(epochs=epochs, seed=seed, hidden=hidden, hypotheses=hypotheses,
                                      time_budget_s=time_budget, balance_files=balance_data, coverage=coverage,
                                      coverage_states=coverage_states)
    doc = pipeline.train_planner(data, out, settings, command_line(), init, threads)
    console.print(f"saved {doc['out']}")
    emit_json(doc)


def train_planner_ranking(
        data: list[Path] = typer.Option(..., "--data", help="expert paths from `hrcplan dataset paths`; repeatable"),
        out: Path = typer.Option(..., "--out", help="folder for model.pt"),
        init: str = typer.Option("shipped", "--init", help="'shipped' or the checkpoint folder whose ranking to train"),
        samples: int = typer.Option(60000, "--samples", min=1, help="training states labelled by their outcomes"),
        val_samples: int = typer.Option(20000, "--val-samples", min=1, help="validation states (held-out workspaces)"),
        epochs: int = typer.Option(60, "--epochs", min=1),
        threads: int = typer.Option(1, "--threads", min=1, help="torch CPU threads"),
        seed: int = typer.Option(0, "--seed", **options.SEED)) -> None:
    """Train the graph planner's ranking on outcomes: each hypothesis labelled valid or not (state and
    motion, the core's checker) and by its error to the expert's step; the steps stay as they are."""
    from hrcplan_gnn import pipeline, ranking

    settings = ranking.RankSettings(epochs=epochs, seed=seed, threads=threads)
    doc = pipeline.rank_planner(data, out, init, settings, command_line(), samples, val_samples)
    console.print(f"saved {doc['out']}")
    emit_json(doc)


def build_graph_cmd(
        path: Path = typer.Argument(..., help="workspace YAML file ('-': standard input)"),
        with_prediction: bool = typer.Option(False, "--with-prediction",
                                             help="add the predicted arm samples (shipped predictor)"),
        q: str = typer.Option(None, "--q", callback=options.joint_values,
                              help="current configuration 'q1,...,q6' rad (default: the task's start)"),
        samples: int = typer.Option(5, "--samples", min=2, max=options.SAMPLES["max"],
                                    help="Monte Carlo samples K with --with-prediction"),
        seed: int = typer.Option(0, "--seed", **options.SEED, help="seed of the Monte Carlo dropout masks"),
        npz: Path = typer.Option(None, "--npz", callback=options.output_file,
                                 help="also write H (N, 6) and A (N, N) to this .npz")) -> None:
    """Print the workspace graph (nodes with their six features, edges) as JSON."""
    from hrcplan_gnn.pipeline import workspace_graph

    emit_json(workspace_graph(path, q, with_prediction=with_prediction, samples=samples, seed=seed, npz=npz))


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
    from hrcplan_gnn.datasets import DatasetSettings
    from hrcplan_gnn.pipeline import expert_dataset, expert_workspaces

    wss = expert_workspaces(workspaces, random, disassembly, seed)
    settings = DatasetSettings(per_workspace=per_workspace, seed=seed, human_fraction=human_fraction,
                               straight_fraction=straight_fraction, oracle_runs=oracle_runs)
    emit_json(expert_dataset(wss, out, settings, workers, command_line()))


def dataset_dagger(
        data: list[Path] = typer.Option(..., "--data", help="expert paths whose training scenes to plan in; repeatable"),
        weights: Path = typer.Option(None, "--weights", help="graph-planner checkpoint folder (default: shipped)"),
        scenes: int = typer.Option(300, "--scenes", min=1, help="training scenes drawn from the data"),
        queries: int = typer.Option(2, "--queries", min=1, help="blocked start/goal pairs per scene"),
        per_query: int = typer.Option(3, "--per-query", min=1, help="stuck states labelled by the oracle per query"),
        circling: bool = typer.Option(False, "--circling",
                                      help="also record states whose network step lands near an earlier node of its branch"),
        out: Path = typer.Option(..., "--out", help="output .npz; shards in OUT.parts/ make reruns resume"),
        workers: int = typer.Option(1, "--workers", min=1, help="processes"),
        seed: int = typer.Option(0, "--seed", **options.SEED)) -> None:
    """A DAgger round: the graph planner's stuck states in training scenes, labelled by the oracle
    (the shortest of several shortcut RRT-Connect paths to the other branch's tip)."""
    from hrcplan_gnn.dagger import DaggerSettings, dagger_round
    from hrcplan_gnn.planner import shipped_dir

    settings = DaggerSettings(queries=queries, per_query=per_query, seed=seed, circling=circling)
    emit_json(dagger_round(data, weights or shipped_dir(), out, scenes, settings, workers, command_line()))
