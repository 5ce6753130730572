"""A workspace made ready to plan in: robot, shared collision checker, validated start and goal."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrcplan.collision import CollisionChecker, HumanArm
from hrcplan.robot import Robot, load_robot
from hrcplan.workspace import Workspace, check_joint_vector, key_error


@dataclass
class Scene:
    """Everything a planner needs from a workspace: ``checker`` holds the arm poses in play."""

    workspace: Workspace
    robot: Robot
    checker: CollisionChecker
    start: np.ndarray
    goal: np.ndarray


def current_arm(ws: Workspace) -> HumanArm | None:
    """The person's arm at its current pose (the end of the observation), or None without a person."""
    if ws.human is None:
        return None
    from hrcplan.human.motions import current_pose

    return HumanArm.from_spec(ws.human, current_pose(ws.human))


def predicted_arm(ws: Workspace, samples: int = 5, seed: int = 0, predictor=None) -> HumanArm:
    """The arm now and as predicted: joints (K, 1 + M, 3, 3), step 0 the current pose of every
    sample, steps 1..M the K Monte Carlo samples of the predictor (the shipped one by default),
    reconstructed with the workspace's arm lengths; ``times_s`` 0, dt, ..., M dt.

    ``extra_radius`` (1 + M, 2) widens each step's capsules so that the checker's per-step envelope
    about the mean pose is exactly the prediction's ``capsule_radius_m``: the calibrated interval
    radius that ``hrcplan predict`` reports (see :meth:`hrcplan.human.predictor.ArmPrediction.arm`)."""
    from hrcplan.human.motions import observation
    from hrcplan.human.predictor import load_shipped

    if ws.human is None:
        raise key_error(ws, ("human",), "prediction needs a person in the workspace")
    predictor = predictor or load_shipped()
    h = ws.human
    observed = observation(h)  # ends with the current pose
    pred = predictor.predict(observed, samples, seed, lengths=(h.upper_arm_length, h.forearm_length))
    return pred.arm(h, observed[-1])


def load_scene(ws: Workspace, human: str | HumanArm | None = "current", check_task: bool = True,
               threads: int | None = None) -> Scene:
    """Build the robot and checker of ``ws``.

    ``human``: "current" (the arm at its current pose), "predicted" (now and the shipped
    predictor's samples, see :func:`predicted_arm`), "none" or None (no arm), or a HumanArm. With ``check_task`` the start and goal must be within the joint
    limits and collision-free, else an InputError names the key and the colliding pair.
    ``threads``: of the checker's batched checks (default: the CPUs this process may use).
    """
    robot = load_robot(ws.robot, ws.path)
    if isinstance(human, HumanArm) or human is None:
        arm = human
    else:
        arm = {"current": current_arm, "predicted": predicted_arm, "none": lambda _: None}[human](ws)
    checker = CollisionChecker(robot, ws.obstacles, arm, threads=threads)
    lo, hi = robot.lower, robot.upper
    for key in ("start", "goal"):
        check_joint_vector(ws, ("task", key), getattr(ws.task, key), lo, hi)
    start, goal = np.asarray(ws.task.start, float), np.asarray(ws.task.goal, float)
    if check_task:
        for key, q in (("start", start), ("goal", goal)):
            report = checker.check(q)
            if report.in_collision:
                a, b = report.pairs[0]
                raise key_error(ws, ("task", key), f"configuration in collision: {a} with {b}")
    return Scene(ws, robot, checker, start, goal)
