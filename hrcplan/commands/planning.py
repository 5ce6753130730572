"""Planning commands: plan (one query with a discovered planner) and planners (what is installed)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from hrcplan import planning
from hrcplan import workspace as wsmod
from hrcplan.errors import InputError
from hrcplan.io import atomic_write_text, console, emit_json, to_json
from hrcplan.scene import load_scene, predicted_arm

PLAN_SCHEMA = "hrcplan.plan/1"


def register(app: typer.Typer, groups: dict[str, typer.Typer]) -> None:
    app.command("plan")(plan)
    app.command("planners")(planners)


def plan_document(name: str, seed: int, outcome: planning.Outcome) -> dict:
    """The ``hrcplan.plan/1`` document of one planning run."""
    return {"schema": PLAN_SCHEMA, "planner": name, **outcome.fields(), "path": outcome.result.path, "seed": seed}


def plan(path: Path = typer.Argument(..., help="workspace YAML file"),
         planner: str = typer.Option(planning.DEFAULT_PLANNER, "--planner",
                                     help="planner name (see `hrcplan planners`)"),
         time_limit: Optional[float] = typer.Option(None, "--time-limit",
                                                    help="s (default: the workspace's planning.time_limit_s)"),
         seed: Optional[int] = typer.Option(None, "--seed",
                                            help="random seed (default: the workspace's planning.seed)"),
         cost_threshold: Optional[float] = typer.Option(None, "--cost-threshold", help="m of end-effector path; "
                                                        "RRT* and BFMT* stop once their path is within it"),
         out: Optional[Path] = typer.Option(None, "--out", help="also write the JSON document here (atomically)"),
         no_human: bool = typer.Option(False, "--no-human", help="leave the person's arm out"),
         with_prediction: bool = typer.Option(False, "--with-prediction",
                                              help="avoid the arm now and where the shipped predictor says it goes"),
         samples: int = typer.Option(5, "--samples", min=2, help="Monte Carlo samples K with --with-prediction")) -> None:
    """Plan from the workspace's start to its goal; exit 1 if no validated path was found.

    With --with-prediction the arm's K predicted samples over the next 2 s join the graph and the
    collision checks (as the per-step envelope of the samples), and the JSON reports the path's
    smallest clearance to every single sample's capsules (margin included: >= 0 keeps the margin)."""
    if time_limit is not None and not time_limit > 0:
        raise InputError(f"must be > 0 s, got {time_limit:g}", key="--time-limit")
    if cost_threshold is not None and not cost_threshold > 0:
        raise InputError(f"must be > 0 m, got {cost_threshold:g}", key="--cost-threshold")
    if no_human and with_prediction:
        raise InputError("give either --no-human or --with-prediction", key="--with-prediction")
    chosen = planning.get_planner(planner)
    ws = wsmod.load(path)
    settings = ws.planning
    seed = settings.seed if seed is None else seed
    human = "none" if no_human else "current"
    if with_prediction:
        human = predicted_arm(ws, samples, seed)
    scene = load_scene(ws, human=human)
    time_limit = settings.time_limit_s if time_limit is None else time_limit
    problem = planning.PlanningProblem(scene.checker, scene.start, scene.goal, time_limit, seed,
                                       cost_threshold, settings.resolution_rad)
    outcome = planning.solve(chosen, problem)
    doc = plan_document(planner, seed, outcome)
    doc["with_prediction"] = with_prediction
    if with_prediction:
        doc["prediction"] = {"samples_k": samples, "steps": scene.checker.human.steps - 1,
                             "horizon_s": float(scene.checker.human.times_s[-1])}
        if outcome.success:
            doc["min_clearance_to_predicted_samples_m"] = sample_clearance(scene.checker, problem, outcome.result.path)
    if out is not None:
        atomic_write_text(out, to_json(doc, indent=2) + "\n")
    emit_json(doc)
    if outcome.success:
        console.print(f"[green]{planner}[/green]: {outcome.waypoints} waypoints, "
                      f"{outcome.ee_path_length_m:.3f} m, {outcome.result.planning_time_s:.3f} s")
    else:
        console.print(f"[red]{planner}[/red]: no valid path ({outcome.validation.reason})")
        raise typer.Exit(1)


def sample_clearance(checker, problem: planning.PlanningProblem, path) -> float:
    """Smallest distance (m, margin included) from the densely interpolated path to any single
    predicted sample's arm capsules, not their merged envelope."""
    exact = checker.with_human(checker.human, merge_samples=False)
    dense = exact.densify(path, planning.validation_resolution(problem))
    return min(exact.clearance(q, among="human")[0] for q in dense)


def planners() -> None:
    """List the discovered planners as JSON: name, distribution, version, description."""
    emit_json(planning.describe())
