"""The shared collision checker against analytic cases and against itself (batched vs single)."""

from __future__ import annotations


import coal
import numpy as np
import pinocchio as pin
import pytest

from conftest import DISASSEMBLY, FIXTURES, STATIC
from hrcplan import workspace
from hrcplan.collision import (COVER_SLACK_M, PARALLEL_MIN_BATCH, WITNESS_FIRST_ABOVE, WITNESS_TRIANGLES,
                               CollisionChecker, HumanArm, covered_capsules, witness_model)
from hrcplan.robot import load_robot
from hrcplan.scene import load_scene
from hrcplan.workspace import Obstacle, Pose, RobotSpec

TWO_LINK = RobotSpec(urdf=FIXTURES / "robots" / "two_link.urdf")


@pytest.fixture(scope="module")
def ur5():
    return load_robot()


@pytest.fixture(scope="module")
def two_link():
    return load_robot(TWO_LINK)


def _sphere(x, y, z, r, name="ball"):
    return Obstacle(name=name, type="sphere", size=[r], pose=Pose(xyz=(x, y, z)))


def test_sphere_clearance_is_analytic(two_link):
    """Link 1 is a cylinder (r = 0.05) along x at z = 0.5; a sphere above its middle is d away."""
    for d in (0.01, 0.1, 0.3):
        c = CollisionChecker(two_link, [_sphere(0.25, 0.0, 0.5 + 0.05 + 0.08 + d, 0.08)])
        dist = dict(zip(c.pair_names, c.distances(np.zeros(2))))[("link1_0", "ball")]
        assert dist == pytest.approx(d, abs=1e-3)
        clearance, pair = c.clearance(np.zeros(2))
        assert clearance == pytest.approx(d, abs=1e-3) and pair == ("link1_0", "ball")
        assert not c.check(np.zeros(2)).in_collision


def test_sphere_distance_follows_the_joint(two_link):
    """Rotating joint 1 by 90 deg swings link 1 onto +y, under a sphere placed 2 cm above it there."""
    c = CollisionChecker(two_link, [_sphere(0.0, 0.25, 0.5 + 0.05 + 0.1 + 0.02, 0.1)])
    at = {q1: dict(zip(c.pair_names, c.distances(np.array([q1, 0.0]))))[("link1_0", "ball")]
          for q1 in (0.0, np.pi / 2)}
    assert at[np.pi / 2] == pytest.approx(0.02, abs=1e-3)
    assert at[0.0] > 0.1


def test_ur5_stretched_arm_hits_the_table(ur5):
    """At q = 0 the UR5 lies horizontal with its wrist at z = 0: the wrist links hit a table top at z = 0."""
    table = Obstacle(name="table", type="box", size=[1.8, 1.6, 0.04], pose=Pose(xyz=(0.5, 0.0, -0.02)))
    c = CollisionChecker(ur5, [table])
    report = c.check(np.zeros(6))
    assert report.in_collision
    assert ("wrist_2_link_0", "table") in report.pairs
    assert all(b == "table" for _, b in report.pairs)
    upright = np.array([0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 0.0])
    assert not c.check(upright).in_collision
    assert c.clearance(upright)[0] > 0


def test_base_link_is_never_paired_with_the_world(ur5):
    c = CollisionChecker(ur5, [_sphere(0.0, 0.0, 0.0, 0.05, "in_base")])
    assert all("base_link_0" not in pair for pair in c.pair_names if "in_base" in pair)


def test_self_collision_uses_the_srdf(ur5):
    c = CollisionChecker(ur5)
    names = set(c.pair_names)
    assert ("upper_arm_link_0", "wrist_1_link_0") in names
    assert ("upper_arm_link_0", "forearm_link_0") not in names  # disabled by ur5.srdf
    folded = np.array([0.0, -1.0, 3.1, 0.0, 0.0, 0.0])  # elbow folded back onto the upper arm
    assert c.check(folded).in_collision
    assert not CollisionChecker(ur5, self_collision=False).check(folded).in_collision


def _boundary(two_link, margin: float) -> float:
    """Height of a horizontal forearm capsule under link 1 at which contact starts, by bisection (m)."""
    def hits(z: float) -> bool:
        joints = np.array([[0.05, -0.3, z], [0.15, -0.3, z], [0.15, 0.3, z]])  # forearm runs along y
        return CollisionChecker(two_link, human=HumanArm(joints, (0.03, 0.03), margin)).in_collision(np.zeros(2))

    lo, hi = 0.45, 0.0  # touching at lo, free at hi
    assert hits(lo) and not hits(hi)
    for _ in range(40):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if hits(mid) else (lo, mid)
    return hi


