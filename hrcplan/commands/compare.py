"""The compare command: the paper's planner table (Table I) on seeded scenarios, in parallel."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from hrcplan import settings
from hrcplan.commands import options
from hrcplan.io import console, emit_json


def register(app: typer.Typer, groups: dict[str, typer.Typer]) -> None:
    app.command("compare")(compare_cmd)


def compare_cmd(
        files: Optional[list[Path]] = typer.Argument(
            None, metavar="WS.yaml", help="workspace files (default: the shipped static workspaces)", show_default=False),
        planners: str = typer.Option(",".join(settings.COMPARE_PLANNERS), "--planners",
                                     help="comma-separated planner names (setting: HRCPLAN_COMPARE_PLANNERS)"),
        scenarios: int = typer.Option(10, "--scenarios", min=1, max=10_000, help="random start/goal pairs per workspace"),
        seed: int = typer.Option(0, "--seed", **options.SEED, help="seed of the scenarios and the planners"),
        time_limit: Optional[float] = typer.Option(None, "--time-limit", callback=options.time_limit,
                                                   help="s per run (default: each workspace's planning.time_limit_s)"),
        reference: str = typer.Option(settings.REFERENCE_PLANNER, "--reference",
                                      help="planner whose EE path length (+10 %) is RRT*'s and BFMT*'s cost threshold"),
        workers: int = typer.Option(1, "--workers", min=1, max=256, help="parallel workers (processes, or Ray CPUs for a local Ray)"),
        executor: str = typer.Option("processes", "--executor", help="processes | ray"),
        ray_address: Optional[str] = typer.Option(None, "--ray-address",
                                                  help="Ray cluster address (with --executor ray)"),
        jsonl: Optional[Path] = typer.Option(None, "--jsonl", callback=options.output_file,
                                             help="a JSON row per run, appended as runs finish (anew unless --resume)"),
        resume: bool = typer.Option(False, "--resume", help="keep the runs already in --jsonl, run the rest"),
        db: Optional[Path] = typer.Option(None, "--db", callback=options.output_file,
                                          help="also write an OMPL benchmark database (sqlite, for Planner Arena)"),
        plot: Optional[Path] = typer.Option(None, "--plot", callback=options.output_file,
                                            help="also write box plots of time and length (PNG)"),
        paper: bool = typer.Option(False, "--paper", help="show the paper's Table I figures beside ours"),
        planner_weights: Optional[Path] = typer.Option(None, "--planner-weights", help="trained weights (a folder from "
                                                       "`hrcplan train planner`) for the planners that take them")) -> None:
    """Run every planner on the same seeded scenarios; a table on stderr, the summary as JSON on stdout."""
    from hrcplan.experiments import compare as cmp

    settings = cmp.CompareSettings(tuple(p.strip() for p in planners.split(",") if p.strip()), scenarios, seed,
                                   time_limit, reference,
                                   planner_weights=None if planner_weights is None else str(planner_weights))
    result, summary = cmp.run_comparison(files, settings, workers, executor, ray_address, jsonl, resume, db=db,
                                         plot_file=plot, paper=paper)
    console.print(cmp.table(summary, settings, paper))
    console.print(f"{len(result.rows)} runs ({result.resumed} resumed) in {result.wall_time_s:.1f} s", highlight=False)
    emit_json(summary)
