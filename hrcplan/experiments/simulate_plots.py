"""Pictures of one simulated trial: joint positions and speeds, clearance over time and end-effector paths
per case (PNG), and an animation (GIF, or a self-contained HTML page of JPEG frames) of the obstacles,
the robot, the arm now and the arm the case checked against (the predicted envelope). Every file is
written atomically."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, HTMLWriter, PillowWriter  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from hrcplan.experiments.simulate import START_FRAME, CaseRun  # noqa: E402
from hrcplan.human.motions import DT_S  # noqa: E402
from hrcplan.io import atomic_save  # noqa: E402
from hrcplan.robot import Robot, se3  # noqa: E402

ANIMATION_STRIDE = 2  # every 2nd cycle: 12.5 frames per second of simulated time
ENVELOPE_EVERY = 10  # the predicted arm drawn every 10th step (0.4 s)
HTML_LIMIT_MB = 5.0
_CUBE = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)])
_FACES = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]


def _save(fig, path: Path) -> Path:
    atomic_save(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png", bbox_inches="tight"))
    plt.close(fig)
    return path


def plot_runs(runs: dict[str, CaseRun], robot: Robot, motion: np.ndarray, reach_s: float | None,
              folder: Path) -> list[Path]:
    """joints.png, clearance.png and ee_paths.png of one trial's ``runs`` (by case) into ``folder``."""
    folder = Path(folder)
    cases = list(runs)
    fig, axes = plt.subplots(len(cases), 2, figsize=(12, 2.8 * len(cases)), sharex=True, squeeze=False,
                             constrained_layout=True)
    for (ax, ax_v), case in zip(axes, cases):
        r = runs[case]
        speed = np.gradient(r.q, DT_S, axis=0) if len(r.q) > 1 else np.zeros_like(r.q)
        for j in range(r.q.shape[1]):
            ax.plot(r.times_s, r.q[:, j], label=f"q{j + 1}")
            ax_v.plot(r.times_s, speed[:, j])
        for e in r.events[1:]:
            for a in (ax, ax_v):
                a.axvline(e.t_s, color="r" if e.reason == "separation" else "k", lw=0.6, ls=":")
        ax.set_title(f"{case}: joint positions (dotted: re-plans; red: the separation monitor)")
        ax_v.set_title(f"{case}: joint velocities")
        ax.set_ylabel("rad")
        ax_v.set_ylabel("rad/s")
    axes[0, 0].legend(ncol=6, fontsize=7)
    for a in axes[-1]:
        a.set_xlabel("time after the robot starts (s)")
    written = [_save(fig, folder / "joints.png")]

    fig, ax = plt.subplots(figsize=(8, 3.8), constrained_layout=True)
    for case in cases:
        ax.plot(runs[case].times_s, runs[case].clearance_m, label=case)
    ax.axhline(0.0, color="r", lw=0.8, label="contact")
    if reach_s is not None:
        ax.axvline(reach_s, color="k", ls="--", lw=0.8, label="reach starts")
    ax.set_xlabel("time after the robot starts (s)")
    ax.set_ylabel("clearance to the true arm (m)")
    ax.legend()
    written.append(_save(fig, folder / "clearance.png"))

    fig = plt.figure(figsize=(7.5, 6.5), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    for case in cases:
        ee = robot.ee_positions(runs[case].q)
        ax.plot(*ee.T, label=f"EE, {case}")
    n = max(len(r.times_s) for r in runs.values())
    wrist = motion[START_FRAME:START_FRAME + n, 2]
    ax.plot(*wrist.T, color="0.5", ls="--", label="wrist (true)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.legend(fontsize=8)
    written.append(_save(fig, folder / "ee_paths.png"))
    return written


def _robot_points(robot: Robot, q: np.ndarray) -> np.ndarray:
    """The joint origins and the end effector (dof + 1, 3) m: the robot drawn as link segments."""
    return np.vstack([robot.joint_positions(q), robot.ee_position(q)])


VIEW = np.array([[0.1, 1.3], [-0.7, 0.7], [-0.05, 0.8]])  # the animation's x, y, z limits, m


def _obstacle_faces(obstacles) -> list[np.ndarray]:
    """The faces (4, 3) m of each obstacle's box (its bounding box for other shapes), world frame,
    cut to :data:`VIEW` (the workstation top would fill the picture)."""
    faces = []
    for ob in obstacles:
        size = np.array(ob.size, float)
        extent = size if ob.type == "box" else np.array([2 * size[0], 2 * size[0], size[-1] if len(size) > 1
                                                         else 2 * size[0]])
        pose = se3(ob.pose)
        corners = (_CUBE * extent) @ pose.rotation.T + pose.translation
        corners = np.clip(corners, VIEW[:, 0], VIEW[:, 1])
        faces += [corners[f] for f in _FACES]
    return faces


def animate(runs: dict[str, CaseRun], robot: Robot, obstacles, motion: np.ndarray, path: Path,
            stride: int = ANIMATION_STRIDE) -> Path:
    """An animation of one trial, one 3D panel per case: obstacles (grey), the robot's links (blue), the
    true arm now (red) and the arm the case checked against: the predicted mean arm every
    :data:`ENVELOPE_EVERY` steps (orange, fading with the horizon; markers at the wrist sized by the
    calibrated widening). ``path``: .gif (Pillow) or .html (JPEG frames embedded, every frame kept)."""
    path = Path(path)
    cases = list(runs)
    n = max(len(r.times_s) for r in runs.values())
    fig = plt.figure(figsize=(max(3.9 * len(cases), 6.0), 4.3))
    axes = [fig.add_subplot(1, len(cases), i + 1, projection="3d") for i in range(len(cases))]
    faces = _obstacle_faces(obstacles)
    artists = []
    for ax, case in zip(axes, cases):
        ax.set(xlim=VIEW[0], ylim=VIEW[1], zlim=VIEW[2], title=case)
        ax.set_box_aspect(tuple(np.ptp(VIEW, axis=1)), zoom=1.2)
        ax.set_xticklabels([]), ax.set_yticklabels([]), ax.set_zticklabels([])
        ax.view_init(elev=30, azim=-160)
        ax.add_collection3d(Poly3DCollection(faces, facecolor="0.6", edgecolor="0.35", alpha=0.25, lw=0.4))
        robot_line, = ax.plot([], [], [], "o-", color="tab:blue", lw=3, ms=3)
        arm_line, = ax.plot([], [], [], "o-", color="tab:red", lw=4, ms=3)
        ahead = [ax.plot([], [], [], "-", color="tab:orange", lw=3, alpha=0.9 - 0.15 * i)[0] for i in range(5)]
        wrist = ax.scatter([], [], [], color="tab:orange", alpha=0.35, s=[])
        artists.append((robot_line, arm_line, ahead, wrist))
    fig.legend(handles=[Patch(facecolor="0.6", alpha=0.4, label="obstacles"),
                        Line2D([], [], color="tab:blue", lw=3, marker="o", ms=3, label="robot"),
                        Line2D([], [], color="tab:red", lw=4, label="arm now (true)"),
                        Line2D([], [], color="tab:orange", lw=3, label="arm checked ahead, every 0.4 s "
                               "(marker: calibrated radius)")],
               loc="lower center", ncol=2 if len(cases) < 3 else 4, fontsize=7, frameon=False)
    fig.subplots_adjust(left=0.0, right=1.0, top=0.86, bottom=0.15 if len(cases) < 3 else 0.08, wspace=0.0)
    title = fig.suptitle("", y=0.985)

    def draw(frame: int):
        for (robot_line, arm_line, ahead, wrist), case in zip(artists, cases):
            r = runs[case]
            i = min(frame, len(r.times_s) - 1)
            robot_line.set_data_3d(*_robot_points(robot, r.q[i]).T)
            arm_line.set_data_3d(*motion[START_FRAME + frame].T)
            fc = r.forecast[:i + 1] if r.forecast is not None else None
            last = next((j for j in range(len(fc) - 1, -1, -1) if np.isfinite(fc[j, 0]).all()), None) \
                if fc is not None else None
            steps = np.arange(ENVELOPE_EVERY, fc.shape[1], ENVELOPE_EVERY) if last is not None else []
            for line, m in zip(ahead, list(steps) + [None] * 5):
                if m is not None and np.isfinite(fc[last, m]).all():
                    line.set_data_3d(*fc[last, m].T)
                else:
                    line.set_data_3d([], [], [])
            if len(steps):
                pts = fc[last, steps, 2]
                wrist._offsets3d = tuple(pts.T)
                wrist.set_sizes(4000.0 * np.square(r.widen[last, steps, 1] + 0.04))
            else:
                wrist._offsets3d = ([], [], [])
        title.set_text(f"t = {frame * DT_S:.2f} s after the robot starts")
        return []

    if path.suffix.lower() == ".html":  # JPEG frames of up to 60 KB: keep the page under the limit, every frame whole
        stride = max(stride, int(np.ceil(n * 0.06 / HTML_LIMIT_MB)))
    frames = list(range(0, n, stride))
    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    fps = max(1, int(round(1.0 / (DT_S * stride))))
    if path.suffix.lower() == ".html":
        with matplotlib.rc_context({"animation.frame_format": "jpeg", "animation.embed_limit": 4 * HTML_LIMIT_MB,
                                    "savefig.dpi": 80}):
            atomic_save(path, lambda tmp: anim.save(tmp, writer=HTMLWriter(fps=fps, embed_frames=True),
                                                    savefig_kwargs={"pil_kwargs": {"quality": 70}}))
    else:
        atomic_save(path, lambda tmp: anim.save(tmp, writer=PillowWriter(fps=fps), dpi=72))
    plt.close(fig)
    return path
