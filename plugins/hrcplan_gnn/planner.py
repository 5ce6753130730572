"""The ``graph`` planner: bidirectional neural planning on the workspace graph (paper Sec. IV-D), made
complete by repair.

1. Neural bidirectional planning: two branches grow from the start and the goal; each iteration the
   GCN proposes the next configuration of one branch toward the other branch's tip (a step of at
   most ``max_step_rad``), and a straight connection between the two tips is tried with
   collision-checked interpolation; when it is free the branches are stitched. When the budget
   runs out first, both branches are kept and the gap between their tips goes to repair.
2. Lazy state contraction: waypoints whose neighbours connect directly are dropped (and, at
   the end, a few seeded random shortcuts).
3. Neural re-planning: every infeasible segment (such a gap) is re-planned, again
   bidirectionally, between its ends (invalid waypoints are dropped first).
4. Classical fallback: what is still infeasible is planned by an OMPL plugin found through the
   registry (RRT-Connect), so the planner is complete as far as its fallback is.

``stats`` say how much of the path was neural and how much repair.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import torch

from hrcplan_gnn.graph import SceneGraph, graph_arm, scene_graph, state_features
from hrcplan.errors import InputError
from hrcplan.paths import contract, shortcut
from hrcplan.planning import PlanningProblem, PlanResult, Validity, get_planner, validation_resolution
from hrcplan_gnn.model import GraphConv, GraphPlannerNet

FALLBACK = "rrtconnect"


def shipped_dir() -> Path:
    """The shipped weights: the plugin's package data (hrcplan_gnn/weights), in a checkout or a wheel."""
    from importlib.resources import files

    return Path(str(files("hrcplan_gnn") / "weights"))


class _Policy:
    """The GCN on one scene: next configuration for a branch tip heading to a target."""

    def __init__(self, net: GraphPlannerNet, scene: SceneGraph, robot):
        self.net, self.robot = net, robot
        self.mask = torch.ones(1, len(scene.a), dtype=torch.bool)
        self.a_norm = GraphConv.normalised_adjacency(torch.as_tensor(scene.a)[None], self.mask)
        self.h_scene = torch.as_tensor(scene.h_scene)
        self.max_step = net.config.max_step_rad
        self.calls = 0

    @torch.no_grad()
    def step(self, q: np.ndarray, target: np.ndarray) -> np.ndarray:
        """The next configuration from ``q`` toward ``target`` (rad), at most ``max_step`` away."""
        if np.abs(target - q).max() <= self.max_step:  # within one step: land on the target
            return target.copy()
        self.calls += 1
        h = torch.cat([torch.as_tensor(state_features(self.robot, q, target)), self.h_scene])[None]
        t = lambda x: torch.as_tensor(x, dtype=torch.float32)[None]  # noqa: E731
        d = self.net.forward_normalised(h, self.a_norm, self.mask, t(q), t(target))[0].numpy().astype(float)
        return q + d * min(1.0, self.max_step / max(np.abs(d).max(), 1e-12))


def neural_bidirectional(policy: _Policy, checker: Validity, start: np.ndarray, goal: np.ndarray,
                         resolution: float, max_iters: int, deadline: float) -> tuple[np.ndarray, bool]:
    """Grow branches from both ends with the policy until their tips connect.

    Returns the stitched path (L, dof) and whether it is connected; if not, the path is both
    branches with one infeasible gap between their tips, for repair to close. Steps into invalid
    configurations are not taken (that branch waits a turn). The budget is ``max_iters`` or, if
    fewer, four times the steps a straight line would take plus 8, so a policy that cannot find
    the way hands over to repair early."""
    branches = [[start], [goal]]  # from the start, from the goal
    straight_steps = int(np.ceil(np.abs(goal - start).max() / policy.max_step))
    connected = False
    for it in range(min(max_iters, 4 * straight_steps + 8)):
        if time.perf_counter() > deadline:
            break
        if checker.motion_valid(branches[0][-1], branches[1][-1], resolution):
            connected = True
            break
        grow, other = branches[it % 2], branches[1 - it % 2]
        q_new = policy.step(grow[-1], other[-1])
        if checker.is_valid(q_new) and checker.motion_valid(grow[-1], q_new, resolution):
            grow.append(q_new)
    return np.array(branches[0] + branches[1][::-1]), connected


