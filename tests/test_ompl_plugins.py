"""The OMPL plugins on the shared checker: validated, reproducible paths and the EE cost threshold."""

from __future__ import annotations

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
