"""The graph planner beside RRT, RRT-Connect, BFMT* and RRT* on static workspaces held out from its
training, measured side by side in one run.

    python benchmarks/graph_planner.py [--scenarios 10] [--time-limit 5] [--seed 0]

For each seeded random start/goal pair whose straight line is blocked (the easy ones say
nothing): ``graph`` (shipped weights) first; then BFMT* stopped at
+10 % of graph's EE path length (the paper's rule), RRT and RRT-Connect at their first solution,
and RRT* given ten times graph's planning time. Prints success (graph: neural-only and with
repair), median planning time and median EE path length per planner, and the ratios the issue
asks about. Every path is validated by the core (planning.solve).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from hrcplan import workspace
from hrcplan.collision import CollisionChecker
from hrcplan.scenarios import scenarios
from hrcplan.planning import PlanningProblem, get_planner, solve
from hrcplan.robot import load_robot

ROOT = Path(__file__).resolve().parents[1]
HELD_OUT = ["03_boxes", "07_pipes", "11_corner"]  # not in the shipped model's training data


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", type=int, default=10, help="per workspace")
    ap.add_argument("--time-limit", type=float, default=5.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workspaces", nargs="*", default=[str(ROOT / "workspaces" / "static" / f"{n}.yaml")
                                                          for n in HELD_OUT])
    args = ap.parse_args()
    planners = {n: get_planner(n) for n in ("graph", "rrt", "rrtconnect", "bfmt", "rrtstar")}
    rows = {n: [] for n in planners}
    neural_only = []
    for w, path in enumerate(args.workspaces):
        ws = workspace.load(path)
        robot = load_robot(ws.robot, ws.path)
        checker = CollisionChecker(robot, ws.obstacles, threads=1)
        for s, (start, goal) in enumerate(scenarios(checker, args.scenarios, args.seed * 1000 + w, detour=True)):
            def run(name, limit=args.time_limit, threshold=None):
                o = solve(planners[name], PlanningProblem(checker, start, goal, limit, args.seed + s,
                                                          threshold))
                rows[name].append((o.success, o.result.planning_time_s, o.ee_path_length_m))
                return o

            g = run("graph")
            neural_only.append(bool(g.success and g.result.stats.get("neural_only")))
            threshold = 1.1 * g.ee_path_length_m if g.success else None
            run("bfmt", threshold=threshold)
            run("rrt")
            run("rrtconnect")
            run("rrtstar", limit=max(0.1, 10 * g.result.planning_time_s))
    summary = {}
    for name, r in rows.items():
        ok = np.array([x[0] for x in r])
        t = np.array([x[1] for x in r])
        length = np.array([x[2] for x in r])
        summary[name] = {"runs": len(r), "success_rate": float(ok.mean()),
                         "median_time_s": float(np.median(t[ok])) if ok.any() else None,
                         "median_ee_length_m": float(np.median(length[ok])) if ok.any() else None}
    summary["graph"]["neural_only_success_rate"] = float(np.mean(neural_only))
    print(f"{'planner':>11} {'runs':>5} {'success':>8} {'median time s':>14} {'median EE m':>12}")
    for name, s in summary.items():
        fmt = lambda v, f: f"{v:{f}}" if v is not None else "-"  # noqa: E731
        print(f"{name:>11} {s['runs']:>5} {s['success_rate']:>8.1%} {fmt(s['median_time_s'], '14.3f')} "
              f"{fmt(s['median_ee_length_m'], '12.3f')}")
    print(f"graph neural-only success {summary['graph']['neural_only_success_rate']:.1%}")
    g, b, r, rs = (summary[n] for n in ("graph", "bfmt", "rrt", "rrtstar"))
    if g["median_time_s"] and b["median_time_s"]:
        print(f"graph time / BFMT* time: {g['median_time_s'] / b['median_time_s']:.2f}x; "
              f"graph time / RRT time: {g['median_time_s'] / r['median_time_s']:.2f}x")
    if g["median_ee_length_m"] and rs["median_ee_length_m"]:
        print(f"graph EE length / RRT* (10x graph's time) EE length: "
              f"{g['median_ee_length_m'] / rs['median_ee_length_m']:.3f}")
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
