"""The one collision checker every planner shares (Pinocchio GeometryModel + Coal).

It checks the robot against the static obstacles, against itself (pairs the SRDF does not
disable) and against the person's arm: two capsules per arm pose (upper arm, forearm) whose radii
carry the safety margin. A configuration is in collision exactly when its real meshes (Coal BVHs)
are, answered by three geometries of each link, cheapest first:

* the convex hull (contains the mesh): a free hull proves a free mesh;
* the witness, the ``WITNESS_TRIANGLES`` largest triangles of the mesh (a subset of its surface):
  a colliding witness proves a colliding mesh, and on a colliding configuration it costs a fraction
  of the mesh (most configurations whose hulls collide are settled here);
* the mesh itself, only for configurations whose hulls collide and whose witnesses do not.

Batches ask the witnesses first, and then the hulls of the rest, while witnesses settle many
configurations (uniform sampling: most collide deeply); else the hulls, then witnesses on the hull
contacts while they settle enough of them, then the meshes (a planner's motions are mostly free,
and its hull contacts mostly near contacts that witnesses miss), as the checker's last few
batches show: the order changes the cost, never the answer. Motion checks only ask whether every
sample is valid (:meth:`CollisionChecker.all_valid`): the hulls stop at the first contact and its
witnesses usually prove the collision there (while they recently have), else the meshes of the hull
contacts stop at the first collision. A single configuration (a planner's state check) goes through
the same broad phases as a batch of one.

The arm can be one pose or a set of poses (K samples x M predicted steps);
:meth:`CollisionChecker.at_steps` restricts a checker to some time steps. Yes/no checks skip the
arm capsules that lie inside another one (:func:`covered_capsules`): the union, hence every answer,
is the same, and a predicted arm's capsules, widening with the horizon, mostly cover the earlier
steps' (the shipped predictor's 2 s ahead: 2 to 15 of the 102 capsules left on the static
workspaces). Geometry fixed to the world (the robot's base link) is never paired with the
world's obstacles or the arm: nothing the robot does can change such a contact.

Yes/no checks go through Pinocchio's parallel tree broad phase (one dynamic AABB tree per joint
subtree and thread, so world objects, many arm capsules among them, are never tested against each
other); :meth:`CollisionChecker.check` runs the narrow phase of every pair, which also names the pairs.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass, field
from typing import Sequence

import coal
import numpy as np
import pinocchio as pin

from hrcplan.robot import Robot, se3
from hrcplan.workspace import HumanSpec, Obstacle

HUMAN_PREFIX = "human"
FIRST_BATCH = 4  # motion checks test this many spread samples first: most colliding motions fail there, cheaply
BATCH_GROWTH = 4  # each further batch of a motion check is this many times larger
PARALLEL_MIN_BATCH = 256  # smaller batches run on one thread: waking the others costs more than it saves
WITNESS_TRIANGLES = 48  # per link mesh: settle ~97 % of the colliding configurations in ~1.4x a hull pass
WITNESS_FIRST_ABOVE = 0.35  # share witnesses settle above which they go first (both orders cost the same there)
WITNESS_ON_CONTACTS_ABOVE = 0.4  # share of hull contacts witnesses settle above which they go before the meshes
RECENT = 0.2  # weight of the latest batch in the shares of recent batches (about the last five count)
CHUNK = 512  # a larger batch is checked in chunks, each ordered by the ones before it


def _threads() -> int:
    return max(1, len(os.sched_getaffinity(0)))


def obstacle_geometry(ob: Obstacle) -> coal.CollisionGeometry:
    """The Coal shape of a workspace obstacle (sizes in metres)."""
    s = ob.size
    if ob.type == "box":
        return coal.Box(*s)
    if ob.type == "sphere":
        return coal.Sphere(s[0])
    if ob.type == "capsule":
        return coal.Capsule(s[0], s[1])
    return coal.Cylinder(s[0], s[1])


def witness_mesh(mesh: coal.BVHModelBase, triangles: int = WITNESS_TRIANGLES) -> coal.BVHModelBase:
    """A BVH of the ``triangles`` largest triangles of ``mesh`` (all of them if it has no more): a
    subset of the mesh's surface, so whatever collides with it collides with the mesh."""
    if mesh.num_tris <= triangles:
        return mesh.clone()
    v = np.asarray(mesh.vertices())
    tri = np.array([[t[0], t[1], t[2]] for t in (mesh.tri_indices(i) for i in range(mesh.num_tris))])
    area = np.linalg.norm(np.cross(v[tri[:, 1]] - v[tri[:, 0]], v[tri[:, 2]] - v[tri[:, 0]]), axis=1)
    keep = tri[np.argsort(-area, kind="stable")[:triangles]]
    used, local = np.unique(keep, return_inverse=True)
    witness = type(mesh)()
    witness.beginModel(len(keep), len(used))
    witness.addVertices(v[used])
    witness.addTriangles(local.reshape(-1, 3).astype(np.int64))
    witness.endModel()
    return witness


