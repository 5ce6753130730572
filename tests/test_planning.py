"""The planning seam: metrics against closed forms, the registry, and validation that overrules planners."""

from __future__ import annotations

import numpy as np
import pytest

from hrcplan import planning
from hrcplan.collision import CollisionChecker
from hrcplan.errors import InputError
from hrcplan.planning import PlanningProblem, PlanResult
from hrcplan.robot import load_robot
from hrcplan.workspace import Obstacle, Pose

# A workspace whose straight start -> goal line is free: the UR5 above an empty workstation.
FREE_WORKSPACE = """\
name: free
obstacles:
  - {name: workstation, type: box, size: [1.8, 1.6, 0.04], pose: {xyz: [0.55, 0.0, -0.02]}}
task:
  start: [0.431, -1.26, 1.549, -1.859, -1.571, -1.14]
  goal: [-0.791, -1.26, 1.549, -1.859, -1.571, -2.361]
planning: {time_limit_s: 2.0, seed: 0}
"""

Q0 = np.array([0.0, -0.5, 0.5, -1.57, -1.57, 0.0])


@pytest.fixture(scope="module")
def robot():
    return load_robot()


class Claims:
    """A fake planner that returns a fixed path and claims success, whatever the checker says."""

    name, description = "claims", "returns a fixed path and says it succeeded"

    def __init__(self, path):
        self.path = np.asarray(path, float)

    def plan(self, problem: PlanningProblem) -> PlanResult:
        return PlanResult(self.path, True, 0.0, {})


class Honest:
    """A fake planner that returns the straight line if it is free at the problem's resolution."""

    name, description = "honest", "the straight line, checked at the problem's resolution"

    def plan(self, problem: PlanningProblem) -> PlanResult:
        ok = problem.validity.motion_valid(problem.start, problem.goal, problem.resolution_rad)
        return PlanResult(np.stack([problem.start, problem.goal]), ok, 0.0, {})


def test_planners_follow_the_protocol():
    assert isinstance(Claims([Q0]), planning.Planner) and isinstance(Honest(), planning.Planner)


def test_joint_path_length_is_the_sum_of_segment_norms():
    path = np.array([[0, 0, 0, 0, 0, 0], [3, 4, 0, 0, 0, 0], [3, 4, 0, 0, 0, 1.0]])
    assert planning.joint_path_length(path) == pytest.approx(6.0)
    assert planning.joint_path_length(path[:1]) == 0.0


def test_ee_path_length_of_a_base_rotation_is_the_arc(robot):
    """Turning only the shoulder pan by d rad moves the end effector on a circle: arc = radius * d."""
    q1 = Q0.copy()
    q1[0] += 1.0
    radius = np.linalg.norm(robot.ee_position(Q0)[:2])
    arc = planning.ee_path_length(robot, np.stack([Q0, q1]), 0.005)
    assert arc == pytest.approx(radius * 1.0, rel=1e-4)
    chord = np.linalg.norm(robot.ee_position(q1) - robot.ee_position(Q0))
    assert planning.ee_path_length(robot, np.stack([Q0, q1]), 2.0) == pytest.approx(chord)


def test_problem_rejects_bad_limits(robot):
    checker = CollisionChecker(robot, threads=1)
    for bad in (0.0, -1.0):
        with pytest.raises(InputError, match="time limit"):
            PlanningProblem(checker, Q0, Q0, time_limit_s=bad)
    with pytest.raises(InputError, match="cost threshold"):
        PlanningProblem(checker, Q0, Q0, cost_threshold_m=0.0)


def test_registry_finds_the_ompl_plugins_through_entry_points():
    found = planning.discover()
    assert {"rrt", "rrtstar", "bfmt", "rrtconnect"} <= set(found)
    assert found["rrt"].distribution == "hrcplan"
    assert planning.DEFAULT_PLANNER in found
    rows = {r["name"]: r for r in planning.describe()}
    assert all(rows[n]["description"] and "\n" not in rows[n]["description"] for n in rows)


def test_unknown_planner_lists_the_known_ones():
    with pytest.raises(InputError) as err:
        planning.get_planner("nope")
    assert "nope" in str(err.value) and "rrtconnect" in str(err.value)


