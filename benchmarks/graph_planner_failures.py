"""Where the graph planner's neural phase fails: a diagnosis on validation workspaces.

    python benchmarks/graph_planner_failures.py [--weights FOLDER] [--proposer network|straight]
                                                [--random 5] [--disassembly 5] [--per 6] [--seed 7]

Workspaces: ``expert_workspaces(random, disassembly, seed)`` (seed 7: the validation workspaces
weights are selected on, never the benchmark's held-out ones nor seed 0's training ones); per
workspace ``per`` start/goal pairs whose straight line is blocked. Each query's neural phase
(:func:`hrcplan_gnn.planner.neural_bidirectional`, the planner's defaults: candidates, retry,
follow, join, wait, budget) is run once and observed at every iteration: per branch, the proposer's own steps from the
tip toward the other tip (the network's hypotheses in rank order, or the straight step) are checked
by the core's checker, beside the straight step, and their progress (how much nearer, in rad,
Euclidean in joint space, the step gets to the other tip) is recorded, and whether the step the
branch took circles (:func:`hrcplan_gnn.dagger.circles`). Queries are grouped by outcome
(connected with proposer steps only, connected with random steps, not connected), and the failures
by whether the tips ever came within ``CLOSE_RAD`` of each other. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import zlib

import numpy as np

from hrcplan.collision import CollisionChecker
from hrcplan.errors import InputError
from hrcplan.planning import PlanningProblem
from hrcplan.robot import load_robot
from hrcplan.scenarios import scenarios
from hrcplan.scene import current_arm
from hrcplan.workspace import MAX_TIME_LIMIT_S
from hrcplan_gnn.dagger import circles
from hrcplan_gnn.deadline import Deadline, TimedValidity
from hrcplan_gnn.graph import graph_arm, scene_graph
from hrcplan_gnn.pipeline import expert_workspaces
from hrcplan_gnn.planner import GraphPlanner, _Proposals, limit_step, neural_bidirectional

CLOSE_RAD = 1.5  # tips that came this near each other (Euclidean, joint space) "met"


def observe_query(planner: GraphPlanner, robot, checker, obstacles, arm, start, goal, seed: int,
                  time_s: float, resolution_rad: float) -> dict:
    """One query's neural phase with per-iteration records (see the module)."""
    problem = PlanningProblem(checker, start, goal, time_s, seed, resolution_rad=resolution_rad)
    deadline = Deadline(time_s)
    validity = TimedValidity(problem.validity, deadline)
    proposals = _Proposals(planner.net, scene_graph(robot.dof, obstacles, graph_arm(arm)), robot, planner.proposer,
                           planner.perturbations, np.random.default_rng(seed), planner.match_candidates)
    rows, taken_all, dist = [], [], []

    def observe(tips, targets, taken, branches):
        own = proposals.retry(tips, targets)  # the proposer's steps toward the other tip, ranked
        straight = tips + limit_step(targets - tips, proposals.max_step)
        for b in range(2):
            d0 = np.linalg.norm(targets[b] - tips[b])
            ok = [validity.motion_valid(tips[b], c, resolution_rad) for c in own[b]]
            gain = [d0 - np.linalg.norm(targets[b] - c) for c in own[b]]
            rows.append({"top_valid": ok[0], "any_valid": any(ok),
                         "straight_valid": validity.motion_valid(tips[b], straight[b], resolution_rad),
                         "top_progress": gain[0], "straight_progress": d0 - np.linalg.norm(targets[b] - straight[b]),
                         "best_valid_progress": max((g for g, v in zip(gain, ok) if v), default=np.nan)})
            taken_all.append("circling" if taken[b] == "proposer" and circles(branches[b]) else str(taken[b]))
        dist.append(float(np.linalg.norm(branches[0][-1] - branches[1][-1])))

    stats = {"rejected_states": 0, "rejected_motions": 0, "proposer_steps": 0, "random_steps": 0}
    _, connected = neural_bidirectional(proposals, validity, start, goal, resolution_rad, planner.max_iters, deadline,
                                        stats, planner.budget, observe, **planner.phase_options)
    outcome = ("not connected" if not connected else "connected, proposer steps only" if not stats["random_steps"]
               else "connected with random steps")
    return {"outcome": outcome, "rows": rows, "taken": taken_all, "closest_tips_rad": min(dist, default=np.nan)}


