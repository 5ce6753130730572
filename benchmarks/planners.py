"""The OMPL planners on the static workspaces: median planning time, EE path length and success, one run.

    python benchmarks/planners.py [--scenarios 2] [--time-limit 2] [--seed 0] [--threads 1]
                                  [--planners rrt,rrtstar,bfmt,rrtconnect] [--cost-factor F]

Scenario 0 of a workspace is its own task; the others are random collision-free start/goal pairs above
the workstation (uniform in the joint limits, drawn with --seed). Every planner gets the same scenarios and the
same checker (the person's arm, if any, at its current pose). Success means the core validated
the path. With --cost-factor, RRT* and BFMT* stop once their EE path is within F times the length
of RRT-Connect's path on the same scenario (the paper uses +10 % of its graph planner's).
The checker runs on --threads threads (1 by default: a motion is a small batch, and small
batches get slower spread over threads, far slower when another process holds a core).
A table goes to stderr, the JSON document (schema hrcplan.bench.planners/1) to stdout.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from rich.table import Table

from hrcplan import planning, workspace
from hrcplan.io import console, emit_json
from hrcplan.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = "rrtconnect"


def above_table(robot, q: np.ndarray) -> bool:
    """Whether every joint origin and the end effector are above z = 0 (the workstation top): random
    configurations below it are collision-free but cut off from the task by the workstation."""
    return bool(np.all(robot.joint_positions(q)[:, 2] > 0) and robot.ee_position(q)[2] > 0)


def scenarios(scene, count: int, rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """The workspace's start/goal, then ``count - 1`` random collision-free pairs above the workstation:
    [(start (dof,), goal (dof,))] rad."""
    pairs = [(scene.start, scene.goal)]
    lo, hi = scene.robot.lower, scene.robot.upper
    while len(pairs) < count:
        qs = rng.uniform(lo, hi, (64, len(lo)))
        free = [q for q in qs[scene.checker.valid_batch(qs)] if above_table(scene.robot, q)]
        pairs += [(a, b) for a, b in zip(free[0::2], free[1::2])][: count - len(pairs)]
    return pairs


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
    ap.add_argument("--workspaces", nargs="*",
                    default=sorted(str(p) for p in (ROOT / "workspaces" / "static").glob("*.yaml")))
    args = ap.parse_args()
    names = args.planners.split(",")
    planners = {n: planning.get_planner(n) for n in set(names) | ({REFERENCE} if args.cost_factor else set())}
    rng = np.random.default_rng(args.seed)
    runs = []
    for ws_path in args.workspaces:
        scene = load_scene(workspace.load(ws_path))
        checker = scene.checker.with_human(scene.checker.human)
        checker.threads = args.threads
        for k, (start, goal) in enumerate(scenarios(scene, args.scenarios, rng)):
            seed = args.seed + k
            threshold = None
            if args.cost_factor:
                ref = planning.solve(planners[REFERENCE], planning.PlanningProblem(checker, start, goal, args.time_limit, seed))
                threshold = args.cost_factor * ref.ee_path_length_m if ref.success else None
            for name in names:
                problem = planning.PlanningProblem(checker, start, goal, args.time_limit, seed,
                                                   threshold, scene.workspace.planning.resolution_rad)
                out = planning.solve(planners[name], problem)
                runs.append({"workspace": scene.workspace.name, "scenario": k, "planner": name, "seed": seed,
                             "success": out.success, "planning_time_s": out.result.planning_time_s,
                             "ee_path_length_m": out.ee_path_length_m, "cost_threshold_m": threshold})
                console.print(f"{scene.workspace.name} #{k} {name}: {'ok' if out.success else 'FAIL'} "
                              f"{out.result.planning_time_s:.2f} s {out.ee_path_length_m:.2f} m", highlight=False)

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