def _blocked(robot):
    """A problem whose straight line runs through a box, with start and goal free of it."""
    q1 = Q0.copy()
    q1[0] = 1.0
    mid = robot.ee_position((Q0 + q1) / 2)
    box = Obstacle(name="box", type="box", size=[0.1, 0.1, 0.1], pose=Pose(xyz=tuple(mid)))
    checker = CollisionChecker(robot, [box], threads=1)
    assert checker.is_valid(Q0) and checker.is_valid(q1)
    return PlanningProblem(checker, Q0, q1, time_limit_s=1.0)


def test_validation_overrules_a_planner_that_claims_a_colliding_path(robot):
    problem = _blocked(robot)
    outcome = planning.solve(Claims([problem.start, problem.goal]), problem)
    assert outcome.result.success and not outcome.validation.valid and not outcome.success
    assert outcome.validation.segment == 0 and "collides" in outcome.validation.reason
    assert np.isnan(outcome.ee_path_length_m)


@pytest.mark.parametrize("path, reason", [
    ([Q0, Q0 + 0.1], "goal"),
    ([Q0 + 0.1, Q0], "start"),
    (np.zeros((0, 6)), "(L, 6)"),
    ([[0.0, 1.0]], "(L, 6)"),
    ([Q0, Q0 + np.nan], "non-finite"),
])
def test_validation_rejects_malformed_paths(robot, path, reason):
    problem = PlanningProblem(CollisionChecker(robot, threads=1), Q0, Q0, 1.0)
    verdict = planning.validate_result(problem, Claims(path).plan(problem))
    assert not verdict.valid and reason in verdict.reason


def test_validation_is_finer_than_the_planner(robot):
    """A pin the planner's samples straddle (0.1 rad apart) is caught by the core's (finer)."""
    q1 = Q0.copy()
    q1[0] = 0.1
    pin = Obstacle(name="pin", type="sphere", size=[0.001], pose=Pose(xyz=tuple(robot.ee_position((Q0 + q1) / 2))))
    problem = PlanningProblem(CollisionChecker(robot, [pin], threads=1), Q0, q1, 1.0, resolution_rad=0.1)
    outcome = planning.solve(Honest(), problem)
    assert outcome.result.success and not outcome.validation.valid and not outcome.success


def test_a_free_path_validates_and_is_measured(robot):
    q1 = Q0.copy()
    q1[0] = 0.5
    problem = PlanningProblem(CollisionChecker(robot, threads=1), Q0, q1, 1.0)
    outcome = planning.solve(Honest(), problem)
    assert outcome.success and outcome.waypoints == 2
    assert outcome.joint_path_length_rad == pytest.approx(0.5)
    assert outcome.ee_path_length_m == pytest.approx(
        planning.ee_path_length(robot, outcome.result.path, planning.validation_resolution(problem)))


def test_a_plugin_that_does_not_load_is_one_line():
    from importlib.metadata import EntryPoint

    info = planning.PlannerInfo("broken", None, None, EntryPoint("broken", "no_such_module:make", "hrcplan.planners"))
    with pytest.raises(InputError, match="cannot load planner 'broken'"):
        info.load()


def test_all_valid_is_valid_batch_all_even_for_a_subclass(robot):
    """The motion checks' all_valid answers as valid_batch(qs).all(); a Validity that redefines
    valid_batch (a custom constraint) is asked through it."""
    checker = CollisionChecker(robot, [Obstacle(name="wall", type="box", size=[0.05, 2.0, 2.0],
                                                pose=Pose(xyz=(0.5, 0.0, 0.5)))], threads=1)
    validity = planning.Validity(checker)
    qs = np.random.default_rng(3).uniform(robot.lower, robot.upper, (200, robot.dof))
    for batch in np.array_split(qs, 40):
        assert validity.all_valid(batch) == bool(validity.valid_batch(batch).all())

    class NoneValid(planning.Validity):
        def valid_batch(self, qs):
            return np.zeros(len(np.atleast_2d(qs)), dtype=bool)

    assert not NoneValid(checker).all_valid(qs[:1]) and validity.valid_batch(qs).any()