def test_safety_margin_moves_the_boundary_by_the_margin(two_link):
    z0 = _boundary(two_link, 0.0)
    z5 = _boundary(two_link, 0.05)
    assert z0 == pytest.approx(0.5 - 0.05 - 0.03, abs=1e-3)  # link radius + arm radius below the axis
    assert z0 - z5 == pytest.approx(0.05, abs=1e-3)


@pytest.fixture(scope="module")
def scene():
    return load_scene(workspace.load(DISASSEMBLY))


def test_batched_equals_single_on_1000_random_configurations(scene):
    rng = np.random.default_rng(0)
    qs = rng.uniform(scene.robot.lower / 2, scene.robot.upper / 2, (1000, 6))
    batched = scene.checker.collides_batch(qs)
    single = np.array([scene.checker.check(q).in_collision for q in qs])
    assert 0.1 < single.mean() < 0.9  # both outcomes are well represented
    np.testing.assert_array_equal(batched, single)
    np.testing.assert_array_equal(batched, [scene.checker.in_collision(q) for q in qs])


def test_human_pairs_are_reported(scene):
    arm = scene.checker.human
    # put the wrist on the robot's tool: the pair names the human segment
    tool = scene.robot.ee_position(scene.start)
    joints = arm.joints[0, 0].copy()
    joints[2] = tool
    c = scene.checker.with_human(HumanArm(joints, arm.radii, arm.margin))
    report = c.check(scene.start)
    assert report.in_collision
    assert any(b == "human/k0/m0/forearm" for _, b in report.pairs)


def test_predicted_poses_per_step(scene):
    """K x M arm poses: the whole set collides if any step does; a step-restricted checker sees only its step."""
    base = scene.checker.human.joints[0, 0]
    tool = scene.robot.ee_position(scene.start)
    far = base.copy()
    near = base.copy()
    near[2] = tool
    joints = np.stack([np.stack([far, far, near]), np.stack([far, far, far])])  # K=2, M=3; hit at k0, m2
    c = scene.checker.with_human(HumanArm(joints, (0.05, 0.04), 0.05), merge_samples=False)
    moving_links = 7  # the UR5's links but its base
    assert c.num_pairs == scene.checker.num_pairs + moving_links * (2 * 3 * 2 - 2)
    assert c.in_collision(scene.start)
    assert not c.at_steps([0, 1]).in_collision(scene.start)
    assert c.at_steps([2]).in_collision(scene.start)
    assert c.at_steps([2]).human.joints.shape == (2, 1, 3, 3)


def test_covered_capsules_against_a_dense_reference():
    """Capsule i is covered when every point of its segment, sampled densely, is within r_j - r_i of
    some other capsule j's segment (the flags look at the two ends only)."""
    rng = np.random.default_rng(5)
    ends = rng.normal(0.0, 0.15, (60, 2, 3))
    radii = rng.uniform(0.02, 0.4, 60)
    flags = covered_capsules(ends, radii)
    t = np.linspace(0.0, 1.0, 201)[:, None]

    def seg_distance(p, a, b):  # (T, 3) points to segment a-b
        s = np.clip((p - a) @ (b - a) / max((b - a) @ (b - a), 1e-18), 0.0, 1.0)[:, None]
        return np.linalg.norm(p - (a + s * (b - a)), axis=1)

    for i in range(len(ends)):
        points = ends[i, 0] + t * (ends[i, 1] - ends[i, 0])
        inside = [seg_distance(points, *ends[j]).max() + radii[i] <= radii[j] - COVER_SLACK_M
                  for j in range(len(ends)) if j != i]
        assert flags[i] == any(inside)
    assert 0 < flags.sum() < len(flags)