_WITNESS_MODELS: dict[int, tuple[pin.GeometryModel, pin.GeometryModel]] = {}


def witness_model(mesh_model: pin.GeometryModel) -> pin.GeometryModel:
    """``mesh_model`` with every mesh replaced by its :func:`witness_mesh` (primitives kept: they are
    exact), built once per mesh model."""
    cached = _WITNESS_MODELS.get(id(mesh_model))
    if cached is None or cached[0] is not mesh_model:
        witness = mesh_model.clone()
        for go in witness.geometryObjects:
            if isinstance(go.geometry, coal.BVHModelBase):
                go.geometry = witness_mesh(go.geometry)
        if len(_WITNESS_MODELS) >= 8:
            _WITNESS_MODELS.pop(next(iter(_WITNESS_MODELS)))
        cached = _WITNESS_MODELS[id(mesh_model)] = (mesh_model, witness)  # holding the model keeps its id
    return cached[1]


def segment_placement(p0: np.ndarray, p1: np.ndarray) -> pin.SE3:
    """The placement of a z-aligned, centred shape (capsule, cylinder) spanning segment p0 -> p1."""
    axis = np.asarray(p1, float) - np.asarray(p0, float)
    n = np.linalg.norm(axis)
    z = axis / n if n > 1e-12 else np.array([0.0, 0.0, 1.0])
    rot = pin.Quaternion.FromTwoVectors(np.array([0.0, 0.0, 1.0]), z).matrix()
    return pin.SE3(rot, (np.asarray(p0, float) + np.asarray(p1, float)) / 2)


@dataclass(frozen=True)
class HumanArm:
    """The person's arm as capsules: ``joints`` (K, M, 3, 3) = samples x steps x (shoulder, elbow, wrist) xyz (m).

    ``radii`` are the upper-arm and forearm radii (m) without the margin; ``margin`` (m) is added to
    both. ``times_s`` (M,) says how far ahead of now each step is (0: now; default all 0).
    ``extra_radius`` (M, 2), if given, widens each step's two capsules further (see :meth:`envelope`).
    """

    joints: np.ndarray
    radii: tuple[float, float]
    margin: float = 0.0
    times_s: np.ndarray | None = None
    extra_radius: np.ndarray | None = None

    def __post_init__(self) -> None:
        j = np.asarray(self.joints, dtype=float)
        while j.ndim < 4:
            j = j[None]
        if j.shape[-2:] != (3, 3):
            raise ValueError(f"arm joints must end in (3, 3), got {j.shape}")
        object.__setattr__(self, "joints", j)
        times = np.zeros(j.shape[1]) if self.times_s is None else np.asarray(self.times_s, dtype=float)
        object.__setattr__(self, "times_s", times)
        extra = np.zeros((j.shape[1], 2)) if self.extra_radius is None else np.asarray(self.extra_radius, float)
        object.__setattr__(self, "extra_radius", extra)

    @classmethod
    def from_spec(cls, spec: HumanSpec, joints: np.ndarray, times_s: np.ndarray | None = None) -> "HumanArm":
        return cls(joints, (spec.upper_arm_radius, spec.forearm_radius), spec.safety_margin, times_s)

    @classmethod
    def now_and_ahead(cls, spec: HumanSpec, now: np.ndarray, ahead: np.ndarray, ahead_times_s: np.ndarray
                      ) -> "HumanArm":
        """The arm now (3, 3) followed by K predicted samples ``ahead`` (K, M, 3, 3) at ``ahead_times_s``
        (M,) seconds: joints (K, 1 + M, 3, 3), step 0 the current pose of every sample."""
        joints = np.concatenate([np.broadcast_to(now, (len(ahead), 1, 3, 3)), ahead], axis=1)
        return cls.from_spec(spec, joints, np.concatenate([[0.0], ahead_times_s]))

    @property
    def samples(self) -> int:
        return self.joints.shape[0]

    @property
    def steps(self) -> int:
        return self.joints.shape[1]

    def at_steps(self, steps: Sequence[int]) -> "HumanArm":
        steps = list(steps)
        return HumanArm(self.joints[:, steps], self.radii, self.margin, self.times_s[steps],
                        self.extra_radius[steps])

    def with_margin(self, margin: float) -> "HumanArm":
        return HumanArm(self.joints, self.radii, margin, self.times_s, self.extra_radius)

    def envelope(self) -> "HumanArm":
        """One capsule pair per step that contains every sample's: the mean pose, each capsule widened
        by the largest distance of a sample's segment end from the mean's (a point of a sample's
        segment is the same blend of its ends as the mean's point, so it is at most that far away)."""
        mean = self.joints.mean(axis=0)
        dev = np.linalg.norm(self.joints - mean, axis=-1).max(axis=0)  # (M, 3) per joint
        extra = self.extra_radius + np.stack([dev[:, :2].max(1), dev[:, 1:].max(1)], axis=1)
        return HumanArm(mean, self.radii, self.margin, self.times_s, extra)

    def segments(self) -> tuple[list[str], np.ndarray, np.ndarray]:
        """Every arm segment of every sample and step, in :meth:`capsules` order: names, ends (N, 2, 3)
        (m) and radii (N,) (m, margin and widening included)."""
        names = [f"{HUMAN_PREFIX}/k{k}/m{m}/{seg}" for k in range(self.samples) for m in range(self.steps)
                 for seg in ("upper_arm", "forearm")]
        ends = np.stack([self.joints[..., :2, :], self.joints[..., 1:, :]], axis=-2).reshape(-1, 2, 3)
        radii = (np.asarray(self.radii) + self.margin + self.extra_radius)[None].repeat(self.samples, 0).reshape(-1)
        return names, ends, radii

    def capsules(self):
        """Yield (name, coal.Capsule, SE3) for every arm segment of every sample and step."""
        names, ends, radii = self.segments()
        for name, (p0, p1), radius in zip(names, ends, radii):
            length = float(np.linalg.norm(p1 - p0))
            yield name, coal.Capsule(float(radius), max(length, 1e-6)), segment_placement(p0, p1)


