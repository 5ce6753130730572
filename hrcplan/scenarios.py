"""Seeded random planning scenarios: collision-free start/goal pairs in a workspace."""

from __future__ import annotations

import numpy as np

from hrcplan.collision import CollisionChecker

MIN_EE_DISTANCE_M = 0.3


def above_base(robot, qs: np.ndarray, clearance_m: float = 0.02) -> np.ndarray:
    """Flags (N,): every joint origin and the end effector at least ``clearance_m`` above the base's
    mounting plane (a table-mounted arm reaches its task from above the table)."""
    ok = [robot.height_above_base(np.vstack([robot.joint_positions(q)[1:], robot.ee_position(q)])).min() > clearance_m
          for q in qs]
    return np.asarray(ok, dtype=bool)


def random_pair(checker: CollisionChecker, rng: np.random.Generator, min_ee_distance_m: float = MIN_EE_DISTANCE_M,
                tries: int = 20) -> tuple[np.ndarray, np.ndarray] | None:
    """A valid start and goal (rad, (dof,) each) above the base plane whose end effectors are at least
    ``min_ee_distance_m`` apart, joints drawn uniformly in the limits clipped to [-pi, pi]; None if
    ``tries`` batches fail."""
    robot = checker.robot
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    for _ in range(tries):
        qs = rng.uniform(lo, hi, (256, robot.dof))
        qs = qs[checker.valid_batch(qs)][:64]
        qs = qs[above_base(robot, qs)]
        if len(qs) < 2:
            continue
        ee = robot.ee_positions(qs)
        far = np.flatnonzero(np.linalg.norm(ee[1:] - ee[0], axis=1) > min_ee_distance_m)
        if len(far):
            return qs[0], qs[1 + far[0]]
    return None


def scenarios(checker: CollisionChecker, count: int, seed: int, detour: bool = False,
              resolution_rad: float = 0.02) -> list[tuple[np.ndarray, np.ndarray]]:
    """``count`` seeded start/goal pairs (fewer only if the free space is too small to find them);
    with ``detour`` only pairs whose straight joint-space motion is blocked."""
    rng = np.random.default_rng(seed)
    found = []
    for _ in range(count * (20 if detour else 1)):
        pair = random_pair(checker, rng)
        if pair is not None and not (detour and checker.motion_valid(*pair, resolution_rad)):
            found.append(pair)
        if len(found) == count:
            break
    return found
