"""Seeded random planning scenarios: collision-free start/goal pairs in a workspace."""

from __future__ import annotations

import numpy as np

from hrcplan.collision import CollisionChecker

MIN_EE_DISTANCE_M = 0.3


def random_pair(checker: CollisionChecker, rng: np.random.Generator, min_ee_distance_m: float = MIN_EE_DISTANCE_M,
                tries: int = 20) -> tuple[np.ndarray, np.ndarray] | None:
    """A valid start and goal (rad, (dof,) each) whose end effectors are at least ``min_ee_distance_m``
    apart, joints drawn uniformly in the limits clipped to [-pi, pi]; None if ``tries`` batches fail."""
    robot = checker.robot
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    for _ in range(tries):
        qs = rng.uniform(lo, hi, (256, robot.dof))
        qs = qs[checker.valid_batch(qs)][:32]
        if len(qs) < 2:
            continue
        ee = robot.ee_positions(qs)
        far = np.flatnonzero(np.linalg.norm(ee[1:] - ee[0], axis=1) > min_ee_distance_m)
        if len(far):
            return qs[0], qs[1 + far[0]]
    return None


def scenarios(checker: CollisionChecker, count: int, seed: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """``count`` seeded start/goal pairs (fewer only if the free space is too small to find them)."""
    rng = np.random.default_rng(seed)
    pairs = (random_pair(checker, rng) for _ in range(count))
    return [p for p in pairs if p is not None]
