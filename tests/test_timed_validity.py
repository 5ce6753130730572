"""TimedValidity remembers motion answers: a motion asked again costs no samples, and the deadline still rules."""

import numpy as np

from hrcplan_gnn.deadline import Deadline, TimedValidity


class _Counting:
    """A stub validity of 2 joints: |x| < 0.1 is blocked; counts the samples it is asked about."""

    def __init__(self):
        self.samples = 0

    def all_valid(self, qs):
        self.samples += len(qs)
        return bool((np.abs(np.asarray(qs)[:, 0]) >= 0.1).all())


class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_a_motion_asked_again_is_answered_from_memory_with_the_same_answer():
    validity, clock = _Counting(), _Clock()
    checker = TimedValidity(validity, Deadline(1.0, clock))
    free, blocked = (np.array([0.2, -1.0]), np.array([0.2, 1.0])), (np.array([-0.5, 0.0]), np.array([0.5, 0.0]))
    answers = [checker.motion_valid(*free, 0.01), checker.motion_valid(*blocked, 0.01)]
    asked = validity.samples
    assert answers == [True, False] and asked > 0
    assert [checker.motion_valid(*free, 0.01), checker.motion_valid(*blocked, 0.01)] == answers
    assert validity.samples == asked and checker.motions_remembered == 2 and checker.motions_checked == 2
    checker.motion_valid(*free, 0.005)  # another resolution is another check
    checker.motion_valid(free[1], free[0], 0.01)  # and so is the other direction
    assert validity.samples > asked and checker.motions_checked == 4


def test_past_the_deadline_a_remembered_motion_is_not_proven_and_a_cut_answer_is_not_remembered():
    validity, clock = _Counting(), _Clock()
    checker = TimedValidity(validity, Deadline(1.0, clock))
    free, other = (np.array([0.2, -1.0]), np.array([0.2, 1.0])), (np.array([0.3, -1.0]), np.array([0.3, 1.0]))
    assert checker.motion_valid(*free, 0.01)
    clock.t = 2.0
    assert not checker.motion_valid(*free, 0.01)  # past the deadline every check answers False
    assert not checker.motion_valid(*other, 0.01)
    checker.deadline = Deadline(1.0, clock)  # a new deadline: the cut answer was not kept as "invalid"
    assert checker.motion_valid(*other, 0.01)


def test_the_proposer_computes_each_configuration_s_joint_positions_once():
    from hrcplan.robot import load_robot
    from hrcplan_gnn.graph import state_features
    from hrcplan_gnn.planner import _Kinematics

    robot = load_robot()
    q, goal = np.zeros(robot.dof), np.full(robot.dof, 0.3)
    expected = [state_features(robot, q, goal), state_features(robot, goal, q)]
    calls, real = [], robot.joint_positions
    robot.joint_positions = lambda c: calls.append(1) or real(c)
    kin = _Kinematics(robot)
    for _ in range(3):  # the tips, as each other's target, again and again
        np.testing.assert_array_equal(state_features(kin, q, goal), expected[0])
        np.testing.assert_array_equal(state_features(kin, goal, q), expected[1])
    assert len(calls) == 2  # once per configuration


def test_a_remembered_answer_past_the_deadline_still_records_that_the_time_ran_out():
    validity, clock = _Counting(), _Clock()
    checker = TimedValidity(validity, Deadline(1.0, clock))
    blocked = (np.array([-0.5, 0.0]), np.array([0.5, 0.0]))
    assert not checker.motion_valid(*blocked, 0.01)
    clock.t = 2.0
    assert not checker.motion_valid(*blocked, 0.01) and checker.deadline.reached
