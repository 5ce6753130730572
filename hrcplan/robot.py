"""The robot: a Pinocchio kinematic model with its collision geometry.

The UR5 comes from example-robot-data; any other arm from a URDF (with an optional SRDF). Each
link has two collision geometries: the convex hull of its mesh (Coal/Qhull), the fast test, and
the mesh itself (a Coal BVH), the exact one. A hull contains its mesh, so a hull that is free of
contact proves the mesh is too; the checker confirms with the meshes only where hulls collide.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import coal
import numpy as np
import pinocchio as pin

from hrcplan.errors import InputError
from hrcplan.workspace import Pose, RobotSpec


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


def _example_robot(name: str) -> tuple[pin.Model, pin.GeometryModel, Path | None]:
    """Model, collision geometry and SRDF (None if it ships none) of an example-robot-data robot.

    Built from the loader's files directly: its own constructor also loads the visual meshes,
    which take most of a second and which a planner never needs."""
    from example_robot_data.robots_loader import ROBOTS
    from example_robot_data.utils import getModelPath

    loader = ROBOTS[name]
    relative = Path(loader.path) / loader.urdf_subpath / loader.urdf_filename
    root = Path(loader.model_path or getModelPath(str(relative)))
    model, geom = _from_urdf(root / relative, (root.parent.parent,))
    srdf = root / loader.path / loader.srdf_subpath / loader.srdf_filename if loader.srdf_filename else None
    return model, geom, srdf if srdf is not None and srdf.is_file() else None


def _from_urdf(urdf: Path, package_dirs: tuple[Path, ...]) -> tuple[pin.Model, pin.GeometryModel]:
    # package://NAME/... resolves in the given folders, then in the folder holding the URDF's package
    # (the usual NAME/urdf/robot.urdf layout)
    dirs = [str(d) for d in package_dirs] + [str(p) for p in urdf.resolve().parents[1:3]]
    try:
        model = pin.buildModelFromUrdf(str(urdf))
        geom = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION, package_dirs=dirs)
    except (RuntimeError, ValueError) as exc:
        raise InputError(f"cannot load URDF: {str(exc).splitlines()[0]}", urdf, "robot.urdf") from None
    return model, geom


# --- the planning group -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Srdf:
    """What hrcplan reads of an SRDF besides its disabled collision pairs: the ``groups`` (XML
    elements by name), the end effector's ``ee_group`` and ``ee_link`` (None if it names none)."""

    groups: dict
    ee_group: str | None
    ee_link: str | None

    @classmethod
    def read(cls, path: Path | None) -> "Srdf":
        if path is None:
            return cls({}, None, None)
        import xml.etree.ElementTree as ET

        try:
            root = ET.parse(path).getroot()
        except (ET.ParseError, OSError) as exc:
            raise InputError(f"cannot read SRDF: {exc}", path, "robot.srdf") from None
        ee = root.find("end_effector")
        return cls({g.get("name"): g for g in root.findall("group")}, None if ee is None else ee.get("group"),
                   None if ee is None else ee.get("parent_link"))

    def joints(self, model: pin.Model, group: str) -> list[str]:
        """The model's joints in ``group`` (its joints, chains and subgroups), in model order."""
        found: set[str] = set()
        for el in self.groups[group]:
            if el.tag == "joint":
                found.add(el.get("name"))
            elif el.tag == "group" and el.get("name") in self.groups and el.get("name") != group:
                found.update(self.joints(model, el.get("name")))
            elif el.tag == "chain":
                tip, base = el.get("tip_link"), el.get("base_link")
                j = model.frames[model.getFrameId(tip)].parentJoint if model.existFrame(tip) else 0
                stop = model.frames[model.getFrameId(base)].parentJoint if model.existFrame(base) else 0
                while j not in (0, stop):
                    found.add(model.names[j])
                    j = model.parents[j]
        return [n for n in model.names[1:] if n in found]


def _reference(model: pin.Model, srdf: Path | None) -> np.ndarray:
    """The SRDF's first reference configuration (clipped to the limits), else 0 clipped to the limits."""
    q = pin.neutral(model)
    if srdf is not None:
        try:
            pin.loadReferenceConfigurations(model, str(srdf), False)
        except (RuntimeError, ValueError):
            pass  # an SRDF without usable group states: the neutral configuration
        if len(model.referenceConfigurations):
            q = np.asarray(next(iter(model.referenceConfigurations)).data(), dtype=float)
    return np.clip(q, model.lowerPositionLimit, model.upperPositionLimit)


