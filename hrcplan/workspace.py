"""Workspace files: YAML validated by pydantic v2 into a :class:`Workspace`.

Units are metres, radians and seconds throughout. Relative paths in a file (URDF, captured
motion) are resolved against the folder of the YAML file. Every problem with a file is raised
as :class:`~hrcplan.errors.InputError` naming the file, the dotted key, its line and the problem.
"""

from __future__ import annotations

import math
import re
import sys
from pathlib import Path
from typing import Annotated, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationError, field_validator, model_validator

from hrcplan.errors import InputError

# --- stated limits of a workspace file (README: "Limits of workspace files") -------------------------
MAX_FILE_BYTES = 256_000  # the YAML file itself (200 obstacles take about 20 kB)
MAX_AUX_FILE_BYTES = 64_000_000  # a URDF, SRDF or captured motion file it names
MAX_DEPTH = 20  # nesting of mappings and lists
MAX_ALIASES = 50  # YAML aliases (*name) in one file
MAX_NODES = 50_000  # values in the document with every alias expanded
MAX_INT_DIGITS = 20  # longer decimal integers are read as floats
MAX_OBSTACLES = 200
MAX_JOINTS = 32
MAX_NAME_CHARS = 64
MAX_TEXT_CHARS = 2_000
MAX_PATH_CHARS = 1_024
MAX_POSITION_M = 100.0  # |x|, |y|, |z| of any placement
MAX_SIZE_M = 100.0  # an obstacle's extent or radius
MAX_ANGLE_RAD = 2 * math.pi  # |roll|, |pitch|, |yaw|
MAX_JOINT_LIMIT = 4 * math.pi  # |joint limit|, rad (or m for a prismatic joint)
MAX_SEED = 2**32 - 1
MAX_TIME_LIMIT_S = 3_600.0
MAX_SAMPLES = 100  # Monte Carlo samples K of a prediction
MIN_RESOLUTION_RAD = 1e-3  # finer makes every motion check thousands of samples long
MAX_RESOLUTION_RAD = 0.1  # coarser and a planner's straight motions skip over thin obstacles
MIN_RATE_HZ, MAX_RATE_HZ = 1.0, 10_000.0  # a captured motion's sampling rate
MAX_AT_S = 3_600.0
MIN_ARM_LENGTH_M, MAX_ARM_LENGTH_M = 0.1, 1.0  # upper arm and forearm
NAME_PATTERN = r"^[A-Za-z0-9_][A-Za-z0-9_.\-]*$"  # names go into messages, JSON keys and file names

Real = Annotated[float, Field(strict=True)]  # a number; YAML's true/false are not numbers
Position = Annotated[float, Field(strict=True, ge=-MAX_POSITION_M, le=MAX_POSITION_M, description="m")]
Angle = Annotated[float, Field(strict=True, ge=-MAX_ANGLE_RAD, le=MAX_ANGLE_RAD, description="rad")]
JointValue = Annotated[float, Field(strict=True, ge=-MAX_JOINT_LIMIT, le=MAX_JOINT_LIMIT, description="rad")]
Seed = Annotated[int, Field(strict=True, ge=0, le=MAX_SEED)]
Name = Annotated[str, Field(min_length=1, max_length=MAX_NAME_CHARS, pattern=NAME_PATTERN)]
ModelName = Annotated[str, Field(min_length=1, max_length=2 * MAX_NAME_CHARS, pattern=r"^[^\x00-\x1f\x7f]*$")]  # URDF/SRDF
Text = Annotated[str, Field(max_length=MAX_TEXT_CHARS, pattern=r"^[^\x00-\x1f\x7f]*$")]  # one line, printable
FilePath = Annotated[Path, Field(description="a file; relative to the workspace file")]
Vec3 = tuple[Position, Position, Position]
PositiveLength = Annotated[float, Field(strict=True, gt=0.0, le=MAX_SIZE_M, description="metres, > 0")]
JointVector = Annotated[list[JointValue], Field(min_length=1, max_length=MAX_JOINTS)]


def _check_path(p: Path | None) -> Path | None:
    """A path must be short and free of NUL characters (the OS refuses them with a traceback)."""
    if p is not None and (len(str(p)) > MAX_PATH_CHARS or "\x00" in str(p)):
        raise ValueError(f"a file path must be at most {MAX_PATH_CHARS} characters, without NUL")
    return p


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)


class Pose(_Strict):
    """A rigid placement in the world frame: translation (m) and roll-pitch-yaw (rad, XYZ fixed axes)."""

    xyz: Vec3 = (0.0, 0.0, 0.0)
    rpy: tuple[Angle, Angle, Angle] = (0.0, 0.0, 0.0)