class GraphPlanner:
    """Bidirectional GCN planning on the workspace graph with contraction, neural re-planning and
    an OMPL fallback (paper Sec. IV, extended to completeness)."""

    name = "graph"
    description = "GCN on the workspace graph, bidirectional, with lazy contraction, neural re-planning and an OMPL fallback"

    def __init__(self, weights: str | Path | None = None, max_iters: int = 60, replan_depth: int = 1,
                 shortcut_attempts: int = 30):
        self.weights = weights
        self.max_iters = max_iters
        self.replan_depth = replan_depth
        self.shortcut_attempts = shortcut_attempts
        self._net = None

    @property
    def net(self) -> GraphPlannerNet:
        """The network, loaded on first use (listing the planner needs no weights)."""
        if self._net is None:
            from hrcplan_gnn.training import load

            self._net, self.meta = load(self.weights or shipped_dir())
        return self._net

    def plan(self, problem: PlanningProblem) -> PlanResult:
        t0 = time.perf_counter()
        deadline = t0 + problem.time_limit_s
        torch.set_num_threads(1)
        if self.net.config.dof != problem.robot.dof:
            raise InputError(f"the graph planner's weights are for {self.net.config.dof}-joint robots, not "
                             f"{problem.robot.name} ({problem.robot.dof} joints): train weights for it with "
                             "`hrcplan dataset paths --workspaces WS.yaml --out paths.npz` and "
                             "`hrcplan train planner --data paths.npz --out DIR`, or plan with --planner rrtconnect",
                             key="--planner")
        checker, res = problem.validity, problem.resolution_rad
        scene = scene_graph(problem.robot.dof, list(problem.scene.obstacles), graph_arm(problem.scene.arm))
        policy = _Policy(self.net, scene, problem.robot)
        stats = {"neural_path": False, "neural_waypoints": 0, "replanned_segments": 0, "fallback_segments": 0,
                 "network_calls": 0}
        path, connected = neural_bidirectional(policy, checker, problem.start, problem.goal, res, self.max_iters,
                                               deadline)
        stats["neural_path"] = connected
        stats["neural_waypoints"] = len(path) - 2
        path = self._repair(path, policy, checker, res, deadline, stats, problem)
        if path is not None:
            path = shortcut(path, checker, res, np.random.default_rng(problem.seed), self.shortcut_attempts)
            fine = validation_resolution(problem)  # the core will check there: close what only it would see
            if checker.first_invalid(path, fine) is not None:
                path = self._repair(path, policy, checker, fine, deadline, stats, problem)
        ok = path is not None
        stats["network_calls"] = policy.calls
        stats["neural_only"] = stats["neural_path"] and not stats["replanned_segments"] and not stats["fallback_segments"]
        return PlanResult(path if ok else np.zeros((0, problem.robot.dof)), ok, time.perf_counter() - t0, stats)

    def _repair(self, path, policy, checker, res, deadline, stats, problem):
        """Contract, then re-plan infeasible segments: neurally first, then with the fallback."""
        valid = checker.valid_batch(path)
        valid[[0, -1]] = True
        path = contract(path[valid], checker, res)
        for depth in range(self.replan_depth + 1):
            bad = [i for i in range(len(path) - 1) if not checker.motion_valid(path[i], path[i + 1], res)]
            if not bad:
                return path
            if time.perf_counter() > deadline:
                return None
            pieces, last = [], 0
            for i in bad:
                pieces.append(path[last:i + 1])
                if depth < self.replan_depth:
                    seg, _ = neural_bidirectional(policy, checker, path[i], path[i + 1], res, self.max_iters,
                                                  deadline)
                    stats["replanned_segments"] += 1
                else:
                    seg = self._fallback(problem, path[i], path[i + 1], deadline, res)
                    stats["fallback_segments"] += 1
                pieces.append((seg if seg is not None else path[i:i + 2])[1:-1])  # may keep a gap to close
                last = i + 1
            pieces.append(path[last:])
            path = contract(np.vstack([p for p in pieces if len(p)]), checker, res)
        bad = any(not checker.motion_valid(path[i], path[i + 1], res) for i in range(len(path) - 1))
        return None if bad else path

    @staticmethod
    def _fallback(problem: PlanningProblem, q0: np.ndarray, q1: np.ndarray, deadline: float,
                  resolution: float) -> np.ndarray | None:
        remaining = deadline - time.perf_counter()
        if remaining <= 0.01:
            return None
        sub = problem.replace(start=q0, goal=q1, time_limit_s=remaining, cost_threshold_m=None,
                              resolution_rad=resolution)
        result = get_planner(FALLBACK).plan(sub)
        return result.path if result.success and len(result.path) >= 2 else None


def graph() -> GraphPlanner:
    """Entry point of the ``graph`` planner (shipped weights)."""
    return GraphPlanner()
