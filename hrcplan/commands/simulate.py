"""``hrcplan simulate``: the dynamic disassembly scenario in its three cases, with safety and smoothness metrics."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import numpy as np
import typer
from rich.table import Table

from hrcplan import planning
from hrcplan import workspace as wsmod
from hrcplan.commands import options
from hrcplan.errors import InputError
from hrcplan.experiments import simulate as sim
from hrcplan.experiments.trajectory import (DEFAULT_ACCELERATION_RAD_S2, DEFAULT_JERK_RAD_S3, DEFAULT_VELOCITY_RAD_S,
                                            Limits)
from hrcplan.io import console, emit_json, progress_bar
from hrcplan.scene import load_scene

ROWS = (("contact_cycles", "contact cycles", "{:.1f}"), ("contact_time_s", "contact time (s)", "{:.2f}"),
        ("min_clearance_m", "min clearance (m)", "{:.3f}"),
        ("reaction_lead_s", "reaction lead (s)", "{:+.2f}"),
        ("first_replan_after_reach_s", "first re-plan - reach start (s)", "{:+.2f}"),
        ("replans", "re-plans", "{:.1f}"), ("retreats", "retreats", "{:.2f}"), ("completion_time_s", "completion time (s)", "{:.2f}"),
        ("ee_path_length_m", "EE path length (m)", "{:.3f}"),
        ("mean_abs_acceleration_rad_s2", "|acc| (rad/s^2)", "{:.3e}"),
        ("mean_abs_jerk_rad_s3", "|jerk| (rad/s^3)", "{:.3e}"))


def register(app: typer.Typer, groups: dict[str, typer.Typer]) -> None:
    app.command("simulate")(simulate)


MAX_TRIALS = 10_000


def _positive(value: float, option: str, unit: str) -> float:
    if not 0 < value < float("inf"):
        raise InputError(f"must be finite and > 0 {unit}, got {value:g}", key=option)
    return value


def table(doc: dict) -> Table:
    """The summary of a ``hrcplan.simulate/2`` document: metrics (mean +- std over trials) by case."""
    t = Table(title=f"hrcplan simulate: motion {doc['motion']}, {doc['trials']} trial(s), planner {doc['planner']}, "
                    f"latency {doc['latency']}")
    t.add_column("metric")
    for case in doc["cases"]:
        t.add_column(case + (" (ablation)" if case in doc.get("ablations", {}) else ""), justify="right")
    for key, label, fmt in ROWS:
        cells = []
        for case in doc["cases"]:
            s = doc["summary"][case][key]
            cells.append("-" if s["mean"] is None else f"{fmt.format(s['mean'])} ± {fmt.format(s['std']).lstrip('+')}"
                         + ("" if s["n"] == doc["trials"] else f" (n={s['n']})"))
        t.add_row(label, *cells)
    for key, label in (("collision_free_trials", "collision-free trials"), ("completed_trials", "completed trials")):
        t.add_row(label, *[f"{doc['summary'][c][key]}/{doc['trials']}" for c in doc["cases"]])
    blind = doc.get("onset_to_arrival_s") or {}
    if blind.get("n"):  # what bounds the lead of a forecast that foresees no onset
        t.caption = (f"arrival - onset of the reach that brings the arm (the most lead a forecast foreseeing no onset "
                     f"can have): median {blind['median']:.2f} s (n={blind['n']})")
    return t


def simulate(path: Path = typer.Argument(..., help="workspace YAML file with a person ('-': standard input)"),
             motion: str = typer.Option(..., "--motion", help="A, B, a captured motion file ('-': text on standard "
                                        "input) or a motion dataset .npz"),
             cases: str = typer.Option(",".join(sim.CASES), "--cases", help="comma-separated: " + ", ".join(sim.CASES)
                                 + "; and forecasts no predictor makes (ablations): " + "; ".join(
                                     f"{c}: {d.removeprefix('ablation: ')}" for c, d in sim.ABLATIONS.items())
                                 + " (the last two need reach labels: motion A, B or a labelled dataset)"),
             trials: int = typer.Option(1, "--trials", help="trials (synthetic motions: one generator seed each)"),
             seed: int = typer.Option(0, "--seed", **options.SEED, help="random seed: trial motions, predictor samples, planners"),
             planner: Optional[str] = typer.Option(None, "--planner",
                                                   help="planner name (default: graph)"),
             latency: float = typer.Option(0.2, "--planning-latency",
                                           help="simulated time one plan costs (the least, with --latency measured), s"),
             latency_mode: str = typer.Option("fixed", "--latency",
                                              help="fixed (deterministic) or measured (the plan's wall time)"),
             max_velocity: float = typer.Option(DEFAULT_VELOCITY_RAD_S, "--max-velocity", help="joint speed limit, rad/s"),
             max_acceleration: float = typer.Option(DEFAULT_ACCELERATION_RAD_S2, "--max-acceleration",
                                                    help="joint acceleration limit, rad/s^2"),
             max_jerk: float = typer.Option(DEFAULT_JERK_RAD_S3, "--max-jerk", help="joint jerk limit, rad/s^3"),
             safety_acceleration: Optional[float] = typer.Option(None, "--safety-acceleration",
                                                       help="the speed and separation monitor's protective stop and "
                                                       "retreats, every case alike (the UR5's braking: 5; measured "
                                                       "in the README; default: --max-acceleration), rad/s^2"),
             safety_jerk: Optional[float] = typer.Option(None, "--safety-jerk",
                                               help="and their jerk limit (the UR5's: 50; default: --max-jerk), rad/s^3"),
             safety_velocity: Optional[float] = typer.Option(None, "--safety-velocity",
                                                   help="the monitor's retreats' joint speed limit (a UR5 joint: "
                                                   "3.14; default: --max-velocity), rad/s"),
             predicted_approach: Optional[float] = typer.Option(None, "--predicted-approach",
                                                      help="the predicted case's monitor also counts the forecast "
                                                      "arm's approach speed this far ahead (at least its reaction "
                                                      "and stop; measured in the README; default: off, the "
                                                      "measured speed alone), s"),
             predicted_widened: bool = typer.Option(False, "--predicted-approach-widened",
                                                    help="with --predicted-approach: of the forecast's capsules "
                                                    "widened by the calibrated radius, not of the mean arm"),
             steering: str = typer.Option(sim.Settings.steering, "--steering", help="how the forecast steers: "
                                          "speed (its clearance grows with the arm's forecast speed and travel) or "
                                          "monitor (the clearance the speed and separation monitor would ask: the "
                                          "forecast arm's approach toward the robot on its way times the monitor's "
                                          "reaction and stop; yields move off the arm's way first, a way round goes "
                                          "straight on once free; measured in the README)"),
             yield_wait: float = typer.Option(sim.Settings.yield_wait_s, "--yield-wait",
                                              callback=options.bounded(0.0, 60.0, " s", low_open=True),
                                              help="a yielding robot, or one the monitor let go, waits at most this "
                                              "long for a way free of the steering forecast, s"),
             placement: float = typer.Option(0.05, "--placement", help="the person stands within +- this of the "
                                             "workspace's place in x and y, per trial, m"),
             heading: float = typer.Option(8.6, "--heading", help="and turned within +- this about the vertical, deg"),
             commit: float = typer.Option(sim.Settings.commit_s, "--commit", help="the forecast's hard part: the "
                                          "robot's trajectory must be free of the arm forecast this far ahead; "
                                          "beyond, the forecast steers re-plans but does not stop the robot, s"),
             envelope: float = typer.Option(sim.Settings.envelope_s, "--envelope", help="the arm's envelope: a "
                                            "trajectory meeting the calibrated widening this far ahead is slowed "
                                            "or planned round if that is free of it (never stopped for it); at most "
                                            "0.5 (the default, the steering forecast's own) it is off; 1.0 is measured "
                                            "in the README, s"),
             lead_in: float = typer.Option(sim.Settings.lead_in_s, "--lead-in", callback=options.bounded(0.0, 2.0, " s"),
                                           help=f"the {sim.LEAD_IN} ablation is told a reach's onset this far ahead "
                                           "(default: the synthetic motions' longest lead-in), s"),
             horizon: float = typer.Option(14.0, "--horizon", callback=options.bounded(0.0, 3_600.0, " s", low_open=True),
                                           help="simulated time after the robot starts, s"),
             jsonl: Optional[Path] = typer.Option(None, "--jsonl", callback=options.output_file, help="also write each trial's document here "
                                                  "(one JSON line) as it finishes"),
             planner_weights: Optional[Path] = typer.Option(None, "--planner-weights", help="trained weights for the "
                                                            "planner (a folder from `hrcplan train planner`)"),
             predictor: Optional[str] = typer.Option(None, "--predictor", help="the arm predictor's folder (from "
                                                     "`hrcplan train predictor`; default: the shipped one)"),
             plot: Optional[Path] = typer.Option(None, "--plot", callback=options.output_folder, help="write PNGs of trial 0 into this folder"),
             animate: Optional[Path] = typer.Option(None, "--animate", callback=options.output_file, help="write an animation of trial 0 (.gif or .html)")
             ) -> None:
    """Replay the person's motion at 25 Hz while the robot carries its part from start to goal, re-planning
    when the path ahead collides with the arm (ignored / current pose / predicted samples); JSON on stdout."""
    case_list = sim.parse_cases(cases)
    sim.check_reach_labels(motion, case_list)
    if trials < 1:
        raise InputError(f"must be >= 1, got {trials}", key="--trials")
    if trials > MAX_TRIALS:
        raise InputError(f"must be <= {MAX_TRIALS}, got {trials}", key="--trials")
    for value, option, unit in ((latency, "--planning-latency", "s"), (max_velocity, "--max-velocity", "rad/s"),
                                (max_acceleration, "--max-acceleration", "rad/s^2"), (max_jerk, "--max-jerk", "rad/s^3"),
                                (horizon, "--horizon", "s"), (commit, "--commit", "s"),
                                (envelope, "--envelope", "s")):
        _positive(value, option, unit)
    for value, option, unit in ((safety_acceleration, "--safety-acceleration", "rad/s^2"),
                                (safety_jerk, "--safety-jerk", "rad/s^3"),
                                (safety_velocity, "--safety-velocity", "rad/s"),
                                (predicted_approach, "--predicted-approach", "s")):
        if value is not None:
            _positive(value, option, unit)
    if steering not in sim.STEERINGS:
        raise InputError(f"expected {' or '.join(sim.STEERINGS)}, got {steering!r}", key="--steering")
    if predicted_widened and predicted_approach is None:
        raise InputError("needs --predicted-approach (how far ahead the forecast's approach counts)",
                         key="--predicted-approach-widened")
    for value, option, unit in ((placement, "--placement", "m"), (heading, "--heading", "deg")):
        if not value >= 0:
            raise InputError(f"must be >= 0 {unit}, got {value:g}", key=option)
    if latency_mode not in sim.LATENCIES:
        raise InputError(f"expected {' or '.join(sim.LATENCIES)}, got {latency_mode!r}", key="--latency")
    if animate is not None and animate.suffix.lower() not in (".gif", ".html"):
        raise InputError("the animation must be a .gif or .html file", animate, "--animate")
    planning.check_weights(planner_weights, [planner or planning.DEFAULT_PLANNER])
    if predictor is not None:
        sim.load_predictor(predictor)  # a bad folder: one line, exit 2, before anything runs or is written
    ws = wsmod.load(path)
    scene = load_scene(ws, human="none")
    settings = sim.Settings(Limits.uniform(scene.robot.dof, max_velocity, max_acceleration, max_jerk),
                            planner or planning.DEFAULT_PLANNER, latency, latency_mode, ws.planning.time_limit_s,
                            horizon, resolution_rad=ws.planning.resolution_rad, placement_m=placement,
                            heading_rad=float(np.radians(heading)), commit_s=commit, envelope_s=envelope,
                            safety_acceleration_rad_s2=safety_acceleration, safety_jerk_rad_s3=safety_jerk,
                            safety_velocity_rad_s=safety_velocity, predicted_approach_s=predicted_approach,
                            predicted_approach_widened=predicted_widened, steering=steering,
                            yield_wait_s=yield_wait, lead_in_s=lead_in,
                            planner_weights=None if planner_weights is None else str(planner_weights),
                            predictor=predictor)
    with progress_bar("simulate", "{task.description}", elapsed=True) as progress:
        bar = progress.add_task("", total=trials * len(case_list))
        doc, runs, motions = sim.simulate(scene, motion, case_list, trials, seed, settings,
                                          lambda i, c: progress.update(bar, advance=1,
                                                                       description=f"trial {i + 1}/{trials} {c}"),
                                          jsonl)
    emit_json(doc)
    console.print(table(doc))
    if plot is not None or animate is not None:
        from hrcplan.experiments import simulate_plots

        reach = doc["per_trial"][0]["reach_start_s"]
        if plot is not None:
            for written in simulate_plots.plot_runs(runs[0], scene.robot, motions[0], reach, plot):
                console.print(f"wrote {written}")
        if animate is not None:
            simulate_plots.animate(runs[0], scene.robot, ws.obstacles, motions[0], animate)
            console.print(f"wrote {animate}")
