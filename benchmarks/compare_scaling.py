"""Wall time of `hrcplan compare` on 1 and on 2 worker processes, the same runs, in one run; and the ratio.

    python benchmarks/compare_scaling.py [--workspaces 4] [--scenarios 2] [--time-limit 1] [--seed 0]
                                         [--planners rrtconnect,rrt,rrtstar,bfmt] [--reference rrtconnect]

The first --workspaces static workspaces, --scenarios scenarios each; RRT* and BFMT* get +10 % of
the reference planner's length. Both runs must give the same outcomes (runs at the time limit
aside, whose result depends on speed), so the check is printed too. Wall time includes starting
the worker processes (spawn: each imports hrcplan and loads the robot, a few seconds).
A line on stderr, the JSON document (schema hrcplan.bench.compare_scaling/1) on stdout.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

from hrcplan.experiments import compare as cmp
from hrcplan.io import console, emit_json

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workspaces", type=int, default=4)
    ap.add_argument("--scenarios", type=int, default=2)
    ap.add_argument("--time-limit", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--planners", default="rrtconnect,rrt,rrtstar,bfmt")
    ap.add_argument("--reference", default="rrtconnect")
    args = ap.parse_args()
    files = sorted((ROOT / "workspaces" / "static").glob("*.yaml"))[: args.workspaces]
    settings = cmp.CompareSettings(tuple(args.planners.split(",")), args.scenarios, args.seed, args.time_limit,
                                   args.reference)
    workspaces = cmp.load_workspaces(files)
    results = {w: cmp.compare(workspaces, settings, workers=w) for w in (1, 2)}
    wall = {w: r.wall_time_s for w, r in results.items()}
    before_limit = [(a, b) for a, b in zip(results[1].rows, results[2].rows)
                    if max(a["planning_time_s"], b["planning_time_s"]) < 0.9 * a["time_limit_s"]]
    same = all(a["success"] == b["success"] and a["ee_path_length_m"] == b["ee_path_length_m"] for a, b in before_limit)
    doc = {"schema": "hrcplan.bench.compare_scaling/1", "cpus": len(os.sched_getaffinity(0)),
           "load_average_1min": os.getloadavg()[0], "workspaces": [w.name for _, _, w in workspaces],
           "scenarios": args.scenarios, "planners": list(settings.planners), "runs": len(results[1].rows),
           "time_limit_s": args.time_limit, "wall_time_s": {"workers_1": wall[1], "workers_2": wall[2]},
           "speedup": wall[1] / wall[2], "same_outcomes_before_the_time_limit": same}
    console.print(f"{doc['runs']} runs: 1 worker {wall[1]:.1f} s, 2 workers {wall[2]:.1f} s, "
                  f"speedup {doc['speedup']:.2f}x (same outcomes: {same})", highlight=False)
    emit_json(doc)


if __name__ == "__main__":
    main()
