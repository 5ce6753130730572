"""The robot: a Pinocchio kinematic model with its collision geometry.

The UR5 comes from example-robot-data; any other arm from a URDF (with an optional SRDF). Each
link has two collision geometries: the convex hull of its mesh (Coal/Qhull), the fast test, and
the mesh itself (a Coal BVH), the exact one. A hull contains its mesh, so a hull that is free of
contact proves the mesh is too; the checker confirms with the meshes only where hulls collide.
"""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from hrcplan.errors import InputError
from hrcplan.workspace import MAX_JOINT_LIMIT, Pose, RobotSpec


def se3(pose: Pose) -> pin.SE3:
    """A workspace pose (xyz m, rpy rad) as a Pinocchio SE3."""
    return pin.SE3(pin.rpy.rpyToMatrix(*pose.rpy), np.asarray(pose.xyz, dtype=float))


@dataclass
class Robot:
    """A fixed-base arm: ``model`` (kinematics), ``collision_model`` (link hulls), ``mesh_model`` (the
    same objects with their real meshes; None when no link has a mesh), ``srdf`` (or None), ``base``
    its mounting placement in the world."""

    name: str
    model: pin.Model
    collision_model: pin.GeometryModel
    ee_frame: str
    srdf: Path | None = None
    base: pin.SE3 = pin.SE3.Identity()
    mesh_model: pin.GeometryModel | None = None

    def __post_init__(self) -> None:
        self.data = self.model.createData()
        self.ee_frame_id = self.model.getFrameId(self.ee_frame)

    @property
    def dof(self) -> int:
        return self.model.nq

    @property
    def lower(self) -> np.ndarray:
        """Lower joint limits, rad, (dof,)."""
        return self.model.lowerPositionLimit.copy()

    @property
    def upper(self) -> np.ndarray:
        """Upper joint limits, rad, (dof,)."""
        return self.model.upperPositionLimit.copy()

    def ee_position(self, q: np.ndarray) -> np.ndarray:
        """End-effector position (m, world frame) at configuration ``q`` (rad): (3,)."""
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self.data.oMf[self.ee_frame_id].translation.copy()

    def ee_positions(self, qs: np.ndarray) -> np.ndarray:
        """End-effector positions (N, 3) for configurations ``qs`` (N, dof)."""
        return np.array([self.ee_position(q) for q in np.atleast_2d(qs)])

    def height_above_base(self, points: np.ndarray) -> np.ndarray:
        """Heights (m) of world ``points`` (..., 3) above the base's mounting plane."""
        return (np.asarray(points) - self.base.translation) @ self.base.rotation[:, 2]

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """World positions (m) of the moving joints' origins at ``q``: (dof, 3)."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return np.array([self.data.oMi[j].translation for j in range(1, self.model.njoints)])


def _ur5() -> tuple[pin.Model, pin.GeometryModel, Path, str]:
    import example_robot_data

    r = example_robot_data.load("ur5")
    srdf = Path(r.urdf).parents[1] / "srdf" / "ur5.srdf"
    return r.model, r.collision_model, srdf, "tool0"


@contextmanager
def _quiet_stderr():
    """Silence what C++ parsers (urdfdom, tinyxml) print on file descriptor 2: their problem is
    reported as the one-line InputError instead."""
    sys.stderr.flush()
    saved = os.dup(2)
    with open(os.devnull, "wb") as null:
        os.dup2(null.fileno(), 2)
    try:
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _from_urdf(urdf: Path, srdf: Path | None, package_dirs: tuple[Path, ...]
               ) -> tuple[pin.Model, pin.GeometryModel, Path | None, str]:
    try:
        with _quiet_stderr():
            model = pin.buildModelFromUrdf(str(urdf))
            geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION,
                                        package_dirs=[str(d) for d in package_dirs])
    except (RuntimeError, ValueError) as exc:
        raise InputError(f"cannot load URDF: {str(exc).splitlines()[0] if str(exc) else exc}", urdf) from None
    return model, geom, srdf, model.frames[len(model.frames) - 1].name


def _to_convex_hulls(geom: pin.GeometryModel) -> pin.GeometryModel | None:
    """Replace every mesh of ``geom`` by its convex hull; return a copy with the meshes (or None if
    there were none)."""
    meshes = geom.clone()
    found = False
    for go in geom.geometryObjects:
        g = go.geometry
        if isinstance(g, coal.BVHModelBase):
            g.buildConvexHull(True, "Qt")
            go.geometry = g.convex
            found = True
    return meshes if found else None


def _place_base(model: pin.Model, geoms: list[pin.GeometryModel], base: pin.SE3) -> None:
    """Move the whole arm to ``base`` by re-placing everything attached to the universe."""
    for j in range(1, model.njoints):
        if model.parents[j] == 0:
            model.jointPlacements[j] = base * model.jointPlacements[j]
    for f in model.frames:
        if f.parentJoint == 0 and f.name != "universe":
            f.placement = base * f.placement
    for geom in geoms:
        for go in geom.geometryObjects:
            if go.parentJoint == 0:
                go.placement = base * go.placement


@lru_cache(maxsize=8)
def _load_source(urdf: Path | None, srdf: Path | None, package_dirs: tuple[Path, ...]
                 ) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel | None, Path | None, str]:
    """Model, hull geometry and mesh geometry of a robot source (the UR5 when ``urdf`` is None),
    loaded once per process since building hulls is slow."""
    if urdf is None:
        model, geom, srdf, ee = _ur5()
    else:
        model, geom, srdf, ee = _from_urdf(urdf, srdf, package_dirs)
    meshes = _to_convex_hulls(geom)
    return model, geom, meshes, srdf, ee


def _check_model(model: pin.Model, geom: pin.GeometryModel, srdf: Path | None, spec: RobotSpec,
                 workspace_file: Path | None) -> None:
    """A robot the planners can move: at least one joint, each revolute or prismatic with finite limits
    within +-MAX_JOINT_LIMIT, and an SRDF (if any) that Pinocchio can read."""
    key = "robot.urdf" if spec.urdf is not None else "robot.model"
    if model.nq == 0:
        raise InputError("the robot has no movable joints", workspace_file, key)
    if model.nq != model.nv:
        raise InputError("only revolute and prismatic joints with limits are supported (a continuous or "
                         "floating joint has none)", workspace_file, key)
    lo, hi = model.lowerPositionLimit, model.upperPositionLimit
    bad = ~(np.isfinite(lo) & np.isfinite(hi) & (np.abs(lo) <= MAX_JOINT_LIMIT) & (np.abs(hi) <= MAX_JOINT_LIMIT)
            & (lo < hi))
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise InputError(f"joint {model.names[i + 1]!r} has limits [{lo[i]:g}, {hi[i]:g}]; they must be finite, "
                         f"ordered and within +-{MAX_JOINT_LIMIT:g}", workspace_file, key)
    if srdf is not None:
        try:
            with _quiet_stderr():
                pin.removeCollisionPairs(model, geom.clone(), str(srdf))
        except (RuntimeError, ValueError) as exc:
            raise InputError(f"cannot read SRDF {srdf}: {str(exc).splitlines()[0] if str(exc) else exc}",
                             workspace_file, "robot.srdf") from None


def load_robot(spec: RobotSpec | None = None, workspace_file: Path | None = None) -> Robot:
    """Build the robot of a workspace's ``robot`` section (the UR5 by default)."""
    spec = spec or RobotSpec()
    try:
        model, geom, meshes, srdf, ee = _load_source(spec.urdf, spec.srdf, tuple(spec.package_dirs))
    except InputError as exc:
        raise exc.within(workspace_file, "robot.urdf") from None
    model, geom = model.copy(), geom.clone()
    meshes = meshes.clone() if meshes is not None else None
    ee = spec.ee_frame or ee
    if not model.existFrame(ee):
        raise InputError(f"frame {ee!r} not in the robot model", workspace_file, "robot.ee_frame")
    base = se3(spec.base)
    _place_base(model, [geom] + ([meshes] if meshes is not None else []), base)
    _check_model(model, geom, srdf, spec, workspace_file)
    if spec.joint_limits is not None:
        lim = spec.joint_limits
        if len(lim.lower) != model.nq:
            raise InputError(f"expected {model.nq} joint limits, got {len(lim.lower)}", workspace_file,
                             "robot.joint_limits")
        for key, values in (("lower", lim.lower), ("upper", lim.upper)):
            for i, v in enumerate(values):
                if not model.lowerPositionLimit[i] - 1e-9 <= v <= model.upperPositionLimit[i] + 1e-9:
                    raise InputError(f"{v:g} is outside the model's limits [{model.lowerPositionLimit[i]:g}, "
                                     f"{model.upperPositionLimit[i]:g}]", workspace_file,
                                     f"robot.joint_limits.{key}[{i}]")
        model.lowerPositionLimit = np.asarray(lim.lower, dtype=float)
        model.upperPositionLimit = np.asarray(lim.upper, dtype=float)
    return Robot(name=spec.source if spec.urdf is None else Path(spec.source).stem,
                 model=model, collision_model=geom, ee_frame=ee, srdf=srdf, base=base, mesh_model=meshes)