class JointLimits(_Strict):
    lower: JointVector = Field(description="lower joint limits, rad; within the robot model's")
    upper: JointVector = Field(description="upper joint limits, rad; within the robot model's")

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
    urdf: FilePath | None = Field(None, description="URDF file; relative to the workspace file")
    srdf: FilePath | None = Field(None, description="SRDF whose disable_collisions prune self-collision pairs")
    package_dirs: list[FilePath] = Field(default_factory=list, max_length=16,
                                         description="folders that package:// URIs resolve in")
    ee_frame: ModelName | None = Field(None, description="end-effector frame (default: the SRDF's end effector, "
                                                         "else tool0, else the last frame)")
    group: ModelName | None = Field(None, description="SRDF planning group (default: the SRDF end effector's "
                                                      "group, else every joint)")
    joints: list[ModelName] | None = Field(None, min_length=1, max_length=MAX_JOINTS,
                                           description="the planned joints, instead of a group")
    locked: dict[ModelName, JointValue] = Field(default_factory=dict, max_length=MAX_JOINTS * 4,
                                                description="values (rad or m) of joints outside the group "
                                                            "(default: the SRDF's reference configuration, else 0)")
    base: Pose = Pose()
    joint_limits: JointLimits | None = None

    _paths = field_validator("urdf", "srdf")(_check_path)

    @field_validator("package_dirs")
    @classmethod
    def _dirs(cls, dirs: list[Path]) -> list[Path]:
        return [_check_path(d) for d in dirs]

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

    name: Name
    type: Literal["box", "sphere", "capsule", "cylinder"]
    size: list[PositiveLength] = Field(max_length=3)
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
    file: FilePath | None = Field(None, description="captured motion (.csv/.txt/.npy, T x 9 or with columns)")
    rate_hz: Real | None = Field(None, ge=MIN_RATE_HZ, le=MAX_RATE_HZ, description="sampling rate of the file, Hz")
    columns: list[Annotated[int, Field(strict=True, ge=0, le=10_000)]] | None = Field(
        None, max_length=9, description="9 column indices: shoulder, elbow, wrist xyz")
    seed: Seed = Field(0, description="trial seed for the synthetic generator")
    at_s: Real = Field(2.0, ge=2.0, le=MAX_AT_S, description="time (s) where the observation ends: the current pose")

    _path = field_validator("file")(_check_path)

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
    upper_arm_length: Real = Field(0.30, ge=MIN_ARM_LENGTH_M, le=MAX_ARM_LENGTH_M, description="m")
    forearm_length: Real = Field(0.27, ge=MIN_ARM_LENGTH_M, le=MAX_ARM_LENGTH_M, description="m")
    upper_arm_radius: Real = Field(0.05, gt=0.0, le=0.3, description="m")
    forearm_radius: Real = Field(0.04, gt=0.0, le=0.3, description="m")
    safety_margin: Real = Field(0.05, ge=0.0, le=1.0, description="added to both arm radii for collision checks, m")
    motion: MotionSource


class Task(_Strict):
    start: JointVector = Field(description="start joint configuration, rad")
    goal: JointVector = Field(description="goal joint configuration, rad")


class PlanningSettings(_Strict):
    time_limit_s: Real = Field(5.0, gt=0, le=MAX_TIME_LIMIT_S, description="planner time limit, s")
    seed: Seed = 0
    resolution_rad: Real = Field(0.02, ge=MIN_RESOLUTION_RAD, le=MAX_RESOLUTION_RAD,
                                 description="largest joint step (rad) between the samples a planner checks "
                                             "along a motion; the core re-checks finer, see planning.py")


class Workspace(_Strict):
    """A validated workspace file."""

    name: Name = "workspace"
    description: Text = ""
    robot: RobotSpec = RobotSpec()
    obstacles: list[Obstacle] = Field(default_factory=list, max_length=MAX_OBSTACLES)
    human: HumanSpec | None = None
    task: Task
    planning: PlanningSettings = PlanningSettings()
    path: Path | None = Field(None, exclude=True, description="the file this workspace was read from")
    _lines: dict = PrivateAttr(default_factory=dict)  # key path -> line in the file, for error messages

    @field_validator("obstacles")
    @classmethod
    def _unique_names(cls, obstacles: list[Obstacle]) -> list[Obstacle]:
        names = [o.name for o in obstacles]
        dup = {n for n in names if names.count(n) > 1}  # quadratic, on at most MAX_OBSTACLES
        if dup:
            raise ValueError(f"obstacle names must be unique, repeated: {sorted(dup)}")
        return obstacles


