"""Inscribed spheres as proofs of collision: the spheres lie inside the meshes, the batched
kinematics match Pinocchio, the proof never claims a collision the meshes do not have, and the
cache of spheres is the computed result and follows the mesh's content."""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from conftest import STATIC
from hrcplan import workspace
from hrcplan.geometry_cache import cached_arrays
from hrcplan.inner_spheres import (hull_bounds, inscribed_spheres, inside, is_closed, mesh_arrays, mesh_key,
                                   triangle_distances)
from hrcplan.kinematics import BatchedKinematics
from hrcplan.robot import load_robot
from hrcplan.scene import load_scene
from hrcplan.sphere_proof import link_spheres
from hrcplan.workspace import Obstacle, Pose, RobotSpec


@pytest.fixture(scope="module")
def ur5():
    return load_robot()


def _cube(half: float = 0.1):
    """A closed cube mesh (8 vertices, 12 triangles) of half side ``half`` m about the origin."""
    v = np.array([[x, y, z] for x in (-half, half) for y in (-half, half) for z in (-half, half)], float)
    faces = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    t = np.array([tri for a, b, c, d in faces for tri in ((a, b, c), (a, c, d))])
    return v, t


def test_geometry_on_a_cube():
    v, t = _cube(0.1)
    assert is_closed(v, t) and not is_closed(v, t[:-1])  # a missing triangle opens it
    assert inside(np.array([[0.0, 0.0, 0.0], [0.09, -0.05, 0.02]]), v, t).all()
    assert not inside(np.array([[0.2, 0.0, 0.0], [0.0, 0.11, 0.0]]), v, t).any()
    np.testing.assert_allclose(triangle_distances(np.array([[0.0, 0.0, 0.0], [0.3, 0.0, 0.0], [0.2, 0.2, 0.0]]), v, t),
                               [0.1, 0.2, np.hypot(0.1, 0.1)], atol=1e-12)
    centres, radii = inscribed_spheres(v, t, 3)
    assert len(radii) >= 1 and radii[0] == pytest.approx(0.1, abs=0.01)  # the largest about the centre
    assert (np.abs(centres).max(axis=1) + radii <= 0.1).all()  # inside the cube
    diameter, inradius = hull_bounds(v)
    assert diameter == pytest.approx(0.2 * np.sqrt(3)) and inradius == pytest.approx(0.1)
    assert inscribed_spheres(v, t[:-1])[1].size == 0  # an open mesh gets none


def test_ur5_spheres_are_inside_their_meshes(ur5):
    rng = np.random.default_rng(0)
    for go in ur5.mesh_model.geometryObjects:
        if not isinstance(go.geometry, coal.BVHModelBase):
            continue
        v, t = mesh_arrays(go.geometry)
        spheres = link_spheres(go.geometry)
        assert len(spheres["radii"]) > 0
        assert inside(spheres["centres"], v, t).all()
        # every point of every triangle is at least a radius away: dense samples of the surface
        u = rng.random((len(t), 64, 2))
        u[u.sum(-1) > 1] = 1 - u[u.sum(-1) > 1]
        a, b, c = v[t[:, 0], None], v[t[:, 1], None], v[t[:, 2], None]
        surface = (a + (b - a) * u[..., :1] + (c - a) * u[..., 1:]).reshape(-1, 3)
        gaps = np.sqrt(((spheres["centres"][:, None] - surface[None]) ** 2).sum(-1)).min(axis=1)
        assert (gaps >= spheres["radii"]).all()


def test_batched_kinematics_match_pinocchio():
    for spec in (None, RobotSpec(model="panda")):
        robot = load_robot(spec)
        kinematics = BatchedKinematics(robot.model)
        qs = np.random.default_rng(1).uniform(robot.lower, robot.upper, (50, robot.dof))
        rot, trans = kinematics.placements(qs)
        data = robot.model.createData()
        for i, q in enumerate(qs):
            pin.forwardKinematics(robot.model, data, q)
            for j in range(robot.model.njoints):
                np.testing.assert_allclose(rot[j][i], data.oMi[j].rotation, atol=1e-12)
                np.testing.assert_allclose(trans[j][i], data.oMi[j].translation, atol=1e-12)


def test_proof_never_claims_what_the_meshes_do_not_have():
    """On every shipped static workspace, configurations the spheres prove collide by their meshes."""
    rng = np.random.default_rng(2)
    for path in STATIC[:4]:
        checker = load_scene(workspace.load(path), check_task=False, threads=1).checker
        qs = rng.uniform(checker.robot.lower, checker.robot.upper, (150, 6))
        proven = checker.sphere_proof.collides(qs)
        assert proven.any()
        data, gdata = checker.robot.model.createData(), checker.mesh_geom.createData()
        for q in qs[proven]:
            assert pin.computeCollisions(checker.robot.model, data, checker.mesh_geom, gdata, q, True)


def test_small_objects_that_could_hide_inside_a_link_are_not_used(ur5):
    """A ball that fits inside a link's hull may sit inside the mesh without touching it: no proof
    uses it; a wall too large for any link is used."""
    from hrcplan.collision import CollisionChecker

    small = Obstacle(name="pea", type="sphere", size=[0.01], pose=Pose(xyz=(0.3, 0.0, 0.3)))
    big = Obstacle(name="wall", type="box", size=[0.05, 2.0, 2.0], pose=Pose(xyz=(0.6, 0.0, 0.5)))
    proof = CollisionChecker(ur5, [small, big]).sphere_proof
    assert [kind for kind, *_ in proof.objects] == ["box"]
    assert proof.sphere_centres(np.zeros((1, 6))).shape == (1, len(proof.radii), 3)


def test_cache_returns_the_computed_spheres_and_follows_the_mesh(ur5, tmp_path, monkeypatch):
    monkeypatch.setenv("HRCPLAN_CACHE_DIR", str(tmp_path))
    mesh = next(go.geometry for go in ur5.mesh_model.geometryObjects if isinstance(go.geometry, coal.BVHModelBase))
    v, t = mesh_arrays(mesh)
    computed = inscribed_spheres(v, t, 4)
    calls = []

    def compute():
        calls.append(1)
        return {"centres": computed[0], "radii": computed[1]}

    first = cached_arrays("test", mesh_key(v, t), compute)
    again = cached_arrays("test", mesh_key(v, t), compute)
    assert len(calls) == 1 and len(list(tmp_path.iterdir())) == 1
    np.testing.assert_array_equal(again["centres"], computed[0])
    np.testing.assert_array_equal(again["radii"], first["radii"])
    moved = v.copy()
    moved[0, 0] += 1e-6  # the mesh file changed: another key, computed again
    assert mesh_key(moved, t) != mesh_key(v, t)
    cached_arrays("test", mesh_key(moved, t), compute)
    assert len(calls) == 2
    (tmp_path / f"test-{mesh_key(v, t)}.npz").write_bytes(b"not an npz")  # a damaged entry: computed again
    cached_arrays("test", mesh_key(v, t), compute)
    assert len(calls) == 3
    spheres = link_spheres(mesh)  # the checker's entry: the computation's result
    np.testing.assert_array_equal(spheres["radii"], inscribed_spheres(v, t, len(spheres["radii"]))[1])
