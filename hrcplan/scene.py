"""A workspace made ready to plan in: robot, shared collision checker, validated start and goal."""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from hrcplan.collision import HUMAN_PREFIX, CollisionChecker, HumanArm
from hrcplan.errors import InputError
from hrcplan.robot import Robot, load_robot
from hrcplan.workspace import MAX_SAMPLES, Workspace, check_joint_vector, key_error, load


@dataclass
class Scene:
    """Everything a planner needs from a workspace: ``checker`` holds the arm poses in play."""

    workspace: Workspace
    robot: Robot
    checker: CollisionChecker
    start: np.ndarray
    goal: np.ndarray
    prediction_cut: dict | None = None  # why the predicted arm's horizon was shortened (see load_scene)

    def configuration(self, values=None, key: str = "--q") -> np.ndarray:
        """``values`` (rad) as a configuration of the robot, or the task's start if None: one finite
        value per joint, inside the joint limits; else an InputError naming ``key``."""
        if values is None:
            return self.start
        config = np.asarray(values, float)
        lower, upper = self.robot.lower, self.robot.upper
        if len(config) != len(lower):
            raise InputError(f"expected {len(lower)} joint values, got {len(config)}", key=key)
        if not np.all(np.isfinite(config)) or np.any(config < lower) or np.any(config > upper):
            raise InputError("joint values must be finite and inside the joint limits", key=key)
        return config


@contextmanager
def motion_errors(ws: Workspace):
    """Re-raise a problem with the person's motion at the workspace key that brought it in: a bad
    captured file as ``WS: human.motion.file (line N): MOTION.csv: line 5: problem``."""
    try:
        yield
    except InputError as exc:
        if exc.file is not None and ws.path is not None and str(exc.file) == str(ws.path):
            raise
        if exc.key and exc.key.startswith("human."):
            loc = tuple(exc.key.split("."))
        else:
            loc = ("human", "motion", exc.key if exc.key in ("rate_hz", "columns") else "file")
        inner = f"{exc.file}: " if exc.file else ""
        inner += f"line {exc.line}: " if exc.line else ""
        raise key_error(ws, loc, inner + exc.problem) from None


def current_arm(ws: Workspace) -> HumanArm | None:
    """The person's arm at its current pose (the end of the observation), or None without a person."""
    if ws.human is None:
        return None
    from hrcplan.human.motions import current_pose

    with motion_errors(ws):
        return HumanArm.from_spec(ws.human, current_pose(ws.human))


def predicted_arm(ws: Workspace, samples: int = 5, seed: int = 0, predictor=None) -> HumanArm:
    """The arm now and as predicted: joints (K, 1 + M, 3, 3), step 0 the current pose of every
    sample, steps 1..M the K Monte Carlo samples of the predictor (the shipped one by default),
    reconstructed with the workspace's arm lengths; ``times_s`` 0, dt, ..., M dt.

    ``extra_radius`` (1 + M, 2) widens each step's capsules so that the checker's per-step envelope
    about the mean pose is exactly the prediction's ``capsule_radius_m``: the calibrated interval
    radius that ``hrcplan predict`` reports (see :meth:`hrcplan.human.predictor.ArmPrediction.arm`)."""
    from hrcplan.human.filtering import clean_observation
    from hrcplan.human.motions import observation
    from hrcplan.human.predictor import load_shipped

    if ws.human is None:
        raise key_error(ws, ("human",), "prediction needs a person in the workspace")
    if not 1 <= samples <= MAX_SAMPLES:
        raise InputError(f"Monte Carlo samples must be in [1, {MAX_SAMPLES}], got {samples}", key="--samples")
    predictor = predictor or load_shipped()
    h = ws.human
    with motion_errors(ws):
        observed = observation(h)  # ends with the current pose
    pred = predictor.predict(observed, samples, seed, lengths=(h.upper_arm_length, h.forearm_length))
    return pred.arm(h, clean_observation(observed)[-1])  # now: the cleaned current pose, as current_arm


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
    cut = None
    if check_task:
        for key, q in (("start", start), ("goal", goal)):
            pairs = checker.check(q).pairs
            now = [pair for pair in pairs if not predicted_step(pair[1])]
            if now:
                raise key_error(ws, ("task", key), f"configuration in collision: {now[0][0]} with {now[0][1]}")
            ahead = min(pairs, key=lambda pair: predicted_step(pair[1]), default=None)
            if ahead is not None and (cut is None or predicted_step(ahead[1]) < cut["step"]):
                cut = {"key": f"task.{key}", "step": predicted_step(ahead[1]), "pair": list(ahead)}
        if cut is not None:
            kept = checker.human.at_steps(range(cut["step"]))
            cut["at_s"] = float(checker.human.times_s[cut["step"]])
            cut["reason"] = f"the predicted arm reaches {cut['key']} {cut['at_s']:.2f} s ahead"
            checker = checker.with_human(kept)
    return Scene(ws, robot, checker, start, goal, cut)


def predicted_step(name: str) -> int:
    """The predicted step of an arm capsule's geometry name (``human/k0/m14/forearm`` -> 14); 0 for the
    arm now and for anything that is not the arm."""
    parts = name.split("/")
    if len(parts) == 4 and parts[0] == HUMAN_PREFIX and parts[2].startswith("m") and parts[2][1:].isdigit():
        return int(parts[2][1:])
    return 0


def validation_report(path) -> dict:
    """The ``hrcplan.validate/1`` document of the workspace file at ``path`` ("-": standard input),
    after checking its keys, values, robot, joint vectors and that its start and goal are free
    (an InputError names the file, key and problem otherwise)."""
    ws = load(path)
    scene = load_scene(ws)
    return {"schema": "hrcplan.validate/1", "file": str(path), "valid": True, "name": ws.name,
            "robot": scene.robot.name, "dof": scene.robot.dof, "joints": list(scene.robot.model.names[1:]),
            "obstacles": len(ws.obstacles), "human": ws.human is not None}


def check_report(path, config=None, human: bool = True) -> dict:
    """The ``hrcplan.check/1`` document of one configuration (rad; default the task's start) in the
    workspace at ``path``, the person's arm at its current pose unless ``human`` is False: the
    colliding pairs (real meshes), the clearance to the world (obstacles and the person, margin
    included, m) with its closest pair, and apart the robot's self-clearance (m)."""
    ws = load(path)
    scene = load_scene(ws, human="current" if human else "none", check_task=False)
    config = scene.configuration(config)
    report = scene.checker.check(config)
    room = scene.checker.clearances(config)
    return {"schema": "hrcplan.check/1", "q": config, "in_collision": report.in_collision,
            "pairs": [list(p) for p in report.pairs],
            "clearance_m": room.world_m, "closest_pair": list(room.world_pair) if room.world_pair else None,
            "self_clearance_m": room.self_m,
            "closest_self_pair": list(room.self_pair) if room.self_pair else None}