def test_yes_no_checks_skip_covered_arm_capsules_with_the_same_answers(scene):
    """A predicted arm whose widening capsules cover the earlier steps': the pools skip the covered
    capsules and answer as ``check`` does with every capsule (the reference), batch and single."""
    base = scene.checker.human.joints[0, 0]
    drift = np.linspace(0.0, 0.06, 13)[:, None, None] * np.array([1.0, 0.0, 0.0])
    joints = (base + drift)[None]  # K = 1, M = 13 steps, drifting 6 cm
    widen = np.linspace(0.0, 0.2, 13)[:, None].repeat(2, 1)  # growing faster than the drift
    arm = HumanArm(joints, (0.05, 0.04), 0.05, np.linspace(0.0, 1.2, 13), widen)
    c = scene.checker.with_human(arm)
    assert c.checked_geom.ngeoms < c.geom.ngeoms - 12  # most of the 26 capsules are covered
    assert len(c.checked_geom.collisionPairs) < len(c.geom.collisionPairs)
    rng = np.random.default_rng(4)
    qs = rng.uniform(scene.robot.lower / 2, scene.robot.upper / 2, (600, 6))
    reference = np.array([c.check(q).in_collision for q in qs])
    assert 0.1 < reference.mean() < 0.9
    np.testing.assert_array_equal(c.collides_batch(qs), reference)
    np.testing.assert_array_equal([c.in_collision(q) for q in qs[:200]], reference[:200])


def test_motion_and_path_checks(two_link):
    """A sphere in the sweep of link 2 blocks the motion 0 -> pi/2 of joint 1 but not its endpoints."""
    c = CollisionChecker(two_link, [_sphere(0.65, 0.65, 0.5, 0.05)])
    q0, q1 = np.array([0.0, 0.0]), np.array([np.pi / 2, 0.0])
    assert c.is_valid(q0) and c.is_valid(q1)
    assert not c.motion_valid(q0, q1, 0.01)
    around = np.array([q0, [0.0, 2.4], [np.pi / 2, 2.4], q1])  # fold link 2 back while passing
    assert c.path_valid(around, 0.01)
    assert not c.path_valid(np.array([q0, q1]), 0.01)
    assert c.first_invalid(np.array([q0, q0, q1]), 0.01) == 1
    dense = c.densify(np.array([q0, q1]), 0.01)
    assert np.max(np.abs(np.diff(dense, axis=0))) <= 0.01 + 1e-12
    np.testing.assert_allclose(dense[[0, -1]], [q0, q1])


def test_joint_limits_make_configurations_invalid(two_link):
    c = CollisionChecker(two_link)
    assert not c.is_valid(np.array([0.0, 2.6]))
    assert c.valid_batch(np.array([[0.0, 2.6], [0.0, 0.0]])).tolist() == [False, True]


def test_sample_envelope_contains_every_sample(scene):
    """The merged check flags every configuration that any single sample's capsules flag."""
    rng = np.random.default_rng(3)
    base = scene.checker.human.joints[0, 0]
    joints = base + rng.normal(0.0, 0.04, (5, 4, 3, 3))  # K = 5 samples at M = 4 steps
    arm = HumanArm(joints, (0.05, 0.04), 0.05)
    merged = scene.checker.with_human(arm)
    exact = scene.checker.with_human(arm, merge_samples=False)
    assert merged.num_pairs < exact.num_pairs
    qs = rng.uniform(scene.robot.lower / 2, scene.robot.upper / 2, (3000, 6))
    hit_exact, hit_merged = exact.collides_batch(qs), merged.collides_batch(qs)
    assert np.all(hit_merged[hit_exact])
    assert hit_merged.sum() - hit_exact.sum() < 0.1 * len(qs)  # and not much more
    env = arm.envelope()
    assert env.samples == 1 and np.all(env.extra_radius > 0)


