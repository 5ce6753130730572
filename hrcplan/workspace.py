"""Workspace files: YAML validated by pydantic v2 into a :class:`Workspace`.

Units are metres, radians and seconds throughout. Relative paths in a file (URDF, captured
motion) are resolved against the folder of the YAML file. Every problem with a file is raised
as :class:`~hrcplan.errors.InputError` naming the file, the dotted key, its line and the problem.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator, model_validator

from hrcplan.errors import InputError

Vec3 = tuple[float, float, float]
PositiveLength = Annotated[float, Field(gt=0.0, description="metres, > 0")]
NonNegativeLength = Annotated[float, Field(ge=0.0, description="metres, >= 0")]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class Pose(_Strict):
    """A rigid placement in the world frame: translation (m) and roll-pitch-yaw (rad, XYZ fixed axes)."""

    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: Vec3 = (0.0, 0.0, 0.0)


class JointLimits(_Strict):
    lower: list[float] = Field(description="lower joint limits, rad")
    upper: list[float] = Field(description="upper joint limits, rad")

    @model_validator(mode="after")
    def _ordered(self) -> "JointLimits":
        if len(self.lower) != len(self.upper):
            raise ValueError("lower and upper must have the same length")
        if any(lo >= hi for lo, hi in zip(self.lower, self.upper)):
            raise ValueError("every lower limit must be below its upper limit")
        return self


class RobotSpec(_Strict):
    """The robot: an example-robot-data model by name, or a URDF file (with an optional SRDF); and
    its planning group: the joints planned for (the rest, e.g. a gripper's, are locked)."""

    model: Literal["ur5", "ur5_gripper", "ur5_limited", "ur10", "ur10_limited", "panda", "xarm7"] | None = Field(
        None, description="example-robot-data model name (fixed-base arms with one value per joint)")
    urdf: Path | None = Field(None, description="URDF file; relative to the workspace file")
    srdf: Path | None = Field(None, description="SRDF whose disable_collisions prune self-collision pairs")
    package_dirs: list[Path] = Field(default_factory=list, description="folders that package:// URIs resolve in")
    ee_frame: str | None = Field(None, description="end-effector frame (default: the SRDF's end effector, "
                                                   "else tool0, else the last frame)")
    group: str | None = Field(None, description="SRDF planning group (default: the SRDF end effector's group, "
                                                "else every joint)")
    joints: list[str] | None = Field(None, min_length=1, description="the planned joints, instead of a group")
    locked: dict[str, float] = Field(default_factory=dict, description="values (rad or m) of joints outside "
                                     "the group (default: the SRDF's reference configuration, else 0)")
    base: Pose = Pose()
    joint_limits: JointLimits | None = None

    @model_validator(mode="after")
    def _one_source(self) -> "RobotSpec":
        if self.model is not None and self.urdf is not None:
            raise ValueError("give either model or urdf, not both")
        if self.group is not None and self.joints is not None:
            raise ValueError("give either group or joints, not both")
        return self

    @property
    def source(self) -> str:
        return str(self.urdf) if self.urdf is not None else (self.model or "ur5")


class Obstacle(_Strict):
    """A static obstacle. ``size``: box [x, y, z] full extents; sphere [radius];
    capsule and cylinder [radius, length] (length along the local z axis)."""

    name: str = Field(min_length=1)
    type: Literal["box", "sphere", "capsule", "cylinder"]
    size: list[PositiveLength]
    pose: Pose = Pose()

    @model_validator(mode="after")
    def _size_fits_type(self) -> "Obstacle":
        want = {"box": 3, "sphere": 1, "capsule": 2, "cylinder": 2}[self.type]
        if len(self.size) != want:
            raise ValueError(f"a {self.type} takes {want} size value(s), got {len(self.size)}")
        return self


class MotionSource(_Strict):
    """Where the person's observed arm motion comes from: a synthetic motion or a captured file."""

    synthetic: Literal["A", "B"] | None = Field(None, description="synthetic disassembly motion A or B")
    file: Path | None = Field(None, description="captured motion (.csv/.txt/.npy, T x 9 or with columns)")
    rate_hz: float | None = Field(None, gt=0, description="sampling rate of the file, Hz")
    columns: list[int] | None = Field(None, description="9 column indices: shoulder, elbow, wrist xyz")
    seed: int = Field(0, ge=0, description="trial seed for the synthetic generator")
    at_s: float = Field(2.0, ge=2.0, description="time (s) where the observation ends: the current pose")

    @model_validator(mode="after")
    def _one_source(self) -> "MotionSource":
        if (self.synthetic is None) == (self.file is None):
            raise ValueError("give exactly one of synthetic or file")
        if self.columns is not None and len(self.columns) != 9:
            raise ValueError("columns must list 9 indices (shoulder, elbow, wrist xyz)")
        return self


class HumanSpec(_Strict):
    """The person across the workstation: arm geometry and the observed motion."""

    shoulder: Vec3 = Field(description="shoulder position in the world frame, m")
    upper_arm_length: PositiveLength = 0.30
    forearm_length: PositiveLength = 0.27
    upper_arm_radius: PositiveLength = 0.05
    forearm_radius: PositiveLength = 0.04
    safety_margin: NonNegativeLength = Field(0.05, description="added to both arm radii for collision checks, m")
    motion: MotionSource


class Task(_Strict):
    start: list[float] = Field(description="start joint configuration, rad")
    goal: list[float] = Field(description="goal joint configuration, rad")


class PlanningSettings(_Strict):
    time_limit_s: float = Field(5.0, gt=0, description="planner time limit, s")
    seed: int = Field(0, ge=0)
    resolution_rad: float = Field(0.02, gt=0, description="joint-space step for motion checks, rad")


class Workspace(_Strict):
    """A validated workspace file."""

    name: str = "workspace"
    description: str = ""
    robot: RobotSpec = RobotSpec()
    obstacles: list[Obstacle] = Field(default_factory=list)
    human: HumanSpec | None = None
    task: Task
    planning: PlanningSettings = PlanningSettings()
    path: Path | None = Field(None, exclude=True, description="the file this workspace was read from")
    _lines: dict = PrivateAttr(default_factory=dict)  # key path -> line in the file, for error messages

    @field_validator("obstacles")
    @classmethod
    def _unique_names(cls, obstacles: list[Obstacle]) -> list[Obstacle]:
        names = [o.name for o in obstacles]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ValueError(f"obstacle names must be unique, repeated: {sorted(dup)}")
        return obstacles


def json_schema() -> dict:
    """The JSON Schema of a workspace file."""
    schema = Workspace.model_json_schema()
    schema["properties"].pop("path", None)
    return schema


def _key_lines(node: yaml.Node, prefix: tuple = (), out: dict | None = None) -> dict[tuple, int]:
    """Map each key path in a composed YAML document to its 1-based line."""
    out = {} if out is None else out
    out.setdefault(prefix, node.start_mark.line + 1)
    if isinstance(node, yaml.MappingNode):
        for k, v in node.value:
            path = prefix + (k.value,)
            out[path] = k.start_mark.line + 1
            _key_lines(v, path, out)
    elif isinstance(node, yaml.SequenceNode):
        for i, v in enumerate(node.value):
            _key_lines(v, prefix + (i,), out)
    return out


def _line_of(lines: dict[tuple, int], loc: tuple) -> int | None:
    for n in range(len(loc), -1, -1):
        if loc[:n] in lines:
            return lines[loc[:n]]
    return None


def dotted(loc: tuple) -> str:
    return ".".join(f"[{p}]" if isinstance(p, int) else str(p) for p in loc).replace(".[", "[")


def _resolve(ws: Workspace, folder: Path) -> Workspace:
    """Resolve the file's relative paths against its folder and check that they exist."""
    robot, human = ws.robot, ws.human
    updates: dict = {}
    if robot.urdf is not None:
        urdf = robot.urdf if robot.urdf.is_absolute() else folder / robot.urdf
        if not urdf.is_file():
            raise InputError(f"URDF file not found: {urdf}", ws.path, "robot.urdf")
        srdf = None
        if robot.srdf is not None:
            srdf = robot.srdf if robot.srdf.is_absolute() else folder / robot.srdf
            if not srdf.is_file():
                raise InputError(f"SRDF file not found: {srdf}", ws.path, "robot.srdf")
        dirs = [d if d.is_absolute() else folder / d for d in robot.package_dirs]
        updates["robot"] = robot.model_copy(update={"urdf": urdf, "srdf": srdf, "package_dirs": dirs})
    if human is not None and human.motion.file is not None:
        f = human.motion.file if human.motion.file.is_absolute() else folder / human.motion.file
        if not f.is_file():
            raise InputError(f"motion file not found: {f}", ws.path, "human.motion.file")
        updates["human"] = human.model_copy(update={"motion": human.motion.model_copy(update={"file": f})})
    return ws.model_copy(update=updates) if updates else ws


def parse(text: str, path: str | Path = "<workspace>") -> Workspace:
    """Parse and validate workspace YAML text; ``path`` names the file in errors and anchors relative paths."""
    path = Path(path)
    try:
        node = yaml.compose(text)
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise InputError(f"malformed YAML: {problem}", path, line=mark.line + 1 if mark else None) from None
    if not isinstance(data, dict):
        raise InputError("a workspace file must be a YAML mapping", path, line=1)
    lines = _key_lines(node) if node is not None else {}
    try:
        ws = Workspace.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and "[" in p))  # drop union tags
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        raise InputError(msg, path, dotted(loc) or None, _line_of(lines, loc)) from None
    ws = ws.model_copy(update={"path": path})
    ws = _resolve(ws, path.parent)
    ws._lines = lines
    return ws


def load(path: str | Path) -> Workspace:
    """Read and validate a workspace file."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError("file not found", path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read: {exc}", path) from None
    return parse(text, path)


def key_error(ws: Workspace, loc: tuple, problem: str) -> InputError:
    """An :class:`InputError` for a problem found after parsing, at key path ``loc`` of ``ws``'s file."""
    return InputError(problem, ws.path, dotted(loc), _line_of(ws._lines, loc))


def check_joint_vector(ws: Workspace, loc: tuple, q: list[float], lower, upper) -> None:
    """Raise if ``q`` does not have one finite value per joint inside [lower, upper] (rad)."""
    if len(q) != len(lower):
        raise key_error(ws, loc, f"expected {len(lower)} joint values, got {len(q)}")
    for i, (v, lo, hi) in enumerate(zip(q, lower, upper)):
        if not math.isfinite(v):
            raise key_error(ws, loc + (i,), "joint value must be finite")
        if not lo - 1e-9 <= v <= hi + 1e-9:
            raise key_error(ws, loc + (i,), f"joint value {v:g} rad outside the limits [{lo:g}, {hi:g}]")
