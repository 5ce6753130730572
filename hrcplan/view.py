"""An interactive 3D scene of a workspace and a plan, drawn with meshcat (three.js in the browser).

The scene holds the robot's visual meshes (from its URDF, through Pinocchio), the obstacles, the
person's arm now and the envelope of its predicted samples (one translucent capsule pair per
predicted step), and, given a path, the robot moving along it in real time (the same time
parameterisation as ``plan --trajectory``) with the end effector's trace.

meshcat's Python side lowers every scene command to a msgpack message; a :class:`CommandLog` keeps
them instead of sending them to a server, and :func:`to_html` packs them with meshcat's own viewer
script into one self-contained page (no network, about 4 MB with the UR5's meshes) that replays
them in order. :func:`serve` serves that page on localhost.
"""

from __future__ import annotations

import base64
import http.server
import json
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path

import warnings

import numpy as np
import pinocchio as pin

with warnings.catch_warnings():  # meshcat's server imports pyzmq's deprecated ioloop: not the user's concern
    warnings.simplefilter("ignore", DeprecationWarning)
    import meshcat
    from pinocchio.visualize.meshcat_visualizer import createCapsule

from hrcplan.collision import HumanArm, obstacle_geometry, segment_placement
from hrcplan.robot import Robot, se3
from hrcplan.scene import Scene
from hrcplan.timing import DEFAULT_ACCELERATION_RAD_S2, robot_limits, sample
from hrcplan.workspace import Obstacle, RobotSpec

# 0xRRGGBB; distinct hues so that a screenshot shows which is which
COLOURS = {"robot": 0x3a6fd8, "obstacle": 0xe08a1e, "arm": 0xc0392b, "envelope": 0xe74c3c,
           "trace": 0x1e9e4a, "start": 0x1e9e4a, "goal": 0x8e44ad}
ENVELOPE_OPACITY = 0.15
ENVELOPE_STRIDE = 5  # draw every 5th predicted step's envelope (0.2 s apart at 25 Hz): they overlap anyway
ANIMATION_FPS = 25
MAX_FRAMES = 1500  # at most 60 s of animation at 25 fps: longer paths are sampled more sparsely
MARKER_RADIUS_M = 0.025


class CommandLog:
    """A meshcat window that keeps each command as its msgpack message, in order, instead of
    sending it to a meshcat server (``meshcat.Visualizer(window=CommandLog())``)."""

    def __init__(self) -> None:
        self.messages: list[bytes] = []

    def send(self, command) -> None:
        import umsgpack

        self.messages.append(umsgpack.packb(command.lower()))


@dataclass
class SceneView:
    """A built scene: the meshcat ``log`` of commands and what it shows (``summary``, JSON-able)."""

    log: CommandLog
    title: str
    summary: dict = field(default_factory=dict)


def visual_model(spec: RobotSpec, base: pin.SE3) -> pin.GeometryModel:
    """The robot's visual geometry (meshes from its URDF), with the base link moved to ``base``."""
    if spec.urdf is None:
        import example_robot_data

        geom = example_robot_data.load("ur5").visual_model
    else:
        model = pin.buildModelFromUrdf(str(spec.urdf))
        geom = pin.buildGeomFromUrdf(model, str(spec.urdf), pin.GeometryType.VISUAL,
                                     package_dirs=[str(d) for d in spec.package_dirs])
    for go in geom.geometryObjects:
        if go.parentJoint == 0:
            go.placement = base * go.placement
    return geom


def _phong(colour: int, opacity: float = 1.0):
    import meshcat.geometry as mg

    if opacity < 1.0:  # translucent shapes write no depth, so that they never hide one another
        return mg.MeshPhongMaterial(color=colour, opacity=opacity, transparent=True, depthWrite=False)
    return mg.MeshPhongMaterial(color=colour)


def _geometry(go: pin.GeometryObject):
    """The meshcat geometry of a Pinocchio geometry object (mesh triangles or a primitive)."""
    import coal
    from pinocchio.visualize import meshcat_visualizer as pmv

    if isinstance(go.geometry, coal.ShapeBase):
        return pmv.loadPrimitive(go)
    return pmv.loadMesh(go.geometry)