def _reduce(model: pin.Model, geoms: list[pin.GeometryModel], srdf: Path | None, spec: RobotSpec,
            file: Path | None) -> tuple[pin.Model, list[pin.GeometryModel]]:
    """Lock every joint outside the planning group at its ``locked`` value (default: the reference)."""
    info = Srdf.read(srdf)
    if spec.joints is not None:
        planned = list(spec.joints)
        for name in planned:
            if name not in model.names[1:]:
                raise InputError(f"no joint {name!r}; joints: {', '.join(model.names[1:])}", file, "robot.joints")
    else:
        group = spec.group or (info.ee_group if info.ee_group in info.groups else None)
        if spec.group is not None and spec.group not in info.groups:
            raise InputError(f"no group {spec.group!r} in the SRDF; groups: {', '.join(info.groups) or 'none'}",
                             file, "robot.group")
        planned = info.joints(model, group) if group is not None else list(model.names[1:])
    lock = [n for n in model.names[1:] if n not in planned]
    q = _reference(model, srdf)
    for name, value in spec.locked.items():
        if name not in lock:
            raise InputError(f"joint {name!r} is not a locked joint; locked: {', '.join(lock) or 'none'}",
                             file, f"robot.locked.{name}")
        j = model.getJointId(name)
        i = model.joints[j].idx_q
        lo, hi = model.lowerPositionLimit[i], model.upperPositionLimit[i]
        if not lo - 1e-9 <= value <= hi + 1e-9:
            raise InputError(f"value {value:g} outside the joint's limits [{lo:g}, {hi:g}]", file,
                             f"robot.locked.{name}")
        q[i] = value
    if any(model.joints[model.getJointId(n)].nq != 1 for n in planned):
        raise InputError("every planned joint must take one value (no continuous or free joints)", file,
                         "robot.joints")
    if not lock:
        return model, geoms
    reduced, reduced_geoms = pin.buildReducedModel(model, geoms, [model.getJointId(n) for n in lock], q)
    return reduced, list(reduced_geoms)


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
def _load_source(name: str | None, urdf: Path | None, srdf: Path | None, package_dirs: tuple[Path, ...]
                 ) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel | None, Path | None]:
    """Model, hull geometry, mesh geometry and SRDF of an example-robot-data robot ``name`` or a
    ``urdf``, loaded once per process since building hulls is slow."""
    if urdf is None:
        model, geom, srdf = _example_robot(name)
    else:
        model, geom = _from_urdf(urdf, package_dirs)
    meshes = _to_convex_hulls(geom)
    return model, geom, meshes, srdf


def _default_ee(model: pin.Model, srdf: Path | None) -> str:
    """The SRDF's end-effector link, else ``tool0``, else the model's last frame."""
    for name in (Srdf.read(srdf).ee_link, "tool0"):
        if name is not None and model.existFrame(name):
            return name
    return model.frames[len(model.frames) - 1].name


def load_robot(spec: RobotSpec | None = None, workspace_file: Path | None = None) -> Robot:
    """Build the robot of a workspace's ``robot`` section (the UR5 by default): its planning group's
    joints move, the others are locked."""
    spec = spec or RobotSpec()
    name = spec.model or "ur5"
    model, geom, meshes, srdf = _load_source(None if spec.urdf else name, spec.urdf, spec.srdf,
                                             tuple(spec.package_dirs))
    geoms = [geom.clone()] + ([meshes.clone()] if meshes is not None else [])
    model, geoms = _reduce(model.copy(), geoms, srdf, spec, workspace_file)
    geom, meshes = geoms[0], (geoms[1] if len(geoms) > 1 else None)
    ee = spec.ee_frame or _default_ee(model, srdf)
    if not model.existFrame(ee):
        raise InputError(f"frame {ee!r} not in the robot model", workspace_file, "robot.ee_frame")
    base = se3(spec.base)
    _place_base(model, geoms, base)
    if spec.joint_limits is not None:
        lim = spec.joint_limits
        if len(lim.lower) != model.nq:
            raise InputError(f"expected {model.nq} joint limits, got {len(lim.lower)}", workspace_file,
                             "robot.joint_limits")
        model.lowerPositionLimit = np.asarray(lim.lower, dtype=float)
        model.upperPositionLimit = np.asarray(lim.upper, dtype=float)
    return Robot(name=name if spec.urdf is None else Path(spec.source).stem,
                 model=model, collision_model=geom, ee_frame=ee, srdf=srdf, base=base, mesh_model=meshes)
