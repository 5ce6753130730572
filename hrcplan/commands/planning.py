"""Planning commands: plan (one query with a discovered planner) and planners (what is installed)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from hrcplan import api, planning, timing
from hrcplan.commands import options
from hrcplan.errors import InputError
from hrcplan.io import atomic_write_text, console, emit_json, to_json


def register(app: typer.Typer, groups: dict[str, typer.Typer]) -> None:
    app.command("plan")(plan)
    app.command("planners")(planners)


def plan(path: Optional[Path] = typer.Argument(None, help="workspace YAML file ('-': standard input; "
                                              "or give --queries)", show_default=False),
         planner: str = typer.Option(planning.DEFAULT_PLANNER, "--planner",
                                     help="planner name (see `hrcplan planners`)"),
         time_limit: Optional[float] = typer.Option(None, "--time-limit", callback=options.time_limit,
                                                    help="s (default: the workspace's planning.time_limit_s)"),
         seed: Optional[int] = typer.Option(None, "--seed", **options.SEED,
                                            help="random seed (default: the workspace's planning.seed)"),
         cost_threshold: Optional[float] = typer.Option(None, "--cost-threshold",
                                                        callback=options.bounded(0.0, 1e3, " m", low_open=True),
                                                        help="m of end-effector path; "
                                                        "RRT* and BFMT* stop once their path is within it"),
         out: Optional[Path] = typer.Option(None, "--out", callback=options.output_file,
                                            help="also write the JSON document here (atomically)"),
         no_human: bool = typer.Option(False, "--no-human", help="leave the person's arm out"),
         with_prediction: bool = typer.Option(False, "--with-prediction",
                                              help="avoid the arm now and where the shipped predictor says it goes"),
         samples: int = typer.Option(5, "--samples", min=2, max=options.SAMPLES["max"],
                                     help="Monte Carlo samples K with --with-prediction"),
         queries: Optional[Path] = typer.Option(None, "--queries", help="plan every query of this JSON Lines file "
                                                "in one process; one JSON result per line"),
         planner_weights: Optional[Path] = typer.Option(None, "--planner-weights", help="trained weights for the "
                                                        "planner (a folder from `hrcplan train planner`)"),
         trajectory: Optional[Path] = typer.Option(None, "--trajectory", help="also write the timed joint trajectory "
                                                   "(hrcplan.trajectory/1 JSON, or CSV for a .csv name)"),
         rate: float = typer.Option(timing.DEFAULT_RATE_HZ, "--rate", help="trajectory sampling rate, Hz"),
         max_acceleration: float = typer.Option(timing.DEFAULT_ACCELERATION_RAD_S2, "--max-acceleration",
                                                help="trajectory joint acceleration limit, rad/s^2"),
         velocity_scale: float = typer.Option(1.0, "--velocity-scale",
                                              help="fraction (0, 1] of the URDF's joint velocity limits")) -> None:
    """Plan from the workspace's start to its goal; exit 1 if no validated path was found.

    With --with-prediction the arm's K predicted samples over the next 2 s join the graph and the
    collision checks (as the per-step envelope of the samples), and the JSON reports the path's
    smallest clearance to every single sample's capsules (margin included: >= 0 keeps the margin).

    --queries FILE.jsonl plans many queries in one process (start-up paid once): each line a JSON
    object with "workspace" and optionally "planner", "seed", "time_limit_s", "cost_threshold_m",
    "start", "goal", "human" ("current" or "none"); see hrcplan.queries. Exit 1 if any found no path.

    --trajectory times the path (jerk-limited, through the waypoints, within the URDF's velocity
    limits and --max-acceleration) and samples it at --rate plus each waypoint's arrival."""
    if queries is not None:
        return plan_queries(path, queries)
    if path is None:
        raise InputError("give a workspace file or --queries FILE", key="WS.yaml")
    if no_human and with_prediction:
        raise InputError("give either --no-human or --with-prediction", key="--with-prediction")
    result = api.plan(path, planner, seed=seed, with_prediction=with_prediction, time_limit_s=time_limit,
                      samples=samples, human=not no_human, cost_threshold_m=cost_threshold,
                      planner_weights=planner_weights, trajectory=trajectory, rate_hz=rate,
                      acceleration_rad_s2=max_acceleration, velocity_scale=velocity_scale)
    doc = result.document()
    cut = result.prediction and result.prediction["cut"]
    if cut:
        console.print(f"[yellow]note[/yellow]: {cut['reason']}: the path avoids the "
                      f"arm over the {result.prediction['horizon_s']:.2f} s before that")
    if out is not None:
        atomic_write_text(out, to_json(doc, indent=2) + "\n")
    emit_json(doc)
    if result.success:
        console.print(f"[green]{planner}[/green]: {result.metrics['waypoints']} waypoints, "
                      f"{result.metrics['ee_path_length_m']:.3f} m, {result.metrics['planning_time_s']:.3f} s")
    else:
        console.print(f"[red]{planner}[/red]: no valid path ({result.validation_error})")
        raise typer.Exit(1)


def plan_queries(path: Optional[Path], queries: Path) -> None:
    """``plan --queries``: one ``hrcplan.plan/1`` document per line on stdout, in the file's order."""
    from hrcplan.queries import run_queries

    if path is not None:
        raise InputError("give either a workspace file or --queries", key="--queries")
    failed = 0
    for doc in run_queries(queries):
        emit_json(doc)
        failed += not doc["success"]
    console.print(f"{failed} of the queries found no valid path" if failed else "every query planned")
    if failed:
        raise typer.Exit(1)


def planners() -> None:
    """List the discovered planners as JSON: name, distribution, version, description of each."""
    emit_json({"schema": "hrcplan.planners/1", "planners": planning.describe()})