def link_poses(robot: Robot, visual: pin.GeometryModel, q: np.ndarray) -> list[np.ndarray]:
    """World placement (4, 4) of every visual geometry object at configuration ``q`` (rad)."""
    data, vdata = robot.model.createData(), visual.createData()
    pin.forwardKinematics(robot.model, data, np.asarray(q, float))
    pin.updateGeometryPlacements(robot.model, data, visual, vdata)
    return [vdata.oMg[i].homogeneous for i in range(len(visual.geometryObjects))]


def add_robot(vis, robot: Robot, visual: pin.GeometryModel, q: np.ndarray) -> None:
    """The robot's meshes under ``robot/``, placed at ``q``."""
    for go, pose in zip(visual.geometryObjects, link_poses(robot, visual, q)):
        node = vis["robot"][go.name]
        node.set_object(_geometry(go), _phong(COLOURS["robot"]))
        node.set_transform(pose)


def shade(colour: int, factor: float) -> int:
    """``colour`` (0xRRGGBB) with each channel times ``factor`` in (0, 1]: darker, same hue."""
    return sum(int(((colour >> s) & 255) * factor) << s for s in (16, 8, 0))


def add_obstacles(vis, obstacles: list[Obstacle]) -> None:
    """Each obstacle under ``obstacles/NAME``, in three shades of the obstacle colour so that
    neighbours stand apart."""
    for i, ob in enumerate(obstacles):
        go = pin.GeometryObject(ob.name, 0, pin.SE3.Identity(), obstacle_geometry(ob))
        node = vis["obstacles"][ob.name]
        node.set_object(_geometry(go), _phong(shade(COLOURS["obstacle"], (1.0, 0.8, 0.62)[i % 3])))
        node.set_transform(se3(ob.pose).homogeneous)


def _capsule(node, p0: np.ndarray, p1: np.ndarray, radius: float, colour: int, opacity: float = 1.0) -> None:
    length = float(np.linalg.norm(np.asarray(p1) - np.asarray(p0)))
    node.set_object(createCapsule(length, radius, radial_resolution=16, cap_resolution=6), _phong(colour, opacity))
    node.set_transform(segment_placement(p0, p1).homogeneous)


def add_arm(vis, arm: HumanArm) -> dict:
    """The arm now (step 0, sample 0) as solid capsules of its radii under ``human/now``, and each
    predicted step's envelope (margin and sample spread included, see :meth:`HumanArm.envelope`) as
    translucent capsules under ``human/predicted``."""
    now = arm.joints[0, 0]
    for name, (a, b), radius in (("upper_arm", (0, 1), arm.radii[0]), ("forearm", (1, 2), arm.radii[1])):
        _capsule(vis["human"]["now"][name], now[a], now[b], radius, COLOURS["arm"])
    env = arm.envelope()
    for m in range(1, arm.steps, ENVELOPE_STRIDE):
        pose = env.joints[0, m]
        for k, (a, b) in enumerate(((0, 1), (1, 2))):
            radius = arm.radii[k] + arm.margin + env.extra_radius[m, k]
            _capsule(vis["human"]["predicted"][f"step{m:02d}"][f"bone{k}"], pose[a], pose[b], radius,
                     COLOURS["envelope"], ENVELOPE_OPACITY)
    return {"samples": arm.samples, "predicted_steps": arm.steps - 1,
            "horizon_s": float(arm.times_s[-1]) if arm.steps > 1 else 0.0}


def add_marker(vis, name: str, point: np.ndarray, colour: int) -> None:
    import meshcat.geometry as mg

    vis["markers"][name].set_object(mg.Sphere(MARKER_RADIUS_M), _phong(colour))
    vis["markers"][name].set_transform(pin.SE3(np.eye(3), np.asarray(point, float)).homogeneous)


def add_trace(vis, points: np.ndarray) -> None:
    """The end effector's trace (N, 3) m as a line under ``trace``."""
    import meshcat.geometry as mg

    pts = np.asarray(points, np.float32).T
    vis["trace"].set_object(mg.Line(mg.PointsGeometry(pts), mg.LineBasicMaterial(color=COLOURS["trace"],
                                                                                  linewidth=3)))


