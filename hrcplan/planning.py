"""The seam between the core and the planners: problem, result, plugin registry, validation, metrics.

A planner is anything with ``name``, ``description`` and ``plan(problem) -> PlanResult``. Planners
are found only through the entry-point group ``hrcplan.planners``: each entry point loads a
factory (or class) that, called with no arguments, returns a planner. The core never imports a
plugin by name.

Whatever a planner says, :func:`validate_result` re-checks its path with the shared checker at a
resolution derived from the robot, whatever the workspace file asks: between two configurations
the core checks, no point of any link moves more than :func:`validation_sweep_m` (1 cm, and at most
half the person's safety margin), and never coarser than half the planner's resolution.
:func:`solve` runs a planner, validates its path and measures it. Path length, as in the paper, is the distance the end effector travels (m) along the
densely interpolated path; the joint-space length (rad) is what OMPL's path-length objective
minimises.
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from functools import lru_cache
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from hrcplan import settings
from hrcplan.collision import CollisionChecker, HumanArm
from hrcplan.errors import InputError
from hrcplan.robot import Robot
from hrcplan.workspace import MAX_RESOLUTION_RAD, MAX_SEED, MAX_TIME_LIMIT_S, Obstacle

ENTRY_POINT_GROUP = "hrcplan.planners"
DEFAULT_PLANNER = settings.DEFAULT_PLANNER  # a setting naming an entry point (HRCPLAN_PLANNER)
ENDPOINT_TOL_RAD = 1e-6  # a path's first and last waypoints must match start and goal this closely
VALIDATION_REFINEMENT = 2  # the core checks paths at least this much finer than the planner's resolution
MAX_SWEEP_M = 0.01  # no point of the robot moves farther (m) between two configurations the core checks
MARGIN_SWEEP_FRACTION = 0.5  # ... nor farther than this fraction of the person's safety margin


@dataclass(frozen=True)
class SceneView:
    """What a planner may know of the world, read-only: the ``robot``, the static ``obstacles``
    (world frame) and the person's ``arm`` (None without a person): step 0 is the arm now, steps
    1..M (if any) the predicted poses of K samples, ``arm.times_s`` seconds ahead."""

    robot: Robot
    obstacles: tuple[Obstacle, ...]
    arm: HumanArm | None


class Validity:
    """What a planner may ask of the world: is a configuration, a batch, a straight motion or a path
    inside the joint limits and free of collision (with obstacles, itself and the person's arm).

    It wraps the core's shared checker; a planner never needs the checker itself. Motions are
    checked at ``resolution_rad``: no joint moves more than that between checked samples.
    """

    def __init__(self, checker: CollisionChecker):
        self._checker = checker

    def is_valid(self, q: np.ndarray) -> bool:
        """One configuration (dof,) rad."""
        return self._checker.is_valid(q)

    def valid_batch(self, qs: np.ndarray) -> np.ndarray:
        """Flags (N,), True where the configuration (row of ``qs`` (N, dof) rad) is valid."""
        return self._checker.valid_batch(qs)

    def all_valid(self, qs: np.ndarray) -> bool:
        """Whether every row of ``qs`` (N, dof) rad is valid: ``valid_batch(qs).all()``, with less work
        where some are not (a motion check's batch). A subclass that redefines ``valid_batch`` only
        gets exactly that."""
        if type(self).valid_batch is not Validity.valid_batch:
            return bool(self.valid_batch(qs).all())
        return self._checker.all_valid(qs)

    def motion_valid(self, q0: np.ndarray, q1: np.ndarray, resolution_rad: float) -> bool:
        """The straight joint-space motion q0 -> q1, checked spread first (bisection order), in batches."""
        return self._checker.motion_valid(q0, q1, resolution_rad)

    def first_invalid(self, path: np.ndarray, resolution_rad: float) -> int | None:
        """Index of the first invalid segment of ``path`` (L, dof), or None if every one is valid."""
        return self._checker.first_invalid(path, resolution_rad)


class PlanningProblem:
    """One query: move the robot from ``start`` to ``goal`` (rad, (dof,)) through the world ``checker``
    describes.

    A planner sees the world only through :attr:`scene` (read-only robot, obstacles, arm) and
    :attr:`validity` (state, batch, motion and path checks); the checker stays the core's, which
    re-validates every path with it (:func:`validate_result`).

    ``cost_threshold_m`` is an end-effector path length (m): an anytime planner may stop as soon as
    its path's EE length (along the path interpolated at ``resolution_rad``) is at most this, else
    it plans until ``time_limit_s``. ``resolution_rad`` is the largest joint step between checked
    samples of a motion.
    """

    def __init__(self, checker: CollisionChecker, start: np.ndarray, goal: np.ndarray, time_limit_s: float = 5.0,
                 seed: int = 0, cost_threshold_m: float | None = None, resolution_rad: float = 0.02):
        self._checker = checker
        self.scene = SceneView(checker.robot, tuple(checker.obstacles), checker.human)
        self.validity = Validity(checker)
        self.start = np.asarray(start, dtype=float)
        self.goal = np.asarray(goal, dtype=float)
        self.time_limit_s, self.seed = time_limit_s, seed
        self.cost_threshold_m, self.resolution_rad = cost_threshold_m, resolution_rad
        if not 0 < self.time_limit_s <= MAX_TIME_LIMIT_S:
            raise InputError(f"time limit must be in (0, {MAX_TIME_LIMIT_S:g}] s, got {self.time_limit_s:g}",
                             key="time_limit_s")
        if not (isinstance(self.seed, (int, np.integer)) and 0 <= self.seed <= MAX_SEED):
            raise InputError(f"seed must be an integer in [0, {MAX_SEED}], got {self.seed}", key="seed")
        if not 0 < self.resolution_rad <= MAX_RESOLUTION_RAD:
            raise InputError(f"resolution must be in (0, {MAX_RESOLUTION_RAD:g}] rad, got {self.resolution_rad:g}",
                             key="resolution_rad")
        if self.cost_threshold_m is not None and not 0 < self.cost_threshold_m < float("inf"):
            raise InputError(f"cost threshold must be a finite length > 0 m, got {self.cost_threshold_m:g}",
                             key="cost_threshold_m")

    @property
    def robot(self) -> Robot:
        return self.scene.robot

    def replace(self, **changes: Any) -> "PlanningProblem":
        """The same world with other query settings (``start``, ``goal``, ``time_limit_s``, ``seed``,
        ``cost_threshold_m``, ``resolution_rad``): e.g. a sub-problem a planner hands to another."""
        fields = {"start": self.start, "goal": self.goal, "time_limit_s": self.time_limit_s, "seed": self.seed,
                  "cost_threshold_m": self.cost_threshold_m, "resolution_rad": self.resolution_rad}
        unknown = set(changes) - set(fields)
        if unknown:
            raise TypeError(f"PlanningProblem.replace: unknown fields {sorted(unknown)}")
        return PlanningProblem(self._checker, **{**fields, **changes})


@dataclass
class PlanResult:
    """A planner's answer: ``path`` (L, dof) rad from start to goal ((0, dof) if none), its own verdict
    ``success``, wall time ``planning_time_s`` and free-form ``stats`` (JSON-able)."""

    path: np.ndarray
    success: bool
    planning_time_s: float
    stats: dict[str, Any] = field(default_factory=dict)


@runtime_checkable
class Planner(Protocol):
    name: str
    description: str

    def plan(self, problem: PlanningProblem) -> PlanResult: ...


# --- registry ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class PlannerInfo:
    """A discovered planner: entry-point ``name``, the ``distribution`` (and ``version``) that registers it."""

    name: str
    distribution: str | None
    version: str | None
    entry_point: EntryPoint

    @property
    def takes_weights(self) -> bool:
        """Whether the entry point's factory takes ``weights`` (a folder or checkpoint of trained weights)."""
        try:
            return "weights" in inspect.signature(self.entry_point.load()).parameters
        except Exception:  # a plugin that does not import takes nothing
            return False

    def load(self, weights: str | Path | None = None) -> Planner:
        """Import the entry point and call it (with ``weights=`` if given); an InputError (one line) if
        that fails, gives no planner, or the planner takes no weights."""
        if weights is not None and not self.takes_weights:
            raise InputError(f"planner {self.name!r} takes no weights", key="--planner-weights")
        try:
            factory = self.entry_point.load()
            planner = factory() if weights is None else factory(weights=weights)
        except Exception as exc:
            raise InputError(f"cannot load planner {self.name!r} ({self.entry_point.value}): {exc}",
                             key=f"{ENTRY_POINT_GROUP}:{self.name}") from None
        if not isinstance(planner, Planner):
            raise InputError(f"entry point {self.entry_point.value!r} did not give a planner",
                             key=f"{ENTRY_POINT_GROUP}:{self.name}")
        return planner


def discover() -> dict[str, PlannerInfo]:
    """Every planner registered in the ``hrcplan.planners`` entry-point group, by name (sorted); where two
    distributions register one name, the first on the path wins. Scanned once per process (a scan
    of the installed distributions takes tens of milliseconds)."""
    return dict(_discover())


@lru_cache(maxsize=1)
def _discover() -> dict[str, PlannerInfo]:
    found = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        dist = ep.dist
        found.setdefault(ep.name, PlannerInfo(ep.name, dist.name if dist else None,
                                              dist.version if dist else None, ep))
    return dict(sorted(found.items()))


def get_planner(name: str, weights: str | Path | None = None) -> Planner:
    """The planner registered as ``name`` (made with trained ``weights``, a folder or checkpoint, if
    given); an InputError listing the known names if there is none."""
    known = discover()
    if name not in known:
        hint = " (the default; set HRCPLAN_PLANNER or give --planner)" if name == DEFAULT_PLANNER else ""
        raise InputError(f"unknown planner {name!r}{hint}; known: {', '.join(known) or 'none'}", key="--planner")
    return known[name].load(weights)


def check_weights(weights: str | Path | None, planners: list[str] | tuple[str, ...]) -> None:
    """Raise an InputError unless ``weights`` (if given) exist, one of ``planners`` takes weights and
    each that does loads with them (before a run, so that bad weights are one error, not failed runs)."""
    if weights is None:
        return
    if not Path(weights).exists():
        raise InputError("weights not found", weights, "--planner-weights")
    known = discover()
    if not any(known[p].takes_weights for p in planners if p in known):
        problem = (f"planner {planners[0]!r} takes no weights" if len(planners) == 1
                   else f"none of the planners {', '.join(planners)} takes weights")
        raise InputError(problem, weights, "--planner-weights")
    for p in planners:
        if p in known and known[p].takes_weights:
            known[p].load(weights)


def describe() -> list[dict[str, Any]]:
    """name, distribution, version and one-line description of every discovered planner (for one that
    does not load, the reason)."""
    rows = []
    for name, info in discover().items():
        try:
            text = (info.load().description or "").strip().splitlines()
        except InputError as exc:
            text = [f"not loadable: {exc.problem}"]
        rows.append({"name": name, "distribution": info.distribution, "version": info.version,
                     "description": text[0] if text else ""})
    return rows


# --- metrics ----------------------------------------------------------------------------------------
def joint_path_length(path: np.ndarray) -> float:
    """Sum of the Euclidean joint-space lengths (rad) of the segments of ``path`` (L, dof)."""
    path = np.atleast_2d(np.asarray(path, float))
    return float(np.linalg.norm(np.diff(path, axis=0), axis=1).sum()) if len(path) > 1 else 0.0


def ee_path_length(robot: Robot, path: np.ndarray, resolution_rad: float) -> float:
    """Distance (m) the end effector travels along ``path`` (L, dof) interpolated at ``resolution_rad``."""
    path = np.atleast_2d(np.asarray(path, float))
    if len(path) < 2:
        return 0.0
    ee = robot.ee_positions(CollisionChecker.densify(path, resolution_rad))
    return float(np.linalg.norm(np.diff(ee, axis=0), axis=1).sum())


# --- validation -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Validation:
    """The core's verdict on a path: ``valid``, and if not, why (and the first bad segment, if any)."""

    valid: bool
    reason: str | None = None
    segment: int | None = None


def sweep_per_rad(robot: Robot) -> float:
    """An upper bound (m/rad) on how far any point of the robot's collision geometry moves when every
    joint moves by at most 1 rad (1 m for a prismatic joint), from any configuration.

    A revolute joint turning by dq moves a point at distance r from its origin by at most r |dq|; r
    is bounded by the joint offsets along the chain down to the point's link plus the point's
    distance from that link's joint (its geometry's bounding sphere). The bounds add over joints.
    """
    model, geom = robot.model, robot.collision_model
    reach = np.zeros(model.njoints)  # farthest geometry point from each joint's origin, m
    for go in geom.geometryObjects:
        g = go.geometry
        g.computeLocalAABB()
        centre = go.placement.act(np.asarray(g.aabb_center, float))
        extent = float(np.linalg.norm(centre)) + float(g.aabb_radius)
        j = go.parentJoint
        while j > 0:
            reach[j] = max(reach[j], extent)
            extent += float(np.linalg.norm(model.jointPlacements[j].translation))
            if model.joints[j].shortname().startswith("JointModelP"):  # a prismatic joint's travel
                i = model.joints[j].idx_q
                extent += float(np.max(np.abs([model.lowerPositionLimit[i], model.upperPositionLimit[i]])))
            j = model.parents[j]
    total = 0.0
    for j in range(1, model.njoints):
        prismatic = model.joints[j].shortname().startswith("JointModelP")
        total += model.joints[j].nq * (1.0 if prismatic else reach[j])
    return max(total, 1e-9)


def validation_sweep_m(problem: PlanningProblem) -> float:
    """The most (m) any point of the robot may move between two configurations the core checks:
    :data:`MAX_SWEEP_M`, and with the person's arm at most MARGIN_SWEEP_FRACTION of its safety margin
    (a margin of 0 leaves MAX_SWEEP_M)."""
    arm = problem.scene.arm
    if arm is not None and arm.margin > 0:
        return min(MAX_SWEEP_M, MARGIN_SWEEP_FRACTION * arm.margin)
    return MAX_SWEEP_M


def validation_resolution(problem: PlanningProblem) -> float:
    """The joint step (rad) at which the core re-checks a path: fine enough that no point of the robot
    moves more than :func:`validation_sweep_m` between checked samples, and at least
    VALIDATION_REFINEMENT times finer than the planner's own resolution."""
    derived = validation_sweep_m(problem) / sweep_per_rad(problem.robot)
    return min(problem.resolution_rad / VALIDATION_REFINEMENT, derived)


def validate_result(problem: PlanningProblem, result: PlanResult) -> Validation:
    """Re-check ``result.path``: shape, endpoints at start and goal, every motion within the joint
    limits and collision-free at :func:`validation_resolution`."""
    path = np.asarray(result.path, dtype=float)
    dof = problem.robot.dof
    if path.ndim != 2 or path.shape[1] != dof or len(path) == 0:
        return Validation(False, f"path must be (L, {dof}), got {path.shape}")
    if not np.all(np.isfinite(path)):
        return Validation(False, "path has non-finite values")
    if np.max(np.abs(path[0] - problem.start)) > ENDPOINT_TOL_RAD:
        return Validation(False, "path does not begin at the start")
    if np.max(np.abs(path[-1] - problem.goal)) > ENDPOINT_TOL_RAD:
        return Validation(False, "path does not end at the goal")
    bad = problem._checker.first_invalid(path, validation_resolution(problem))
    if bad is not None:
        return Validation(False, f"segment {bad} leaves the joint limits or collides", bad)
    return Validation(True)



def sample_clearance(checker: CollisionChecker, problem: PlanningProblem, path: np.ndarray) -> float:
    """Smallest distance (m, margin included) from ``path`` (L, dof), interpolated at the core's
    validation step, to any single predicted sample's arm capsules, not their merged envelope
    (>= 0: the safety margin is kept to every sample)."""
    exact = checker.with_human(checker.human, merge_samples=False)
    dense = exact.densify(path, validation_resolution(problem))
    return min(exact.clearance(q, among="human")[0] for q in dense)

@dataclass
class Outcome:
    """A planner's result after the core's validation: ``success`` only if the planner succeeded and
    the path validated. Lengths are measured on the validated path (NaN without one)."""

    result: PlanResult
    validation: Validation
    ee_path_length_m: float
    joint_path_length_rad: float

    @property
    def success(self) -> bool:
        return bool(self.result.success and self.validation.valid)

    @property
    def waypoints(self) -> int:
        return len(self.result.path)

    def fields(self) -> dict[str, Any]:
        """The measured fields every run report carries (``plan`` documents, ``compare`` rows)."""
        return {"success": self.success, "validated": self.validation.valid,
                "validation_error": self.validation.reason, "planning_time_s": self.result.planning_time_s,
                "ee_path_length_m": self.ee_path_length_m, "joint_path_length_rad": self.joint_path_length_rad,
                "waypoints": self.waypoints, "stats": self.result.stats}


def solve(planner: Planner, problem: PlanningProblem) -> Outcome:
    """Run ``planner`` on ``problem``, validate its path and measure it."""
    result = planner.plan(problem)
    validation = validate_result(problem, result) if result.success else Validation(False, "planner found no path")
    if validation.valid:
        ee = ee_path_length(problem.robot, result.path, validation_resolution(problem))
        joint = joint_path_length(result.path)
    else:
        ee = joint = float("nan")
    return Outcome(result, validation, ee, joint)
