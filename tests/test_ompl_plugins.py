"""The OMPL plugins on the shared checker: validated, reproducible paths and the EE cost threshold."""

from __future__ import annotations

import time

import numpy as np
import pytest
from conftest import DISASSEMBLY, STATIC

from hrcplan import planning
from hrcplan import workspace as wsmod
from hrcplan.collision import CollisionChecker
from hrcplan.planning import PlanningProblem
from hrcplan.robot import load_robot
from hrcplan.scene import load_scene

OMPL = ("rrt", "rrtstar", "bfmt", "rrtconnect")


def scene_problem(path, seed=0, time_limit=3.0):
    """The workspace's query with the person's current arm, on a one-thread checker: small motion batches
    are slower spread over threads, and far slower when another process holds a core."""
    scene = load_scene(wsmod.load(path))
    checker = CollisionChecker(scene.robot, scene.checker.obstacles, scene.checker.human, threads=1)
    return PlanningProblem(checker, scene.start, scene.goal, time_limit, seed)


@pytest.fixture(scope="module")
def free():
    """No obstacles: the straight line start -> goal is free, so RRT* can meet a threshold at once."""
    robot = load_robot()
    start = np.array([0.0, -1.2, 1.2, -1.57, -1.57, 0.0])
    goal = np.array([1.0, -1.0, 1.0, -1.57, -1.57, 0.0])
    straight = planning.ee_path_length(robot, np.stack([start, goal]), 0.01)
    return robot, CollisionChecker(robot, threads=1), start, goal, straight


@pytest.mark.parametrize("path", STATIC, ids=[p.stem for p in STATIC])
def test_rrtconnect_solves_every_static_workspace_reproducibly(path):
    planner = planning.get_planner("rrtconnect")
    first = planning.solve(planner, scene_problem(path, seed=7))
    assert first.success, first.validation.reason
    again = planning.solve(planner, scene_problem(path, seed=7))
    np.testing.assert_array_equal(first.result.path, again.result.path)


def test_different_seeds_explore_differently():
    planner = planning.get_planner("rrt")
    paths = [planning.solve(planner, scene_problem(STATIC[-1], seed=s)).result.path for s in (1, 2)]
    assert not (paths[0].shape == paths[1].shape and np.array_equal(*paths))


@pytest.mark.parametrize("name", OMPL)
def test_every_planner_returns_a_path_the_core_validates(name):
    limit = 1.0 if name == "rrtstar" else 5.0  # RRT* without a threshold plans until the limit
    outcome = planning.solve(planning.get_planner(name), scene_problem(STATIC[1], time_limit=limit))
    assert outcome.success, outcome.validation.reason
    assert outcome.ee_path_length_m > 0 and outcome.result.planning_time_s <= limit + 1.0


def test_rrt_returns_its_raw_first_solution():
    result = planning.get_planner("rrt").plan(scene_problem(STATIC[-1], seed=1, time_limit=2.0))
    assert result.success and result.stats["simplified"] is False


def test_rrtstar_stops_once_within_the_cost_threshold(free):
    robot, checker, start, goal, straight = free
    planner = planning.get_planner("rrtstar")
    problem = PlanningProblem(checker, start, goal, time_limit_s=10.0, seed=1,
                              cost_threshold_m=1.1 * straight)
    outcome = planning.solve(planner, problem)
    assert outcome.success and outcome.result.stats["threshold_met"] is True
    assert outcome.ee_path_length_m <= 1.1 * straight
    assert outcome.result.planning_time_s < 2.0
    unbounded = planner.plan(PlanningProblem(checker, start, goal, time_limit_s=0.5, seed=1))
    assert unbounded.planning_time_s >= 0.45 and unbounded.stats["threshold_met"] is None


def test_bfmt_meets_a_threshold_on_a_free_problem(free):
    robot, checker, start, goal, straight = free
    problem = PlanningProblem(checker, start, goal, time_limit_s=5.0, seed=1, cost_threshold_m=1.1 * straight)
    outcome = planning.solve(planning.get_planner("bfmt"), problem)
    assert outcome.success and outcome.result.stats["threshold_met"] is True


def test_batched_motion_validator_agrees_with_the_checker():
    from hrcplan_ompl.adapter import OmplProblem

    problem = scene_problem(DISASSEMBLY)
    op = OmplProblem(problem)
    rng = np.random.default_rng(0)
    agree = []
    for _ in range(40):
        a = problem.start + rng.uniform(-1.5, 1.5, 6)
        b = problem.start + rng.uniform(-1.5, 1.5, 6)
        expected = problem._checker.motion_valid(a, b, problem.resolution_rad)  # the core side of the seam
        agree.append(op.motions.checkMotion(op.state(a), op.state(b)) == expected)
    assert all(agree)


class SlowValidity(planning.Validity):
    """The same answers as the core's validity, some of them late (a loaded machine, a slow checker)."""

    def __init__(self, checker, every: int = 5, delay_s: float = 0.002):
        super().__init__(checker)
        self.calls, self.every, self.delay_s = 0, every, delay_s

    def _wait(self):
        self.calls += 1
        if self.calls % self.every == 0:
            time.sleep(self.delay_s)

    def is_valid(self, q):
        self._wait()
        return super().is_valid(q)

    def motion_valid(self, q0, q1, resolution_rad):
        self._wait()
        return super().motion_valid(q0, q1, resolution_rad)


@pytest.mark.parametrize("name", OMPL)
def test_a_slow_checker_changes_nothing_the_time_limit_did_not_stop(name):
    """Same seed, same path and the same work done, however slow the checks, while the (generous) time
    limit is not what stops the planner; and the plan says that it was not."""
    def run(slow: bool):
        problem = scene_problem(STATIC[8], seed=3, time_limit=120.0)  # 09_passage
        problem.cost_threshold_m = 100.0  # RRT* and BFMT* stop at their first solution
        if slow:
            problem.validity = SlowValidity(problem._checker)
        return planning.get_planner(name).plan(problem)

    fast, slow = run(False), run(True)
    assert fast.success and slow.success
    np.testing.assert_array_equal(fast.path, slow.path)
    assert fast.stats == slow.stats and fast.stats["time_limit_reached"] is False


def test_a_plan_the_time_limit_stopped_says_so(free):
    robot, checker, start, goal, straight = free
    result = planning.get_planner("rrtstar").plan(PlanningProblem(checker, start, goal, time_limit_s=0.3, seed=1))
    assert result.stats["time_limit_reached"] is True