def animate_robot(vis, robot: Robot, visual: pin.GeometryModel, path: np.ndarray,
                  acceleration_rad_s2: float) -> dict:
    """Keyframe the robot's links along ``path`` (L, dof) in real time (URDF velocity limits,
    ``acceleration_rad_s2``) at :data:`ANIMATION_FPS` (fewer frames if the motion is long);
    returns the motion's duration and frame count."""
    from meshcat.animation import Animation

    limits = robot_limits(robot, acceleration_rad_s2)
    timed = sample(robot, path, limits, rate_hz=ANIMATION_FPS)
    frames = np.linspace(0, len(timed.times_s) - 1, min(len(timed.times_s), MAX_FRAMES)).round().astype(int)
    fps = ANIMATION_FPS * (len(frames) - 1) / max(len(timed.times_s) - 1, 1)
    anim = Animation(default_framerate=max(fps, 1e-3))
    for f, i in enumerate(frames):
        with anim.at_frame(vis, f) as frame:
            for go, pose in zip(visual.geometryObjects, link_poses(robot, visual, timed.positions[i])):
                frame["robot"][go.name].set_transform(pose)
    vis.set_animation(anim, play=True, repetitions=1000)
    return {"duration_s": timed.duration_s, "frames": int(len(frames))}


REPLAY_STRIDE = 2  # a simulation replays every 2nd 25 Hz cycle: 12.5 frames per second, real time


def envelope_parts(joints: np.ndarray, r0: float, r1: float) -> dict[str, tuple[np.ndarray, list[float]]]:
    """The two capsules (radii ``r0``, ``r1``, m) of an arm pose ``joints`` (3, 3) m as unit shapes, each
    a rigid pose (4, 4) and an xyz scale: a cylinder per bone (three.js cylinders run along y) and a
    sphere at each joint, the elbow's the larger of its bones' radii — the capsules exactly."""
    p0, parts = np.asarray(joints, float), {}
    turn = pin.SE3(pin.utils.rotate("x", np.pi / 2), np.zeros(3))  # y onto the segment's z
    for k, (a, b) in enumerate(((0, 1), (1, 2))):
        length = float(np.linalg.norm(p0[b] - p0[a]))
        radius = (r0, r1)[k]
        parts[f"bone{k}"] = ((segment_placement(p0[a], p0[b]) * turn).homogeneous, [radius, max(length, 1e-6), radius])
    for j, radius in enumerate((r0, max(r0, r1), r1)):
        parts[f"joint{j}"] = (pin.SE3(np.eye(3), np.asarray(p0[j], float)).homogeneous, [radius] * 3)
    return parts


def _scaled(pose: np.ndarray, scale: list[float]) -> np.ndarray:
    return pose @ np.diag([*scale, 1.0])


def animate_simulation(vis, robot: Robot, visual: pin.GeometryModel, replay: dict, case: str,
                       radii: tuple[float, float]) -> dict:
    """Keyframe one case of a simulation's ``replay`` (``hrcplan.simulate/2``): the robot's links at
    its joints per cycle, the true arm (solid capsules of ``radii`` (upper arm, forearm) m under
    ``human/now``) and the arm the case checked against at each kept step ahead (translucent, under
    ``human/predicted``), every :data:`REPLAY_STRIDE` th cycle in real time; the end effector's
    trace. Returns what is shown (case, frames, duration, steps ahead)."""
    import meshcat.geometry as mg
    from meshcat.animation import Animation

    entry, arm = replay["cases"][case], np.asarray(replay["arm_m"], float)
    q = np.asarray(entry["q_rad"], float)
    frames = np.arange(0, len(q), REPLAY_STRIDE)
    fc = entry["forecast"]
    joints = np.asarray(fc["joints_m"], float) if fc else np.zeros((len(q), 0, 3, 3))
    widened = np.asarray(fc["radius_m"], float) if fc else np.zeros((len(q), 0, 2))
    ahead = fc["ahead_s"] if fc else []
    shown = [i for i, a in enumerate(ahead) if a > 0] or list(range(len(ahead)))  # the arm now is drawn solid
    lengths = [float(np.linalg.norm(arm[0, b] - arm[0, a])) for a, b in ((0, 1), (1, 2))]
    for k, name in enumerate(("upper_arm", "forearm")):
        vis["human"]["now"][name].set_object(createCapsule(lengths[k], radii[k], radial_resolution=16, cap_resolution=6),
                                             _phong(COLOURS["arm"]))
    material = _phong(COLOURS["envelope"], ENVELOPE_OPACITY)
    for i in shown:
        for part in ("bone0", "bone1", "joint0", "joint1", "joint2"):
            shape = mg.Cylinder(1.0, 1.0) if part.startswith("bone") else mg.Sphere(1.0)
            vis["human"]["predicted"][f"ahead{i}"][part].set_object(shape, material)
    add_trace(vis, robot.ee_positions(q))
    anim = Animation(default_framerate=1.0 / (replay["dt_s"] * REPLAY_STRIDE))

    def place(node, n: int) -> None:
        j = min(n, len(arm) - 1)
        for k, (a, b) in enumerate(((0, 1), (1, 2))):
            node["human"]["now"][("upper_arm", "forearm")[k]].set_transform(segment_placement(arm[j, a], arm[j, b]).homogeneous)
        for i in shown:
            for part, (pose, scale) in envelope_parts(joints[n, i], *widened[n, i]).items():
                target = node["human"]["predicted"][f"ahead{i}"][part]
                if isinstance(node, AnimationTarget):
                    target.set_transform(pose)
                    target.set_property("scale", "vector3", scale)
                else:
                    target.set_transform(_scaled(pose, scale))
        for go, pose in zip(visual.geometryObjects, link_poses(robot, visual, q[n])):
            node["robot"][go.name].set_transform(pose)

    place(vis, 0)
    for f, n in enumerate(frames):
        with anim.at_frame(vis, f) as frame:
            place(AnimationTarget(frame), int(n))
    vis.set_animation(anim, play=True, repetitions=1000)
    return {"case": case, "frames": int(len(frames)), "duration_s": float(frames[-1] * replay["dt_s"]),
            "completion_s": entry["completion_s"], "ahead_s": [ahead[i] for i in shown]}