def test_a_goal_free_of_the_meshes_but_not_of_the_hulls_validates_and_plans(ur5, tmp_path, cli):
    """Hulls are only the fast test: a configuration collides exactly when its meshes do."""
    # found by sampling points inside the shoulder link's hull at the goal: the ball of 3 cm is
    # 13 mm clear of the mesh and 75 mm deep in the hull
    goal = np.array([-0.789, -2.091, -0.177, -2.85, -0.56, 1.238])
    start = np.array([-1.2, -1.4, 1.2, -1.4, -1.5, 0.0])
    link, p = "shoulder_link_0", [0.0118, 0.0237, 0.0696]
    ball = _sphere(*p, 0.03)
    hulls_only = CollisionChecker(ur5, [ball], threads=1, exact=False)
    exact = CollisionChecker(ur5, [ball], threads=1)
    assert hulls_only.in_collision(goal) and hulls_only.check(goal).pairs == [(link, "ball")]
    assert not exact.in_collision(goal) and not exact.check(goal).in_collision
    assert not exact.collides_batch(goal[None])[0] and hulls_only.collides_batch(goal[None])[0]
    assert exact.clearance(goal)[0] > 0.01 and hulls_only.clearance(goal)[0] < -0.05
    assert exact.is_valid(start)

    ws = tmp_path / "between.yaml"
    ws.write_text(f"name: between\nrobot: {{model: ur5}}\nobstacles:\n- name: ball\n  type: sphere\n"
                  f"  size: [0.03]\n  pose: {{xyz: {p}, rpy: [0, 0, 0]}}\n"
                  f"task: {{start: {start.tolist()}, goal: {goal.tolist()}}}\nplanning: {{time_limit_s: 5.0, seed: 0}}\n")
    assert cli("validate", ws).code == 0
    run = cli("plan", ws, "--planner", "rrtconnect")
    assert run.code == 0, run.stderr
    assert run.json()["success"] and run.json()["validated"]


def test_clearance_by_branch_and_bound_is_the_smallest_mesh_distance(scene):
    """Meshes are measured only until no hull is closer; the answer is the brute-force minimum."""
    c = scene.checker
    for q in np.random.default_rng(3).uniform(scene.robot.lower / 2, scene.robot.upper / 2, (20, 6)):
        d = c.distances(q)  # every pair's mesh distance
        room = c.clearances(q)
        assert room.world_m == pytest.approx(d[c.world_pairs].min(), abs=1e-12)
        assert room.self_m == pytest.approx(d[~c.world_pairs].min(), abs=1e-12)
        human = [i for i, (_, b) in enumerate(c.pair_names) if b.startswith("human")]
        assert c.clearance(q, among="human")[0] == pytest.approx(d[human].min(), abs=1e-12)


def test_motion_checks_every_sample_in_bisection_order(two_link):
    """The spread-first motion check answers as checking every interpolated sample does."""
    from hrcplan.collision import spread_order

    for n in (1, 2, 3, 7, 64, 101):
        order = spread_order(n)
        assert sorted(order.tolist()) == list(range(n)) and order[0] == n - 1 and (n == 1 or order[-1] == 0)
    assert spread_order(101)[:4].tolist() == [100, 50, 25, 75]
    c = CollisionChecker(two_link, [_sphere(0.65, 0.65, 0.5, 0.05)])
    rng = np.random.default_rng(0)
    for _ in range(60):
        q0, q1 = rng.uniform(-np.pi, np.pi, (2, 2))
        assert c.motion_valid(q0, q1, 0.01) == bool(c.valid_batch(c.interpolate(q0, q1, 0.01)).all())


def _meshes_collide(checker: CollisionChecker, q: np.ndarray) -> bool:
    """The reference: every pair's real meshes, one configuration at a time, no hull or witness."""
    return bool(pin.computeCollisions(checker.robot.model, checker.robot.model.createData(), checker.mesh_geom,
                                      checker.mesh_geom.createData(), q, False))


def test_witnesses_are_parts_of_the_meshes(ur5):
    for mesh, witness in zip(ur5.mesh_model.geometryObjects, witness_model(ur5.mesh_model).geometryObjects):
        if isinstance(mesh.geometry, coal.BVHModelBase):
            v = np.asarray(mesh.geometry.vertices())
            w = np.asarray(witness.geometry.vertices())
            assert witness.geometry.num_tris == min(WITNESS_TRIANGLES, mesh.geometry.num_tris)
            assert np.min(np.abs(w[:, None] - v[None]).max(-1), axis=1).max() == 0  # its vertices are the mesh's


def _random_configurations(seed: int, n: int):
    """On the first static workspace, one thread: its exact checker, the same checker with hulls
    alone, ``n`` uniform random configurations and whether their real meshes collide."""
    scene = load_scene(workspace.load(STATIC[0]), check_task=False, threads=1)
    hulls = CollisionChecker(scene.robot, scene.workspace.obstacles, threads=1, exact=False)
    qs = np.random.default_rng(seed).uniform(scene.robot.lower, scene.robot.upper, (n, 6))
    return scene.checker, hulls, qs, np.array([_meshes_collide(scene.checker, q) for q in qs])