COVER_SLACK_M = 1e-4  # a capsule counts as covered only this far inside another (robust to GJK's tolerance)
COVER_MAX_CAPSULES = 512  # more arm capsules are all checked: finding the covered ones is quadratic (0.2 s at 512)


def covered_capsules(ends: np.ndarray, radii: np.ndarray) -> np.ndarray:
    """Flags (N,): capsule i (segment ``ends[i]`` (2, 3) m, radius ``radii[i]`` m) lies inside another
    capsule, at least ``COVER_SLACK_M`` inside its surface. Capsule i is inside capsule j exactly when
    both of its ends are within r_j - r_i of j's segment (the distance to a segment is convex, so
    along i's segment it is largest at an end). Covering is strict, hence a partial order: every
    covered capsule lies inside an uncovered one, and the uncovered ones have the same union."""
    a, b = ends[:, 0], ends[:, 1]  # (N, 3): segment j from a_j to b_j
    ab = b - a
    ab2 = np.maximum((ab * ab).sum(1), 1e-18)
    covered = np.zeros(len(ends), dtype=bool)
    rows = max(1, (1 << 18) // max(1, len(ends)))  # capsules i per chunk: bounded memory for K x M capsules
    for i0 in range(0, len(ends), rows):
        p = ends[i0:i0 + rows, None]  # (n, 1, 2, 3): both ends of capsule i against every segment j
        t = np.clip(np.einsum("ijkd,jd->ijk", p - a[None, :, None], ab) / ab2[None, :, None], 0.0, 1.0)
        far = np.linalg.norm(p - (a[None, :, None] + t[..., None] * ab[None, :, None]), axis=-1).max(axis=2)
        inside = far + radii[i0:i0 + rows, None] <= radii[None, :] - COVER_SLACK_M  # (n, N)
        inside[np.arange(len(p)), np.arange(i0, i0 + len(p))] = False  # not inside itself
        covered[i0:i0 + rows] = inside.any(axis=1)
    return covered


@dataclass(frozen=True)
class Clearances:
    """The room (m) a configuration leaves: to the world (obstacles and the person's arm, margin
    included) and to the robot itself, each with its closest pair (None: no such pairs)."""

    world_m: float
    world_pair: tuple[str, str] | None
    self_m: float
    self_pair: tuple[str, str] | None


@dataclass(frozen=True)
class CollisionReport:
    """The result of one configuration's check: whether it collides and which named pairs do."""

    in_collision: bool
    pairs: list[tuple[str, str]] = field(default_factory=list)


@functools.lru_cache(maxsize=256)
def spread_order(n: int) -> np.ndarray:
    """Indices 0..n-1 of a motion's samples in bisection order: the end, the midpoint, the quarter
    points, the eighths, ..., so that every prefix is spread along the motion; the start (usually a
    known valid state) last. (n,), read-only (cached per n: motion checks ask for the same few n)."""
    order, seen, parts = [n - 1] if n > 1 else [], np.zeros(n, dtype=bool), 1
    seen[order] = True
    while len(order) < n - 1:
        parts *= 2
        grid = np.unique(np.round(np.linspace(0, n - 1, parts + 1)).astype(int))
        new = grid[~seen[grid] & (grid > 0)]
        seen[new] = True
        order += new.tolist()
    out = np.array(order + [0], dtype=int)
    out.flags.writeable = False
    return out


def spread_batches(n: int, max_batch: int | None = None):
    """The indices of :func:`spread_order` (n samples) in batches of :data:`FIRST_BATCH`, each
    :data:`BATCH_GROWTH` times larger than the one before (at most ``max_batch``): a motion check
    stops at the first batch with an invalid sample."""
    order, start, size = spread_order(n), 0, FIRST_BATCH
    while start < len(order):
        yield order[start:start + size]
        start, size = start + size, size * BATCH_GROWTH if max_batch is None else min(size * BATCH_GROWTH, max_batch)


class CollisionChecker:
    """Collision checks of a robot against static obstacles, itself and the human arm.

    Parameters
    ----------
    robot : Robot
    obstacles : sequence of workspace obstacles (world frame)
    human : HumanArm or None
    self_collision : check the robot against itself (pairs the SRDF does not disable)
    merge_samples : check K > 1 arm samples as their per-step :meth:`HumanArm.envelope`, which
        contains every sample's capsules: conservative, with K times fewer pairs
    threads : threads for batched checks, fixed at construction (default: the CPUs this process may use)
    exact : answer as the links' real meshes do (False: the hulls' conservative answer)
    """

    def __init__(self, robot: Robot, obstacles: Sequence[Obstacle] = (), human: HumanArm | None = None,
                 self_collision: bool = True, threads: int | None = None, merge_samples: bool = True,
                 exact: bool = True):
        self.robot = robot
        self.obstacles = list(obstacles)
        self.human = human
        self.self_collision = self_collision
        self.merge_samples = merge_samples
        self._threads = threads or _threads()
        self.geom = self._build_geometry(robot.collision_model)
        self.gdata = self.geom.createData()
        # the same objects and pairs with the witnesses and the real meshes, asked where hulls collide
        self.exact = bool(exact and robot.mesh_model is not None)
        self.mesh_geom = self._build_geometry(robot.mesh_model) if self.exact else None
        self.mesh_gdata = self.mesh_geom.createData() if self.exact else None
        self.data = robot.model.createData()
        self._lower, self._upper = robot.lower - 1e-9, robot.upper + 1e-9  # rad, with a rounding tolerance
        self.pair_names = [(self.geom.geometryObjects[p.first].name, self.geom.geometryObjects[p.second].name)
                           for p in self.geom.collisionPairs]
        n_robot = robot.collision_model.ngeoms
        self.world_pairs = np.array([p.second >= n_robot for p in self.geom.collisionPairs], dtype=bool)
        self._pool = self._mesh_pool = self._witness_pool = None
        # over recent batches (for the test order): the share of configurations whose hulls collide,
        # and of those, the share whose witnesses do (1 until witnesses are asked)
        self._hull_share, self._proof_share, self._batches = 0.0, 1.0, 0

    # --- construction -------------------------------------------------------------------------
    def _arm(self) -> HumanArm | None:
        """The arm as the checker sees it: each step's envelope of the samples when they are merged."""
        if self.human is None:
            return None
        return self.human.envelope() if self.merge_samples and self.human.samples > 1 else self.human

    # yes/no checks (the broad-phase pools) skip arm capsules inside others: the same union, so the
    # same answers, with fewer pairs (a predicted arm's widening capsules mostly cover the earlier
    # steps'); check, distances and clearances name and measure every capsule. Built on first use.
    @functools.cached_property
    def _covered_arm(self) -> np.ndarray:
        """Flags of the arm's capsules (in :meth:`HumanArm.capsules` order) inside another one."""
        arm = self._arm()
        if arm is None:
            return np.zeros(0, dtype=bool)
        _, ends, radii = arm.segments()
        return covered_capsules(ends, radii) if len(radii) <= COVER_MAX_CAPSULES else np.zeros(len(radii), bool)

    @functools.cached_property
    def checked_geom(self) -> pin.GeometryModel:
        """The hulls' geometry of yes/no checks: :attr:`geom` without the covered arm capsules."""
        covered = self._covered_arm
        return self._build_geometry(self.robot.collision_model, covered) if covered.any() else self.geom

    @functools.cached_property
    def checked_mesh_geom(self) -> pin.GeometryModel | None:
        """The meshes' geometry of yes/no checks (exact checkers): :attr:`mesh_geom` without the covered capsules."""
        if not self.exact:
            return None
        covered = self._covered_arm
        return self._build_geometry(self.robot.mesh_model, covered) if covered.any() else self.mesh_geom

    @functools.cached_property
    def witness_geom(self) -> pin.GeometryModel | None:
        """The witnesses' geometry of yes/no checks (exact checkers), without the covered capsules."""
        return self._build_geometry(witness_model(self.robot.mesh_model), self._covered_arm) if self.exact else None

    def _build_geometry(self, robot_geom: pin.GeometryModel, skip_arm: np.ndarray | None = None) -> pin.GeometryModel:
        """The robot's geometry ``robot_geom``, the obstacles and the arm's capsules (but those flagged
        in ``skip_arm``), with the pairs to check: moving links against the world, and self pairs."""
        geom = pin.GeometryModel()
        for go in robot_geom.geometryObjects:
            geom.addGeometryObject(go.copy())
        n_robot = geom.ngeoms
        moving = [i for i in range(n_robot) if geom.geometryObjects[i].parentJoint != 0]
        if self.self_collision:
            self._add_self_pairs(geom, n_robot)
        world = []
        for ob in self.obstacles:
            world.append(geom.addGeometryObject(pin.GeometryObject(ob.name, 0, 0, se3(ob.pose),
                                                                   obstacle_geometry(ob))))
        arm = self._arm()
        if arm is not None:
            for i, (name, shape, placement) in enumerate(arm.capsules()):
                if skip_arm is None or not skip_arm[i]:
                    world.append(geom.addGeometryObject(pin.GeometryObject(name, 0, 0, placement, shape)))
        for i in moving:
            for j in world:
                geom.addCollisionPair(pin.CollisionPair(i, j))
        return geom

    def _add_self_pairs(self, geom: pin.GeometryModel, n_robot: int) -> None:
        model = self.robot.model
        robot_only = pin.GeometryModel()
        for i in range(n_robot):
            robot_only.addGeometryObject(geom.geometryObjects[i].copy())
        robot_only.addAllCollisionPairs()
        if self.robot.srdf is not None:
            pin.removeCollisionPairs(model, robot_only, str(self.robot.srdf))
        for p in robot_only.collisionPairs:
            a, b = robot_only.geometryObjects[p.first], robot_only.geometryObjects[p.second]
            ja, jb = a.parentJoint, b.parentJoint
            adjacent = ja == jb or model.parents[ja] == jb or model.parents[jb] == ja
            if self.robot.srdf is None and adjacent:
                continue  # without an SRDF, neighbouring links touch at their joint by construction
            geom.addCollisionPair(pin.CollisionPair(p.first, p.second))

    def with_human(self, human: HumanArm | None, merge_samples: bool | None = None) -> "CollisionChecker":
        """A checker of the same robot and obstacles with another arm (or none)."""
        merge = self.merge_samples if merge_samples is None else merge_samples
        return CollisionChecker(self.robot, self.obstacles, human, self.self_collision, self.threads, merge,
                                self.exact)

    def at_steps(self, steps: Sequence[int]) -> "CollisionChecker":
        """A checker whose arm holds only the given predicted time steps (all samples)."""
        if self.human is None:
            return self
        return self.with_human(self.human.at_steps(steps))

    @property
    def threads(self) -> int:
        """Threads of batched checks, fixed at construction (the broad-phase pool is built for them)."""
        return self._threads

    def _broadphase_pool(self, attribute: str, geom: pin.GeometryModel):
        """The broad-phase pool of ``geom`` kept in ``attribute`` (built on first use)."""
        if getattr(self, attribute) is None:
            setattr(self, attribute, pin.TreeBroadPhaseManagerPool_DynamicAABBTreeCollisionManager(
                self.robot.model, geom, self.threads))
        return getattr(self, attribute)

    @property
    def pool(self):
        """The broad-phase pool of the hulls (built on first use; no covered arm capsule)."""
        return self._broadphase_pool("_pool", self.checked_geom)

    @property
    def mesh_pool(self):
        """The broad-phase pool of the meshes (built on first use; exact checkers only; no covered arm capsule)."""
        return self._broadphase_pool("_mesh_pool", self.checked_mesh_geom)

    @property
    def witness_pool(self):
        """The broad-phase pool of the witnesses (built on first use; exact checkers only)."""
        return self._broadphase_pool("_witness_pool", self.witness_geom)

    @property
    def num_pairs(self) -> int:
        return len(self.geom.collisionPairs)

    # --- checks ---------------------------------------------------------------------------------
    def check(self, q: np.ndarray) -> CollisionReport:
        """Check one configuration (rad) against every pair and name the colliding ones."""
        q = np.asarray(q, dtype=float)
        hit = pin.computeCollisions(self.robot.model, self.data, self.geom, self.gdata, q, False)
        gdata = self.gdata
        if hit and self.exact:
            hit = pin.computeCollisions(self.robot.model, self.data, self.mesh_geom, self.mesh_gdata, q, False)
            gdata = self.mesh_gdata
        pairs = [self.pair_names[i] for i, r in enumerate(gdata.collisionResults) if r.isCollision()] \
            if hit else []
        return CollisionReport(bool(hit), pairs)

    def in_collision(self, q: np.ndarray) -> bool:
        """Whether one configuration collides (stops at the first colliding pair): the hulls, and where
        they collide, the witnesses, then the meshes, each through its broad phase (the tree broad phase
        on one configuration costs a third of every pair's narrow phase)."""
        q = np.array(q, dtype=float).reshape(-1, 1)  # (dof, 1), contiguous: a batch of one
        hit = pin.computeCollisionsInParallel(1, self.pool, q, True)[0]
        if hit and self.exact:
            hit = (pin.computeCollisionsInParallel(1, self.witness_pool, q, True)[0]
                   or pin.computeCollisionsInParallel(1, self.mesh_pool, q, True)[0])
        return bool(hit)

    def collides_batch(self, qs: np.ndarray) -> np.ndarray:
        """Collision flags (N,), True where a configuration of ``qs`` (N, dof) collides, in parallel over
        the broad-phase pools, in chunks of ``CHUNK`` (each ordered by the ones before it): while
        witnesses settle many of the recent configurations (:meth:`witnesses_settle`), witnesses,
        then the hulls of the others; else hulls, then witnesses on the hull contacts while they
        settle enough of them (``WITNESS_ON_CONTACTS_ABOVE``); then the meshes of the configurations
        whose hulls collide and whose witnesses did not."""
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        if not self.exact:
            return self._collides(self.pool, qs)
        if len(qs) <= CHUNK:
            return self._collides_exact(qs)
        return np.concatenate([self._collides_exact(qs[i:i + CHUNK]) for i in range(0, len(qs), CHUNK)])

    def _collides_exact(self, qs: np.ndarray) -> np.ndarray:
        """Exact flags (N,) of ``qs`` by witnesses, hulls and meshes (see :meth:`collides_batch`)."""
        if not len(qs):
            return np.zeros(0, dtype=bool)
        if self.witnesses_settle() > WITNESS_FIRST_ABOVE:
            hit = self._collides(self.witness_pool, qs)  # proven collisions
            rest = np.flatnonzero(~hit)
            unsure = rest[self._collides(self.pool, qs[rest])]  # hulls collide, no witness triangle does
            proven = np.count_nonzero(hit)
            hull_hits = proven + len(unsure)  # a colliding witness has a colliding hull
            if hull_hits:
                self._proof_share += RECENT * (proven / hull_hits - self._proof_share)
            hit[unsure] = self._collides(self.mesh_pool, qs[unsure])
        else:
            hit = self._collides(self.pool, qs)
            unsure = np.flatnonzero(hit)
            hull_hits = len(unsure)
            if hull_hits and self._proof_share > WITNESS_ON_CONTACTS_ABOVE:
                proven = self._collides(self.witness_pool, qs[unsure])
                self._proof_share += RECENT * (proven.mean() - self._proof_share)
                unsure = unsure[~proven]
            else:
                self._proof_share += RECENT * RECENT * (1.0 - self._proof_share)  # unasked: back toward trying
            if len(unsure):
                hit[unsure] = self._collides(self.mesh_pool, qs[unsure])
        self._batches += 1  # the first batches are averaged, then the latest weighs RECENT
        self._hull_share += max(RECENT, 1.0 / self._batches) * (hull_hits / len(qs) - self._hull_share)
        return hit

    def witnesses_settle(self) -> float:
        """The estimated share of configurations that witnesses would settle, from the recent
        batches: the share whose hulls collided times the share of those whose witnesses did (which
        drifts back to 1 while witnesses are not asked, so that a run of colliding batches tries them)."""
        return self._hull_share * self._proof_share

    def _collides(self, pool, qs: np.ndarray, stop_at_first: bool = False) -> np.ndarray:
        """Flags (N,) of ``qs`` (N, dof) by ``pool``; with ``stop_at_first`` the check stops at the
        first collision found, and the configurations it did not reach are flagged False."""
        if not len(qs):
            return np.zeros(0, dtype=bool)
        threads = self._threads if len(qs) >= PARALLEL_MIN_BATCH else 1
        return pin.computeCollisionsInParallel(threads, pool, np.asfortranarray(qs.T), True, stop_at_first)

    def within_limits(self, qs: np.ndarray) -> np.ndarray:
        qs = np.atleast_2d(qs)
        return ((qs >= self._lower) & (qs <= self._upper)).all(axis=1)

    def valid_batch(self, qs: np.ndarray) -> np.ndarray:
        """Flags (N,): inside the joint limits and free of collision."""
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        ok = self.within_limits(qs)
        if ok.all():  # the usual case, without copies
            return ~self.collides_batch(qs)
        if ok.any():
            ok[ok] = ~self.collides_batch(qs[ok])
        return ok

    def is_valid(self, q: np.ndarray) -> bool:
        q = np.asarray(q, dtype=float)
        return bool(((q >= self._lower) & (q <= self._upper)).all()) and not self.in_collision(q)

    # --- motions and paths ----------------------------------------------------------------------
    @staticmethod
    def interpolate(q0: np.ndarray, q1: np.ndarray, resolution_rad: float) -> np.ndarray:
        """Straight joint-space samples from q0 to q1 (both included), no joint moving more than
        ``resolution_rad`` between neighbours: (n, dof)."""
        q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
        n = max(1, int(np.ceil(np.max(np.abs(q1 - q0)) / resolution_rad)))
        return q0 + np.linspace(0.0, 1.0, n + 1)[:, None] * (q1 - q0)

    @classmethod
    def densify(cls, path: np.ndarray, resolution_rad: float) -> np.ndarray:
        """A path (L, dof) with every segment interpolated at ``resolution_rad``: (n, dof)."""
        path = np.atleast_2d(np.asarray(path, float))
        if len(path) == 1:
            return path.copy()
        parts = [cls.interpolate(a, b, resolution_rad)[:-1] for a, b in zip(path[:-1], path[1:])]
        return np.vstack(parts + [path[-1:]])

    def motion_valid(self, q0: np.ndarray, q1: np.ndarray, resolution_rad: float) -> bool:
        """Whether the straight motion q0 -> q1 is inside the limits and collision-free at ``resolution_rad``.

        Spread first: the samples are checked in batches of growing size (:data:`FIRST_BATCH`, then
        ``BATCH_GROWTH`` times more each), in :func:`spread_order`, and the check stops at the first
        batch with an invalid sample. A colliding motion usually fails in the first few samples
        checked; a free one costs a few batched calls. The answer is the same as checking all."""
        qs = self.interpolate(q0, q1, resolution_rad)
        return all(self.all_valid(qs[batch]) for batch in spread_batches(len(qs)))

    def all_valid(self, qs: np.ndarray) -> bool:
        """Whether every configuration of ``qs`` (N, dof) is valid: ``valid_batch(qs).all()``, with
        less work where some collide (Pinocchio's stop at the first collision in the batch).

        Hulls alone stop at the first collision. An exact checker, while the witnesses have recently
        proven most first contacts (``WITNESS_ON_CONTACTS_ABOVE``), does too and asks the witnesses
        of that first contact: a colliding motion then costs its hulls up to the contact and one
        witness check. Otherwise (a motion near an obstacle, inside its hulls) all hull contacts go
        to the meshes, which stop at the first collision."""
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        if not self.within_limits(qs).all():
            return False
        if not self.exact:
            return not self._collides(self.pool, qs, stop_at_first=True).any()
        if self._proof_share <= WITNESS_ON_CONTACTS_ABOVE:
            self._proof_share += RECENT * RECENT * (1.0 - self._proof_share)  # unasked: back toward trying
            contacts = qs[self._collides(self.pool, qs)]
        else:
            hit = self._collides(self.pool, qs, stop_at_first=True)
            if not hit.any():
                return True
            first = int(np.argmax(hit))
            proven = bool(self._collides(self.witness_pool, qs[first:first + 1])[0])
            self._proof_share += RECENT * (proven - self._proof_share)
            if proven:
                return False
            # one thread checked every configuration before ``first``; several may have skipped some
            later = qs[first + 1:] if len(qs) < PARALLEL_MIN_BATCH or self._threads == 1 else np.delete(qs, first, 0)
            contacts = np.vstack([qs[first:first + 1], later[self._collides(self.pool, later)]])
        return not self._collides(self.mesh_pool, contacts, stop_at_first=True).any()

    def path_valid(self, path: np.ndarray, resolution_rad: float) -> bool:
        """Whether every segment of ``path`` (L, dof) is valid at ``resolution_rad``."""
        return self.first_invalid(path, resolution_rad) is None

    def first_invalid(self, path: np.ndarray, resolution_rad: float) -> int | None:
        """Index of the first segment of ``path`` (L, dof) with an invalid sample, or None if all are valid.

        A path to validate is usually valid: one :meth:`all_valid` call proves that (a few large
        passes); only an invalid path is then checked in full (``valid_batch``) to find the segment."""
        path = np.atleast_2d(np.asarray(path, float))
        samples, seg_of = [], []
        for i in range(max(1, len(path) - 1)):
            pts = self.interpolate(path[i], path[min(i + 1, len(path) - 1)], resolution_rad)
            samples.append(pts)
            seg_of.append(np.full(len(pts), i))
        samples = np.vstack(samples)
        if self.all_valid(samples):
            return None
        ok = self.valid_batch(samples)
        bad = np.flatnonzero(~ok)
        return int(np.concatenate(seg_of)[bad[0]]) if len(bad) else None

    # --- distances ------------------------------------------------------------------------------
    def distances(self, q: np.ndarray) -> np.ndarray:
        """Signed distance (m) of every collision pair at ``q`` (negative: penetration), (num_pairs,):
        between the real meshes for an exact checker, else between the hulls (never more than the
        meshes' distance)."""
        geom, gdata = (self.mesh_geom, self.mesh_gdata) if self.exact else (self.geom, self.gdata)
        pin.computeDistances(self.robot.model, self.data, geom, gdata, np.asarray(q, dtype=float))
        return np.array([r.min_distance for r in gdata.distanceResults])

    def clearance(self, q: np.ndarray, among: str | None = None) -> tuple[float, tuple[str, str] | None]:
        """The smallest distance (m) over all pairs at ``q`` (or over the pairs whose second geometry's
        name starts with ``among``, e.g. "human") and the pair it belongs to.

        Arm capsules include the safety margin, so this is the room left before the margin is entered.
        """
        keep = np.array([among is None or b.startswith(among) for _, b in self.pair_names], dtype=bool)
        return self._closest(q, keep)

    def clearances(self, q: np.ndarray) -> Clearances:
        """The smallest distance (m) at ``q`` to the world (obstacles, the arm with its margin) and,
        apart, to the robot itself, each with its pair; inf and None where there are no such pairs."""
        world, self_ = self._closest(q, self.world_pairs), self._closest(q, ~self.world_pairs)
        return Clearances(world[0], world[1], self_[0], self_[1])

    def _closest(self, q: np.ndarray, mask: np.ndarray) -> tuple[float, tuple[str, str] | None]:
        """The smallest distance (m) over the pairs in ``mask`` and its pair (inf, None if none).

        Exact checkers branch and bound: a hull is never farther than its mesh, so the meshes are
        measured in the order of their hulls' distances until the next hull is farther than the
        closest mesh found (a handful of mesh distances instead of one per pair)."""
        candidates = np.flatnonzero(mask)
        if not len(candidates):
            return float("inf"), None
        pin.computeDistances(self.robot.model, self.data, self.geom, self.gdata, np.asarray(q, dtype=float))
        hull = np.array([self.gdata.distanceResults[int(i)].min_distance for i in candidates])
        if not self.exact:
            i = candidates[int(np.argmin(hull))]
            return float(hull.min()), self.pair_names[i]
        pin.updateGeometryPlacements(self.robot.model, self.data, self.mesh_geom, self.mesh_gdata)
        best, best_pair = float("inf"), None
        for k in np.argsort(hull, kind="stable"):
            if hull[k] >= best:
                break
            d = pin.computeDistance(self.mesh_geom, self.mesh_gdata, int(candidates[k])).min_distance
            if d < best:
                best, best_pair = float(d), self.pair_names[candidates[k]]
        return best, best_pair
