"""The OMPL planners on the static workspaces: median planning time, EE path length and success, one run.

    python benchmarks/planners.py [--scenarios 2] [--time-limit 2] [--seed 0] [--threads 1]
                                  [--planners rrt,rrtstar,bfmt,rrtconnect] [--cost-factor F]

Built on the experiment harness (:mod:`hrcplan.experiments.harness`), as ``hrcplan compare`` is.
Scenario 0 of a workspace is its own task; the others are seeded collision-free start/goal pairs
(:func:`hrcplan.scenarios.scenarios`, seeded by --seed and the workspace's name). Every planner gets
the same scenarios and the same checker (the person's arm, if any, at its current pose). Success
means the core validated the path. With --cost-factor, RRT* and BFMT* stop once their EE path is
within F times the length of RRT-Connect's path on the same scenario (the paper uses +10 % of its
graph planner's). The checker runs on --threads threads (1 by default: a motion is a small batch,
and small batches get slower spread over threads, far slower when another process holds a core).
A table goes to stderr, the JSON document (schema hrcplan.bench.planners/1) to stdout.
"""

from __future__ import annotations

import argparse

import numpy as np
from rich.table import Table

from hrcplan import planning, workspace
from hrcplan.experiments import harness
from hrcplan.io import console, emit_json
from hrcplan.scenarios import scenarios
from hrcplan.scene import load_scene

REFERENCE = "rrtconnect"


def median(values) -> float:
    return float(np.median(values)) if len(values) else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", type=int, default=2, help="per workspace")
    ap.add_argument("--time-limit", type=float, default=2.0, help="s per query")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--planners", default="rrt,rrtstar,bfmt,rrtconnect")
    ap.add_argument("--cost-factor", type=float, default=None)
    ap.add_argument("--workspaces", nargs="*", default=[str(p) for p in harness.shipped_workspaces("static")])
    args = ap.parse_args()
    names = args.planners.split(",")
    rule = harness.ThresholdRule(REFERENCE, args.cost_factor or 1.0,
                                 harness.ThresholdRule().planners if args.cost_factor else ())
    run_names = names + ([REFERENCE] if args.cost_factor and REFERENCE not in names else [])
    planners = {n: planning.get_planner(n) for n in run_names}
    runs = []
    for ws_path in args.workspaces:
        scene = load_scene(workspace.load(ws_path), threads=args.threads)
        name = scene.workspace.name
        pairs = [(scene.start, scene.goal)] + scenarios(scene.checker, args.scenarios - 1,
                                                        harness.scenario_seed(args.seed, name))
        for k, (start, goal) in enumerate(pairs):
            for run in harness.run_scenario(run_names, planners.__getitem__, scene.checker, start, goal,
                                            args.time_limit, harness.scenario_seed(args.seed, name, k),
                                            scene.workspace.planning.resolution_rad, rule):
                if run.planner not in names:
                    continue
                runs.append({"workspace": name, "scenario": k, **run.fields()})
                console.print(f"{name} #{k} {run.planner}: {'ok' if run.outcome.success else 'FAIL'} "
                              f"{run.outcome.result.planning_time_s:.2f} s {run.outcome.ee_path_length_m:.2f} m",
                              highlight=False)

    summary = []
    table = Table("planner", "workspace", "success", "median time (s)", "median EE length (m)")
    for name in names:
        for ws in [None] + list(dict.fromkeys(r["workspace"] for r in runs)):
            rows = [r for r in runs if r["planner"] == name and ws in (None, r["workspace"])]
            ok = [r for r in rows if r["success"]]
            row = {"planner": name, "workspace": ws or "all", "runs": len(rows), "success_rate": len(ok) / len(rows),
                   "median_planning_time_s": median([r["planning_time_s"] for r in rows]),
                   "median_ee_path_length_m": median([r["ee_path_length_m"] for r in ok])}
            summary.append(row)
            table.add_row(name, row["workspace"], f"{len(ok)}/{len(rows)}", f"{row['median_planning_time_s']:.3f}",
                          f"{row['median_ee_path_length_m']:.3f}")
    console.print(table)
    emit_json({"schema": "hrcplan.bench.planners/1", "time_limit_s": args.time_limit, "seed": args.seed,
               "threads": args.threads, "scenarios_per_workspace": args.scenarios, "cost_factor": args.cost_factor,
               "summary": summary, "runs": runs})


if __name__ == "__main__":
    main()