def json_schema() -> dict:
    """The JSON Schema of a workspace file."""
    schema = Workspace.model_json_schema()
    schema["properties"].pop("path", None)
    return schema


class _OverBudget(yaml.composer.ComposerError):
    """A well-formed YAML file beyond one of the loader's budgets."""


class _BoundedLoader(yaml.SafeLoader):
    """PyYAML's safe loader within budgets: nesting depth, alias count, no alias to an anchor still
    open (a cycle), integers of at most MAX_INT_DIGITS digits, no duplicate keys."""

    def __init__(self, stream):
        super().__init__(stream)
        self._depth, self._aliases, self._open = 0, 0, set()

    def compose_node(self, parent, index):
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            self._aliases += 1
            if self._aliases > MAX_ALIASES:
                raise _OverBudget(None, None, f"more than {MAX_ALIASES} aliases", event.start_mark)
            if event.anchor in self._open:
                raise _OverBudget(None, None, f"alias *{event.anchor} refers to the value that "
                                                  "holds it (a cycle)", event.start_mark)
            return super().compose_node(parent, index)
        self._depth += 1
        if self._depth > MAX_DEPTH:
            raise _OverBudget(None, None, f"nested deeper than {MAX_DEPTH} levels", event.start_mark)
        anchor = getattr(event, "anchor", None)
        if anchor:
            self._open.add(anchor)
        try:
            return super().compose_node(parent, index)
        finally:
            self._depth -= 1
            self._open.discard(anchor)

    def construct_yaml_int(self, node):
        """An integer of more than MAX_INT_DIGITS digits becomes a float (inf if it overflows), which
        the model then refuses at its key: Python would take seconds (or refuse) to convert it."""
        digits = node.value.lstrip("+-").replace("_", "")
        if len(digits) > MAX_INT_DIGITS and digits.isdigit():
            return float(node.value.replace("_", ""))
        return super().construct_yaml_int(node)

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key, _ in node.value:
            if key.tag == "tag:yaml.org,2002:merge" or not isinstance(key, yaml.ScalarNode):
                continue
            if key.value in seen:
                raise _OverBudget(None, None, f"duplicate key {key.value!r}", key.start_mark)
            seen.add(key.value)
        return super().construct_mapping(node, deep)


_BoundedLoader.add_constructor("tag:yaml.org,2002:int", _BoundedLoader.construct_yaml_int)
# YAML 1.2 floats: 1e6 and 1.0e6 are numbers (YAML 1.1, PyYAML's default, reads them as text).
_BoundedLoader.add_implicit_resolver("tag:yaml.org,2002:float",
                                     re.compile(r"^[-+]?(?:[0-9][0-9_]*(?:\.[0-9_]*)?|\.[0-9][0-9_]*)[eE][-+]?[0-9]+$"),
                                     list("-+0123456789."))


def _expanded_size(node: yaml.Node, memo: dict[int, int]) -> int:
    """Number of values in ``node`` with every alias expanded (shared nodes counted each time)."""
    if id(node) not in memo:
        if isinstance(node, yaml.MappingNode):
            children = [n for kv in node.value for n in kv]
        elif isinstance(node, yaml.SequenceNode):
            children = node.value
        else:
            children = []
        memo[id(node)] = 1 + sum(_expanded_size(c, memo) for c in children)
    return memo[id(node)]


def _key_lines(node: yaml.Node, prefix: tuple = (), out: dict | None = None) -> dict[tuple, int]:
    """Map each key path in a composed YAML document to its 1-based line (the document's expanded
    size is bounded before this walks it)."""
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


def _compose_bounded(text: str, path: Path) -> tuple[object, dict[tuple, int]]:
    """The YAML ``text`` as Python data and the line of each key path; InputError beyond the budgets."""
    try:
        loader = _BoundedLoader(text)
        try:
            node = loader.get_single_node()
            if node is not None and _expanded_size(node, {}) > MAX_NODES:
                raise InputError(f"more than {MAX_NODES} values once aliases are expanded", path, line=1)
            data = loader.construct_document(node) if node is not None else None
        finally:
            loader.dispose()
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        problem = problem if isinstance(exc, _OverBudget) else f"malformed YAML: {problem}"
        raise InputError(problem, path, line=mark.line + 1 if mark else None) from None
    except RecursionError:  # the budgets above should make this unreachable; keep the promise anyway
        raise InputError(f"nested deeper than {MAX_DEPTH} levels", path) from None
    return data, (_key_lines(node) if node is not None else {})


def _line_of(lines: dict[tuple, int], loc: tuple) -> int | None:
    for n in range(len(loc), -1, -1):
        if loc[:n] in lines:
            return lines[loc[:n]]
    return None


