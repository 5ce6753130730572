"""Collisions proven by spheres inside the links' meshes, for a whole batch in NumPy.

A sphere inside a link's closed mesh that reaches into a world object (an obstacle or an arm
capsule) proves the mesh collides with it, when the object is too large to fit in the link's hull
(:mod:`hrcplan.inner_spheres`). The objects are tested shrunk by :data:`DEPTH_M`, so that the mesh's
surface reaches at least that deep into the object and Coal's narrow phase, which the answer must
match, sees the contact for certain. The proof never says "free": configurations it does not prove
go on to the hulls and meshes. One batched forward kinematics and a few array operations per
object cost a fraction of one pass of Pinocchio's broad phase.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin

from hrcplan.geometry_cache import cached_arrays
from hrcplan.inner_spheres import hull_bounds, inscribed_spheres, mesh_arrays, mesh_key
from hrcplan.kinematics import BatchedKinematics

DEPTH_M = 1e-4  # the mesh must reach this deep into an object for the proof to count
MIN_YIELD = 0.02  # an object is tested while it proves at least this share of the configurations tested
RECENT = 0.2  # weight of the latest batch in an object's yield
BLOCK = 1024  # configurations tested at once (larger batches in blocks: 25 % faster than 5000 at once)
REFRESH = 8  # every this many tests an object tries all its spheres and chooses the few it keeps
MIN_GAIN = 0.002  # a sphere is kept while it proves at least this share of the configurations more
SPHERES_PER_LINK = 4  # inscribed spheres per link mesh (a greedy cover of its interior)
SPHERES_VERSION = 2  # bump when inner_spheres changes what it computes (names new cache entries)


_IN_PROCESS: dict[int, tuple[object, dict[str, np.ndarray]]] = {}


def link_spheres(mesh) -> dict[str, np.ndarray]:
    """Inscribed spheres (``centres`` (K, 3), ``radii`` (K,), mesh frame, m) and hull bounds
    (``bounds``: diameter, inradius bound) of a Coal BVH mesh, cached on disk by its content (and
    in this process by the mesh object, which checkers of one robot share)."""
    held = _IN_PROCESS.get(id(mesh))
    if held is not None and held[0] is mesh:
        return held[1]
    vertices, triangles = mesh_arrays(mesh)

    def compute() -> dict[str, np.ndarray]:
        centres, radii = inscribed_spheres(vertices, triangles, SPHERES_PER_LINK)
        return {"centres": centres, "radii": radii, "bounds": np.array(hull_bounds(vertices))}

    spheres = cached_arrays(f"spheres{SPHERES_VERSION}x{SPHERES_PER_LINK}", mesh_key(vertices, triangles), compute)
    if len(_IN_PROCESS) >= 64:
        _IN_PROCESS.pop(next(iter(_IN_PROCESS)))
    _IN_PROCESS[id(mesh)] = (mesh, spheres)  # holding the mesh keeps its id
    return spheres


def _object_size(shape) -> tuple[str, np.ndarray, float, float] | None:
    """(kind, parameters shrunk by DEPTH_M, diameter m, inscribed-ball radius m) of a convex world
    object, or None for a shape the proof does not handle (or one thinner than 2 DEPTH_M)."""
    if isinstance(shape, coal.Box):
        half = np.asarray(shape.halfSide, float) - DEPTH_M
        return ("box", half, 2 * float(np.linalg.norm(half)), float(half.min())) if half.min() > 0 else None
    if isinstance(shape, coal.Sphere):
        r = shape.radius - DEPTH_M
        return ("sphere", np.array([r]), 2 * r, r) if r > 0 else None
    if isinstance(shape, coal.Capsule):
        r = shape.radius - DEPTH_M
        return ("capsule", np.array([r, shape.halfLength]), 2 * (r + shape.halfLength), r) if r > 0 else None
    if isinstance(shape, coal.Cylinder):
        r, h = shape.radius - DEPTH_M, shape.halfLength - DEPTH_M
        return ("cylinder", np.array([r, h]), 2 * float(np.hypot(r, h)), min(r, h)) if min(r, h) > 0 else None
    return None


def _volume(kind: str, params: np.ndarray) -> float:
    """Volume (m^3) of a shrunk object (see :func:`_object_size`)."""
    if kind == "box":
        return float(np.prod(2 * params))
    if kind == "sphere":
        return 4 / 3 * np.pi * params[0] ** 3
    if kind == "capsule":
        return np.pi * params[0] ** 2 * (2 * params[1] + 4 / 3 * params[0])
    return np.pi * params[0] ** 2 * 2 * params[1]


class SphereProof:
    """Proves collisions of configurations with world objects by the links' inscribed spheres.

    Parameters
    ----------
    model : the robot's kinematic model
    geom : a geometry model whose first ``n_robot`` objects are the robot's real meshes (BVHs) and
        the rest world objects (parent joint 0); its collision pairs say which links meet which objects
    n_robot : number of robot objects in ``geom``
    """

    def __init__(self, model: pin.Model, geom: pin.GeometryModel, n_robot: int):
        self.kinematics = BatchedKinematics(model)
        pairs = {(p.first, p.second) for p in geom.collisionPairs if p.second >= n_robot}
        links, joints, centres, radii = [], [], [], []
        for i in range(n_robot):
            go = geom.geometryObjects[i]
            if go.parentJoint == 0 or not isinstance(go.geometry, coal.BVHModelBase):
                continue
            spheres = link_spheres(go.geometry)
            placement = go.placement
            local = spheres["centres"] @ np.asarray(placement.rotation).T + np.asarray(placement.translation)
            links += [(i, spheres["bounds"])] * len(local)
            joints += [go.parentJoint] * len(local)
            centres.append(local)
            radii.append(spheres["radii"])
        self.joints = np.array(joints, dtype=int)
        self.centres = np.concatenate(centres) if centres else np.zeros((0, 3))  # joint frames
        self.radii = np.concatenate(radii) if radii else np.zeros(0)
        self.objects = []  # (kind, params, rotation R (None: identity), t @ R, spheres allowed (S,), volume)
        for j in range(n_robot, geom.ngeoms):
            go = geom.geometryObjects[j]
            size = _object_size(go.geometry)
            if size is None or go.parentJoint != 0:
                continue
            kind, params, diameter, inradius = size
            # the object cannot lie inside the link's hull: larger diameter or larger inscribed ball
            allowed = np.array([(i, j) in pairs and (diameter > bounds[0] or inradius > bounds[1])
                                for i, bounds in links], dtype=bool)
            if allowed.any():
                rot = np.ascontiguousarray(go.placement.rotation, dtype=float)
                trans = np.asarray(go.placement.translation, float) @ rot
                self.objects.append((kind, params, None if np.array_equal(rot, np.eye(3)) else rot, trans, allowed,
                                     _volume(kind, params)))
        ordered = sorted(self.objects, key=lambda o: -o[5])  # largest first
        self.objects = [(kind, params.astype(np.float32), rot if rot is None else rot.astype(np.float32),
                         trans.astype(np.float32)) for kind, params, rot, trans, _, _ in ordered]
        self.candidates = [np.flatnonzero(o[4]) for o in ordered]  # the spheres each object may be tested with
        self.chosen = list(self.candidates)  # those it is tested with between refreshes
        self.radii2 = (self.radii ** 2).astype(np.float32)
        self.yields = np.ones(len(self.objects))  # recent share of the tested configurations each proved
        self.tests = np.zeros(len(self.objects), dtype=int)
        self._by_joint = [(j, np.flatnonzero(self.joints == j)) for j in np.unique(self.joints)]

    @staticmethod
    def supports(model: pin.Model) -> bool:
        return BatchedKinematics.supports(model)

    @property
    def empty(self) -> bool:
        """True when no sphere can prove anything (no closed mesh, or no large enough object)."""
        return not self.objects

    def sphere_centres(self, qs: np.ndarray, spheres: np.ndarray | None = None) -> np.ndarray:
        """World centres (N, S, 3) m of the spheres (indices ``spheres``, default all S) at
        configurations ``qs`` (N, nq); the others' rows are 0."""
        rot, trans = self.kinematics.placements(qs)
        n = len(qs)
        wanted = np.ones(len(self.radii), dtype=bool) if spheres is None else np.isin(np.arange(len(self.radii)), spheres)
        out = np.empty((n, len(self.radii), 3))
        out[:, ~wanted] = 0.0
        for j, idx in self._by_joint:  # (3 N, 3) x (3, s): one matrix product per joint
            idx = idx[wanted[idx]]
            if len(idx):
                local = (rot[j].reshape(3 * n, 3) @ self.centres[idx].T).reshape(n, 3, len(idx))
                out[:, idx] = local.transpose(0, 2, 1) + trans[j][:, None]
        return out

    def collides(self, qs: np.ndarray) -> np.ndarray:
        """(N,) bool: True where a sphere reaches into an object, i.e. the meshes are proven to collide.

        Objects are tested largest first, each on the configurations no earlier object proved, and
        only while it proves at least :data:`MIN_YIELD` of the configurations it is tested on (its
        recent yield; an object skipped drifts back toward being tested). Each object tests the
        few spheres that proved most for it: every :data:`REFRESH` th test it tries all of them and
        keeps a greedy cover of what they proved (each next sphere proving at least
        :data:`MIN_GAIN` more of the configurations). Distances are compared in float32: its
        rounding (< 1e-6 m here) is far inside the :data:`DEPTH_M` margin. Testing fewer spheres
        only proves less: never a collision the meshes do not have."""
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        if len(qs) > BLOCK:  # blocks whose arrays stay in the cache
            return np.concatenate([self.collides(qs[i:i + BLOCK]) for i in range(0, len(qs), BLOCK)])
        hit = np.zeros(len(qs), dtype=bool)
        if self.empty or not len(qs):
            return hit
        plan = []  # (object index, sphere indices, refresh)
        for k in range(len(self.objects)):
            if self.yields[k] < MIN_YIELD:
                self.yields[k] += RECENT * RECENT * (1.0 - self.yields[k])
                continue
            refresh = self.tests[k] % REFRESH == 0
            plan.append((k, self.candidates[k] if refresh else self.chosen[k], refresh))
            self.tests[k] += 1
        if not plan:
            return hit
        world = self.sphere_centres(qs, np.unique(np.concatenate([cols for _, cols, _ in plan]))).astype(np.float32)
        todo = None  # None: every configuration
        for k, cols, refresh in plan:
            kind, params, rot, trans = self.objects[k]
            inside = self._inside(kind, params, rot, trans, (world if todo is None else world[todo])[:, cols], cols)
            if refresh:
                self.chosen[k] = cols[_greedy_cover(inside, MIN_GAIN)]
            proven = inside.any(axis=1)
            self.yields[k] += RECENT * (proven.mean() - self.yields[k])
            if todo is None:
                hit, todo = proven, np.flatnonzero(~proven)
            else:
                hit[todo[proven]] = True
                todo = todo[~proven]
            if not len(todo):
                break
        return hit

    def _inside(self, kind: str, params: np.ndarray, rot: np.ndarray | None, trans: np.ndarray, spheres: np.ndarray,
                cols: np.ndarray) -> np.ndarray:
        """(n, s) bool: sphere ``cols`` (centres ``spheres`` (n, s, 3), float32) reaches into the object."""
        n = len(spheres)
        if rot is None:  # axis-aligned: a translation
            p = spheres - trans
        else:
            p = (spheres.reshape(-1, 3) @ rot).reshape(n, len(cols), 3)
            p -= trans  # in the object's frame
        if kind == "box":
            np.abs(p, out=p)
            p -= params
            np.maximum(p, 0.0, out=p)
            return np.einsum("nsk,nsk->ns", p, p) < self.radii2[cols]
        if kind == "sphere":
            return np.einsum("nsk,nsk->ns", p, p) < (self.radii[cols] + params[0]) ** 2
        if kind == "capsule":
            axial = np.maximum(np.abs(p[..., 2]) - params[1], 0.0)
            return np.einsum("nsk,nsk->ns", p[..., :2], p[..., :2]) + axial ** 2 < (self.radii[cols] + params[0]) ** 2
        radial = np.maximum(np.hypot(p[..., 0], p[..., 1]) - params[0], 0.0)  # cylinder
        axial = np.maximum(np.abs(p[..., 2]) - params[1], 0.0)
        return radial ** 2 + axial ** 2 < self.radii2[cols]


def _greedy_cover(inside: np.ndarray, min_gain: float) -> np.ndarray:
    """Column indices of ``inside`` (n, s) bool in greedy order, each next covering the most rows not
    yet covered, while it covers at least ``min_gain`` n of them (at least one column)."""
    covered = np.zeros(len(inside), dtype=bool)
    chosen: list[int] = []
    while len(chosen) < inside.shape[1]:
        gain = (inside & ~covered[:, None]).sum(axis=0)
        gain[chosen] = -1
        best = int(np.argmax(gain))
        if chosen and gain[best] < max(1.0, min_gain * len(inside)):
            break
        chosen.append(best)
        covered |= inside[:, best]
    return np.array(chosen, dtype=int)