class AnimationTarget:
    """An animation frame's node, told apart from a scene node (a frame's transforms carry no scale:
    scale is a property track of its own)."""

    def __init__(self, frame):
        self.frame = frame

    def __getitem__(self, name):
        return AnimationTarget(self.frame[name])

    def set_transform(self, pose: np.ndarray) -> None:
        self.frame.set_transform(pose)

    def set_property(self, name: str, kind: str, value) -> None:
        self.frame.set_property(name, kind, value)


def set_stage(vis, target: np.ndarray, offset: np.ndarray) -> None:
    """A light background without meshcat's grid and axes; the camera orbits around ``target`` (m,
    world) from ``offset`` (m, world, z up) away."""
    vis["/Background"].set_property("top_color", [0.97, 0.97, 0.97])
    vis["/Background"].set_property("bottom_color", [0.78, 0.80, 0.82])
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis["/Cameras/default"].set_transform(pin.SE3(np.eye(3), np.asarray(target, float)).homogeneous)
    dx, dy, dz = offset  # the camera node is y-up: world (x, y, z) is (x, z, -y) there
    vis["/Cameras/default/rotated/<object>"].set_property("position", [float(dx), float(dz), float(-dy)])


def build(scene: Scene, path: np.ndarray | None = None, arm: HumanArm | None = None,
          acceleration_rad_s2: float = DEFAULT_ACCELERATION_RAD_S2, title: str | None = None,
          simulation: tuple[dict, str] | None = None) -> SceneView:
    """The scene of ``scene``'s workspace: robot at the start (moving along ``path`` (L, dof) rad if
    given), obstacles, ``arm`` (the arm in ``scene.checker`` if None), start and goal markers. The
    robot is drawn with its URDF's visual meshes, or its collision geometry if the URDF has none.
    ``simulation`` = (a ``hrcplan.simulate/2`` replay, case): the robot, the true arm and the arm the
    case checked against, moving as simulated (instead of ``path`` and ``arm``)."""
    log = CommandLog()
    vis = meshcat.Visualizer(window=log)
    robot, ws = scene.robot, scene.workspace
    visual, drawn = visual_model(ws.robot, robot.base), "visual"
    if not visual.geometryObjects:  # a URDF without <visual> elements: its collision meshes (or shapes)
        visual, drawn = robot.mesh_model or robot.collision_model, "collision"
    add_obstacles(vis, ws.obstacles)
    add_robot(vis, robot, visual, scene.start)
    summary: dict = {"robot": robot.name, "robot_geometry": drawn, "links": len(visual.geometryObjects),
                     "obstacles": len(ws.obstacles)}
    arm = scene.checker.human if arm is None else arm
    summary["human"] = add_arm(vis, arm) if arm is not None and simulation is None else None
    add_marker(vis, "start", robot.ee_position(scene.start), COLOURS["start"])
    add_marker(vis, "goal", robot.ee_position(scene.goal), COLOURS["goal"])
    summary["animation"] = None
    if path is not None:
        from hrcplan.collision import CollisionChecker

        path = np.atleast_2d(np.asarray(path, float))
        add_trace(vis, robot.ee_positions(CollisionChecker.densify(path, ws.planning.resolution_rad)))
        summary["animation"] = animate_robot(vis, robot, visual, path, acceleration_rad_s2)
        summary["waypoints"] = len(path)
    if simulation is not None:
        human = ws.human
        summary["simulation"] = animate_simulation(vis, robot, visual, *simulation,
                                                   (human.upper_arm_radius, human.forearm_radius))
    set_stage(vis, robot.base.translation + np.array([0.35, 0.0, 0.2]), np.array([0.3, -1.5, 1.1]))
    return SceneView(log, title or f"hrcplan: {ws.name}", summary)


PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ margin: 0; overflow: hidden; font-family: sans-serif; }}
#meshcat-pane {{ width: 100vw; height: 100vh; }}
#legend {{ position: absolute; left: 8px; bottom: 8px; background: rgba(255,255,255,0.85); padding: 6px 10px;
          font-size: 12px; border-radius: 4px; }}
#legend span {{ display: inline-block; width: 10px; height: 10px; margin: 0 4px 0 10px; }}
</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="legend"><b>{title}</b>{legend}</div>
<script>{viewer}</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
var commands = {commands};
for (var i = 0; i < commands.length; i++) {{
  var raw = atob(commands[i]), bytes = new Uint8Array(raw.length);
  for (var j = 0; j < raw.length; j++) bytes[j] = raw.charCodeAt(j);
  viewer.handle_command_bytearray(bytes);
}}
</script>
</body>
</html>
"""
LEGEND = (("robot", "robot"), ("obstacle", "obstacles"), ("arm", "arm now"), ("envelope", "predicted arm"),
          ("trace", "end-effector trace / start"), ("goal", "goal"))


def viewer_script() -> str:
    """meshcat's bundled browser viewer (three.js included), minified."""
    return files("meshcat").joinpath("viewer/dist/main.min.js").read_text()


def to_html(view: SceneView) -> str:
    """One self-contained page: meshcat's viewer and the scene's commands (base64 msgpack), replayed in order."""
    import html

    legend = "".join(f'<span style="background:#{COLOURS[k]:06x}"></span>{html.escape(label)}' for k, label in LEGEND)
    commands = json.dumps([base64.b64encode(m).decode("ascii") for m in view.log.messages])
    return PAGE.format(title=html.escape(view.title), legend=legend, viewer=viewer_script().replace("</script", "<\\/script"),
                       commands=commands)


def serve(page: str, host: str = "127.0.0.1", port: int = 7000, on_ready=None) -> None:
    """Serve ``page`` at http://HOST:PORT/ until interrupted; ``on_ready(url)`` once listening."""
    body = page.encode()

    class Handler(http.server.BaseHTTPRequestHandler):
        def do_GET(self) -> None:  # noqa: N802 (the stdlib's name)
            self.send_response(200)
            self.send_header("Content-Type", "text/html; charset=utf-8")
            self.send_header("Content-Length", str(len(body)))
            self.end_headers()
            self.wfile.write(body)

        def log_message(self, *args) -> None:  # keep stderr for the command's own messages
            pass

    with http.server.ThreadingHTTPServer((host, port), Handler) as server:
        if on_ready is not None:
            on_ready(f"http://{server.server_address[0]}:{server.server_address[1]}/")
        try:
            server.serve_forever()
        except KeyboardInterrupt:
            pass


def _read_document(file: Path) -> tuple[object, str | None]:
    """The JSON document in ``file`` and its ``schema`` (None if it names none); one-line errors."""
    from hrcplan.errors import InputError

    try:
        doc = json.loads(Path(file).read_text())
    except FileNotFoundError:
        raise InputError("file not found", file) from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"not a JSON document: {exc}", file) from None
    return doc, doc.get("schema") if isinstance(doc, dict) else None