def summary(queries: list[dict]) -> dict:
    """Per-step shares and mean progress over the queries' branch iterations."""
    rows = [r for q in queries for r in q["rows"]]
    taken = [t for q in queries for t in q["taken"]]
    if not rows:
        return {"queries": len(queries)}
    mean = lambda k: float(np.nanmean([r[k] for r in rows]))  # noqa: E731
    steps = {k: taken.count(k) for k in ("proposer", "circling", "random", "None")}
    return {"queries": len(queries), "branch_iterations": len(rows),
            "proposer_top_valid": mean("top_valid"), "proposer_any_valid": mean("any_valid"),
            "straight_valid": mean("straight_valid"), "top_progress_rad": mean("top_progress"),
            "best_valid_progress_rad": mean("best_valid_progress"), "straight_progress_rad": mean("straight_progress"),
            "steps_taken": {"proposer, not circling": steps["proposer"], "proposer, circling": steps["circling"],
                            "random": steps["random"], "none (stuck)": steps["None"]},
            "circling_share_of_proposer_steps": steps["circling"] / max(steps["proposer"] + steps["circling"], 1)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--weights", default=None, help="graph-planner checkpoint folder (default: shipped)")
    ap.add_argument("--proposer", choices=("network", "straight"), default="network")
    ap.add_argument("--random", type=int, default=5, help="random validation workspaces")
    ap.add_argument("--disassembly", type=int, default=5, help="disassembly-layout validation workspaces")
    ap.add_argument("--per", type=int, default=6, help="blocked queries per workspace")
    ap.add_argument("--time-limit", type=float, default=5.0)
    ap.add_argument("--seed", type=int, default=7, help="workspace seed (7: validation; 0 are training's)")
    args = ap.parse_args()
    if args.per < 1 or min(args.random, args.disassembly) < 0 or args.random + args.disassembly < 1:
        ap.error("--per must be >= 1, --random and --disassembly >= 0 and not both 0")
    if not 0 < args.time_limit <= MAX_TIME_LIMIT_S:
        ap.error(f"--time-limit: {args.time_limit:g}: must be in (0, {MAX_TIME_LIMIT_S:g}] s")
    planner = GraphPlanner(args.weights, proposer=args.proposer)
    try:  # loaded here, so that a wrong folder is one line, not a traceback mid-run
        planner.net
    except InputError as exc:
        ap.error(f"--weights: {exc}")
    robot, res, queries = load_robot(), 0.02, []
    for ws in expert_workspaces(None, args.random, args.disassembly, args.seed):
        arm = current_arm(ws) if ws.human is not None else None
        checker = CollisionChecker(robot, ws.obstacles, arm, threads=1)
        pairs = scenarios(checker, args.per, zlib.crc32(ws.name.encode()) % 1000 + args.seed, detour=True,
                          resolution_rad=res)
        for k, (s, g) in enumerate(pairs):
            queries.append(observe_query(planner, robot, checker, ws.obstacles, arm, s, g, 1000 * k + 1,
                                         args.time_limit, res))
    groups = {o: [q for q in queries if q["outcome"] == o] for o in
              ("connected, proposer steps only", "connected with random steps", "not connected")}
    failed = [q for q in queries if q["outcome"] != "connected, proposer steps only"]
    out = {"schema": "hrcplan.bench.graph_planner_failures/1", "weights": args.weights or "shipped",
           "proposer": args.proposer, "queries": len(queries), "close_rad": CLOSE_RAD,
           "by_outcome": {o: summary(g) for o, g in groups.items()},
           "failures_tips_met": summary([q for q in failed if q["closest_tips_rad"] < CLOSE_RAD]),
           "failures_tips_apart": summary([q for q in failed if not q["closest_tips_rad"] < CLOSE_RAD])}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
