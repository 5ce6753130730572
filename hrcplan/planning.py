"""The seam between the core and the planners: problem, result, plugin registry, validation, metrics.

A planner is anything with ``name``, ``description`` and ``plan(problem) -> PlanResult``. Planners
are found only through the entry-point group ``hrcplan.planners``: each entry point loads a
factory (or class) that, called with no arguments, returns a planner. The core never imports a
plugin by name.

Whatever a planner says, :func:`validate_result` re-checks its path with the shared checker at a
finer resolution than the planner used; :func:`solve` runs a planner, validates its path and
measures it. Path length, as in the paper, is the distance the end effector travels (m) along the
densely interpolated path; the joint-space length (rad) is what OMPL's path-length objective
minimises.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache
from importlib.metadata import EntryPoint, entry_points
from typing import Any, Protocol, runtime_checkable

import numpy as np

from hrcplan import settings
from hrcplan.collision import CollisionChecker, HumanArm
from hrcplan.errors import InputError
from hrcplan.robot import Robot
from hrcplan.workspace import Obstacle

ENTRY_POINT_GROUP = "hrcplan.planners"
DEFAULT_PLANNER = settings.DEFAULT_PLANNER  # a setting naming an entry point (HRCPLAN_PLANNER)
ENDPOINT_TOL_RAD = 1e-6  # a path's first and last waypoints must match start and goal this closely
VALIDATION_REFINEMENT = 2  # the core checks paths at resolution / this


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

    def motion_valid(self, q0: np.ndarray, q1: np.ndarray, resolution_rad: float) -> bool:
        """The straight joint-space motion q0 -> q1, checked coarse to fine."""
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
        if not self.time_limit_s > 0:
            raise InputError(f"time limit must be > 0 s, got {self.time_limit_s:g}", key="time_limit_s")
        if not self.resolution_rad > 0:
            raise InputError(f"resolution must be > 0 rad, got {self.resolution_rad:g}", key="resolution_rad")
        if self.cost_threshold_m is not None and not self.cost_threshold_m > 0:
            raise InputError(f"cost threshold must be > 0 m, got {self.cost_threshold_m:g}",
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

    def load(self) -> Planner:
        """Import the entry point and call it; an InputError (one line) if that fails or gives no planner."""
        try:
            planner = self.entry_point.load()()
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


def get_planner(name: str) -> Planner:
    """The planner registered as ``name``; an InputError listing the known names if there is none."""
    known = discover()
    if name not in known:
        hint = " (the default; set HRCPLAN_PLANNER or give --planner)" if name == DEFAULT_PLANNER else ""
        raise InputError(f"unknown planner {name!r}{hint}; known: {', '.join(known) or 'none'}", key="--planner")
    return known[name].load()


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


def validation_resolution(problem: PlanningProblem) -> float:
    return problem.resolution_rad / VALIDATION_REFINEMENT


def validate_result(problem: PlanningProblem, result: PlanResult) -> Validation:
    """Re-check ``result.path``: shape, endpoints at start and goal, every motion within the joint
    limits and collision-free at half the problem's resolution."""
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