def test_exact_checker_answers_as_the_meshes_on_random_configurations():
    """Whichever test runs first (witnesses, or hulls with or without witnesses on their contacts),
    a configuration collides exactly when its real meshes do; random configurations over the whole
    joint range (most collide, some only by their hulls)."""
    checker, hulls, qs, reference = _random_configurations(seed=4, n=600)
    hull_hit = hulls.collides_batch(qs)
    assert (hull_hit & ~reference).sum() >= 3 and 0.3 < reference.mean() < 0.95  # both kinds of case occur
    assert checker.witnesses_settle() == 0.0  # a new checker starts with the hulls, witnesses on their contacts
    np.testing.assert_array_equal(checker.collides_batch(qs[:300]), reference[:300])
    assert checker.witnesses_settle() > WITNESS_FIRST_ABOVE  # after a batch that mostly collided: witnesses first
    np.testing.assert_array_equal(checker.collides_batch(qs), reference)
    assert checker.witnesses_settle() > WITNESS_FIRST_ABOVE  # and they did settle most
    checker._hull_share = checker._proof_share = 0.0  # as after free batches: hulls, then the meshes alone
    np.testing.assert_array_equal(checker.collides_batch(qs[:300]), reference[:300])
    np.testing.assert_array_equal([checker.in_collision(q) for q in qs], reference)
    for batch in np.array_split(np.arange(len(qs)), 60):  # motion checks ask whether all are valid
        assert checker.all_valid(qs[batch]) == (not reference[batch].any())


def test_single_checks_answer_as_the_meshes_in_every_branch():
    """``in_collision`` (hulls, then witnesses, then meshes, each through its broad phase) answers as
    the plain mesh checker on random configurations in every branch: hull-free, proven by a
    witness, proven by the meshes after the witnesses missed, and colliding only by the hulls; also
    for a configuration that is a strided view, as a planner may pass."""
    checker, hulls, qs, reference = _random_configurations(seed=5, n=400)
    hull = checker._collides(checker.pool, qs)
    witness = checker._collides(checker.witness_pool, qs)
    branches = {"hull-free": ~hull, "witness": hull & witness, "mesh": hull & ~witness & reference,
                "hulls only": hull & ~reference}
    assert all(flags.sum() >= 2 for flags in branches.values()), {k: int(v.sum()) for k, v in branches.items()}
    np.testing.assert_array_equal([checker.in_collision(q) for q in qs], reference)
    np.testing.assert_array_equal([checker.in_collision(q) for q in np.asfortranarray(qs)], reference)
    np.testing.assert_array_equal([checker.is_valid(q) for q in qs], ~reference)
    np.testing.assert_array_equal([hulls.in_collision(q) for q in qs], hull)


def test_motion_batches_answer_as_the_meshes_whatever_comes_first():
    """``all_valid`` against the plain mesh checker on batches built to reach each branch, with the
    witnesses asked on the first contact and without: a batch whose first hull contact is free of
    the meshes and a later one collides, one with only hull contacts (valid), one whose hull
    contacts all collide; hulls alone stop at the first contact and answer as their full batch does;
    on two threads, where the stop leaves some configurations before the contact unchecked."""
    checker, hulls, qs, reference = _random_configurations(seed=6, n=600)
    hull = hulls.collides_batch(qs)
    free, near, hit = qs[~hull], qs[hull & ~reference], qs[reference]
    assert len(near) >= 3
    batches = [np.vstack([free[:2], near[:1], free[2:4], hit[:1]]), np.vstack([free[:3], near[:3]]),
               np.vstack([near[:2], hit[:2]]), hit[:4], free[:8], near[:1]]
    expected = [False, True, False, False, True, True]
    for share in (1.0, 0.0):  # witnesses on the first contact (recently proven), or the meshes of all contacts
        answers = []
        for b in batches:
            checker._proof_share = share
            answers.append(checker.all_valid(b))
        assert answers == expected
    assert [hulls.all_valid(b) for b in batches] == [not hulls.collides_batch(b).any() for b in batches]
    big = np.vstack([free, near[:1], free])
    assert len(big) >= PARALLEL_MIN_BATCH
    two = CollisionChecker(checker.robot, checker.obstacles, threads=2)
    for share in (1.0, 0.0):
        two._proof_share = share
        assert two.all_valid(big)
        two._proof_share = share
        assert not two.all_valid(np.vstack([big[:200], hit[:1], big[200:]]))