def dotted(loc: tuple) -> str:
    return ".".join(f"[{p}]" if isinstance(p, int) else str(p) for p in loc).replace(".[", "[")


def _aux_file(ws: Workspace, folder: Path, p: Path, loc: tuple, what: str) -> Path:
    """A file ``ws`` names at ``loc``, resolved against ``folder``: it must be a regular file of at most
    MAX_AUX_FILE_BYTES."""
    p = p if p.is_absolute() else folder / p
    if not p.is_file():
        raise key_error(ws, loc, f"{what} not found: {p}")
    if p.stat().st_size > MAX_AUX_FILE_BYTES:
        raise key_error(ws, loc, f"{what} {p} is larger than {MAX_AUX_FILE_BYTES} bytes")
    return p


def _resolve(ws: Workspace, folder: Path) -> Workspace:
    """Resolve the file's relative paths against its folder and check that they exist."""
    robot, human = ws.robot, ws.human
    updates: dict = {}
    if robot.urdf is not None:
        urdf = _aux_file(ws, folder, robot.urdf, ("robot", "urdf"), "URDF file")
        srdf = None if robot.srdf is None else _aux_file(ws, folder, robot.srdf, ("robot", "srdf"), "SRDF file")
        dirs = [d if d.is_absolute() else folder / d for d in robot.package_dirs]
        updates["robot"] = robot.model_copy(update={"urdf": urdf, "srdf": srdf, "package_dirs": dirs})
    if human is not None and human.motion.file is not None:
        f = _aux_file(ws, folder, human.motion.file, ("human", "motion", "file"), "motion file")
        updates["human"] = human.model_copy(update={"motion": human.motion.model_copy(update={"file": f})})
    if not updates:
        return ws
    resolved = ws.model_copy(update=updates)
    resolved._lines = ws._lines
    return resolved


def parse(text: str, path: str | Path = "<workspace>") -> Workspace:
    """Parse and validate workspace YAML text; ``path`` names the file in errors and anchors relative paths."""
    path = Path(path)
    if len(text) > MAX_FILE_BYTES:
        raise InputError(f"larger than {MAX_FILE_BYTES} bytes", path)
    data, lines = _compose_bounded(text, path)
    if not isinstance(data, dict):
        raise InputError("a workspace file must be a YAML mapping", path, line=1)
    try:
        ws = Workspace.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = tuple(p for p in err["loc"] if not (isinstance(p, str) and "[" in p))  # drop union tags
        msg = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        elif err["type"] == "string_pattern_mismatch":
            msg = "use letters, digits and _ . - only (starting with a letter, digit or _)" \
                if "A-Za-z" in str(err.get("ctx", {}).get("pattern", "")) else "must be one printable line"
        raise InputError(msg, path, dotted(loc) or None, _line_of(lines, loc)) from None
    ws = ws.model_copy(update={"path": path})
    ws._lines = lines
    return _resolve(ws, path.parent if str(path) != STDIN_NAME else Path.cwd())


STDIN = "-"
STDIN_NAME = "<stdin>"


def read_bounded(path: str | Path, limit: int = MAX_FILE_BYTES) -> bytes:
    """The bytes of ``path`` (``-``: standard input), at most ``limit``: an InputError for a larger file,
    a folder or a file that cannot be read, after reading no more than ``limit`` + 1 bytes."""
    if str(path) == STDIN:
        data = sys.stdin.buffer.read(limit + 1)
        name = STDIN_NAME
    else:
        name = path
        try:
            if Path(path).is_dir():
                raise InputError("is a folder, not a file", path)
            with open(path, "rb") as f:
                data = f.read(limit + 1)
        except FileNotFoundError:
            raise InputError("file not found", path) from None
        except (OSError, ValueError) as exc:  # ValueError: a NUL in the name
            raise InputError(f"cannot read: {getattr(exc, 'strerror', None) or exc}", path) from None
    if len(data) > limit:
        raise InputError(f"larger than {limit} bytes", name)
    return data




def read_text(path: str | Path) -> tuple[str, str | Path]:
    """The text of a workspace file (``-``: standard input, at most MAX_FILE_BYTES) and the name its
    errors give it (``<stdin>`` for standard input)."""
    data = read_bounded(path)
    name = STDIN_NAME if str(path) == STDIN else path
    try:
        return data.decode("utf-8"), name
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {exc.start})", name) from None


def load(path: str | Path) -> Workspace:
    """Read and validate a workspace file (``-``: YAML on standard input, relative paths against the
    current folder); at most MAX_FILE_BYTES are read."""
    return parse(*read_text(path))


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
