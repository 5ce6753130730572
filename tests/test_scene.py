"""The scene the planner checks against: the predicted arm carries the uncertainty `predict` reports."""

from __future__ import annotations

import numpy as np
from conftest import DISASSEMBLY

from hrcplan import workspace
from hrcplan.collision import CollisionChecker, HumanArm
from hrcplan.planning import PlanningProblem
from hrcplan.scene import load_scene, predicted_arm

K, SEED = 5, 0


def _bisect(clearance, q_hit: np.ndarray, q_free: np.ndarray, target: float) -> np.ndarray | None:
    """A configuration on the segment q_hit -> q_free whose clearance is within 10 % of ``target``."""
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = (lo + hi) / 2
        d = clearance(q_hit + mid * (q_free - q_hit))
        if abs(d - target) < 0.1 * target:
            return q_hit + mid * (q_free - q_hit)
        lo, hi = (mid, hi) if d < target else (lo, mid)
    return None


def test_a_configuration_inside_the_reported_uncertainty_radius_is_in_collision_for_the_planner(cli):
    """A configuration outside every capsule of the predicted mean arm (radius + margin) but closer to
    it than the radius `predict` reports is invalid for the planner; without the widening it is valid."""
    run = cli("predict", DISASSEMBLY, "-k", str(K), "--seed", str(SEED))
    assert run.code == 0, run.stderr
    doc = run.json()
    radius = np.asarray(doc["interval_radius_m"], float)  # (M, 3) per joint, m
    reported = np.stack([radius[:, :2].max(1), radius[:, 1:].max(1)], axis=1)  # (M, 2) upper arm, forearm
    # well inside the smallest radius, but not so close to the mean arm that some MC sample is nearer
    target = 0.8 * float(reported.min())
    assert target > 0

    ws = workspace.load(DISASSEMBLY)
    arm = predicted_arm(ws, K, SEED)
    scene = load_scene(ws, human=arm, check_task=False)
    problem = PlanningProblem(scene.checker, scene.start, scene.goal)
    mean = np.asarray(doc["mean"], float)[None]  # (1, M, 3, 3): the predicted arm itself
    plain = CollisionChecker(scene.robot, [], HumanArm(mean, arm.radii, arm.margin), threads=1)
    unwidened = scene.checker.with_human(HumanArm(arm.joints, arm.radii, arm.margin, arm.times_s))

    def clearance(q):
        return plain.clearance(q, among="human")[0]

    rng = np.random.default_rng(0)
    qs = rng.uniform(scene.robot.lower, scene.robot.upper, size=(3000, scene.robot.dof))
    free_of_obstacles = scene.checker.with_human(arm.at_steps([0])).valid_batch(qs)  # and of the arm now
    d = np.array([clearance(q) for q in qs])
    hits, frees = qs[d < 0], qs[(d > 2 * target) & free_of_obstacles]
    found = None
    for hit in hits[:30]:
        for free in frees[:5]:
            q = _bisect(clearance, hit, free, target)
            if q is not None and unwidened.is_valid(q):
                found = q
                break
        if found is not None:
            break
    assert found is not None, "no configuration near the predicted arm that the samples alone leave free"
    assert 0 < clearance(found) < reported.min()
    assert not problem.validity.is_valid(found)
    assert any(b.startswith("human/") for _, b in scene.checker.check(found).pairs)