def read_path(file: Path) -> np.ndarray:
    """The path of a ``hrcplan.plan/1`` document (waypoints (L, dof) rad) or of a
    ``hrcplan.trajectory/1`` document (its points' positions)."""
    from hrcplan.errors import InputError

    doc, schema = _read_document(file)
    if schema == "hrcplan.plan/1":
        path, key = doc.get("path"), "path"
    elif schema == "hrcplan.trajectory/1":
        path, key = [p.get("positions") for p in doc.get("points", [])], "points[].positions"
    else:
        raise InputError(f"expected a hrcplan.plan/1 or hrcplan.trajectory/1 document, got schema {schema!r}",
                         file, "schema")
    try:
        arr = np.asarray(path, dtype=float)
    except (TypeError, ValueError):
        raise InputError("must be a list of joint vectors", file, key) from None
    if arr.ndim != 2 or len(arr) == 0 or not np.all(np.isfinite(arr)):
        raise InputError("must be a non-empty list of finite joint vectors (plan failed?)", file, key)
    return arr


def read_simulation(file: Path, case: str | None, dof: int) -> tuple[dict, str]:
    """The replay of a ``hrcplan.simulate/2`` document (``hrcplan simulate``'s stdout) and the case to
    show: ``case``, or by default "predicted" if it was simulated, else the last case."""
    from hrcplan.errors import InputError

    doc, schema = _read_document(file)
    if schema != "hrcplan.simulate/2":
        raise InputError(f"expected a hrcplan.simulate/2 document, got schema {schema!r}", file, "schema")
    replay = doc.get("replay")
    if not isinstance(replay, dict) or not isinstance(replay.get("cases"), dict) or not replay["cases"]:
        raise InputError("no replay in the document (made by an older hrcplan?)", file, "replay")
    cases = list(replay["cases"])
    case = case or ("predicted" if "predicted" in cases else cases[-1])
    if case not in cases:
        raise InputError(f"case {case!r} was not simulated; the document has {', '.join(cases)}", file, "--case")
    try:
        q = np.asarray(replay["cases"][case]["q_rad"], float)
        arm = np.asarray(replay["arm_m"], float)
        dt = float(replay["dt_s"])
    except (KeyError, TypeError, ValueError):
        raise InputError("the replay must hold dt_s, arm_m and each case's q_rad as numbers", file, "replay") from None
    if not 0 < dt < np.inf:
        raise InputError(f"must be finite and > 0 s, got {dt:g}", file, "replay.dt_s")
    if q.ndim != 2 or q.shape[1] != dof or not len(q) or not np.all(np.isfinite(q)):
        raise InputError(f"expected a non-empty list of {dof} finite joint values per cycle", file,
                         f"replay.cases.{case}.q_rad")
    if arm.ndim != 3 or arm.shape[1:] != (3, 3) or not len(arm) or not np.all(np.isfinite(arm)):
        raise InputError("expected (shoulder, elbow, wrist) xyz per cycle", file, "replay.arm_m")
    _check_forecast(replay["cases"][case].get("forecast"), len(q), file, f"replay.cases.{case}.forecast")
    return replay, case


def _check_forecast(fc, cycles: int, file: Path, key: str) -> None:
    """Raise InputError unless ``fc`` is null or a replay's forecast of ``cycles`` cycles: ``ahead_s`` (A,) s,
    ``joints_m`` (cycles, A, 3, 3) m and ``radius_m`` (cycles, A, 2) m, finite — a step ahead the forecast
    did not reach (the oracle's near the motion's end) null throughout, the arm now (step 0) never."""
    from hrcplan.errors import InputError

    if fc is None:
        return
    problem = "expected null or ahead_s (A,) s, joints_m (cycles, A, 3, 3) m and radius_m (cycles, A, 2) m, finite"
    try:
        ahead = np.asarray(fc["ahead_s"], float)
        joints = np.asarray(fc["joints_m"], float)
        radius = np.asarray(fc["radius_m"], float)
    except (KeyError, TypeError, ValueError):
        raise InputError(problem, file, key) from None
    if (ahead.ndim != 1 or not len(ahead) or not np.all(np.isfinite(ahead))
            or joints.shape != (cycles, len(ahead), 3, 3) or radius.shape != (cycles, len(ahead), 2)):
        raise InputError(problem, file, key)
    reached = np.isfinite(joints).all(axis=(2, 3))  # (cycles, A)
    if (not reached[:, 0].all() or np.any(np.isfinite(joints).any(axis=(2, 3)) != reached)
            or np.any(np.isfinite(radius) != reached[..., None])):
        raise InputError(problem, file, key)
