"""Pictures of one simulated trial: joint trajectories, clearance over time and end-effector paths per case
(PNG), and an animation of the robot, the true arm and the predicted arm samples (GIF or HTML).
Every file is written atomically."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402

from hrcplan.experiments.simulate import START_FRAME, CaseRun  # noqa: E402
from hrcplan.io import atomic_save, atomic_write_text  # noqa: E402
from hrcplan.robot import Robot  # noqa: E402

ANIMATION_STRIDE = 2  # every 2nd cycle: 12.5 frames per second of simulated time


def _save(fig, path: Path) -> Path:
    atomic_save(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)
    return path


def plot_runs(runs: dict[str, CaseRun], robot: Robot, motion: np.ndarray, reach_s: float | None,
              folder: Path) -> list[Path]:
    """joints.png, clearance.png and ee_paths.png of one trial's ``runs`` (by case) into ``folder``."""
    folder = Path(folder)
    cases = list(runs)
    fig, axes = plt.subplots(len(cases), 1, figsize=(8, 2.6 * len(cases)), sharex=True, squeeze=False)
    for ax, case in zip(axes[:, 0], cases):
        r = runs[case]
        for j in range(r.q.shape[1]):
            ax.plot(r.times_s, r.q[:, j], label=f"q{j + 1}")
        for e in r.events[1:]:
            ax.axvline(e.t_s, color="k", lw=0.6, ls=":")
        ax.set_title(f"{case}: joint positions (dotted: re-plans)")
        ax.set_ylabel("rad")
    axes[0, 0].legend(ncol=6, fontsize=7)
    axes[-1, 0].set_xlabel("time after the robot starts (s)")
    written = [_save(fig, folder / "joints.png")]

    fig, ax = plt.subplots(figsize=(8, 3.5))
    for case in cases:
        ax.plot(runs[case].times_s, runs[case].clearance_m, label=case)
    ax.axhline(0.0, color="r", lw=0.8)
    if reach_s is not None:
        ax.axvline(reach_s, color="k", ls="--", lw=0.8, label="reach starts")
    ax.set_xlabel("time after the robot starts (s)")
    ax.set_ylabel("clearance to the true arm (m)")
    ax.legend()
    written.append(_save(fig, folder / "clearance.png"))

    fig = plt.figure(figsize=(7, 6))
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


def animate(runs: dict[str, CaseRun], robot: Robot, motion: np.ndarray, path: Path) -> Path:
    """An animation of one trial, one 3D panel per case: the robot's links, the true arm (red) and, in the
    predicted case, the arm samples it planned against (orange). ``path``: .gif (Pillow) or .html."""
    path = Path(path)
    cases = list(runs)
    n = max(len(r.times_s) for r in runs.values())
    fig = plt.figure(figsize=(4.2 * len(cases), 4.2))
    axes = [fig.add_subplot(1, len(cases), i + 1, projection="3d") for i in range(len(cases))]
    artists = []
    for ax, case in zip(axes, cases):
        ax.set(xlim=(-0.2, 1.2), ylim=(-0.7, 0.7), zlim=(0.0, 1.0), title=case)
        robot_line, = ax.plot([], [], [], "o-", color="tab:blue", lw=3, ms=3)
        arm_line, = ax.plot([], [], [], "o-", color="tab:red", lw=4, ms=3)
        samples = [ax.plot([], [], [], color="tab:orange", lw=1, alpha=0.5)[0] for _ in range(5)]
        artists.append((robot_line, arm_line, samples))

    def draw(frame: int):
        for (robot_line, arm_line, samples), case in zip(artists, cases):
            r = runs[case]
            i = min(frame, len(r.times_s) - 1)
            pts = _robot_points(robot, r.q[i])
            robot_line.set_data_3d(*pts.T)
            arm_line.set_data_3d(*motion[START_FRAME + frame].T)
            pred = r.predicted[i] if r.predicted is not None else None
            for k, line in enumerate(samples):
                if pred is not None and k < len(pred) and np.isfinite(pred[k]).all():
                    line.set_data_3d(*pred[k, :, 2].T)  # the sample's wrist track over the horizon
                else:
                    line.set_data_3d([], [], [])
        fig.suptitle(f"t = {frame * 0.04:.2f} s")
        return []

    anim = FuncAnimation(fig, draw, frames=range(0, n, ANIMATION_STRIDE), blit=False)
    if path.suffix.lower() == ".html":
        atomic_write_text(path, anim.to_jshtml(fps=int(25 / ANIMATION_STRIDE)))
    else:
        atomic_save(path, lambda tmp: anim.save(tmp, writer=PillowWriter(fps=int(25 / ANIMATION_STRIDE))))
    plt.close(fig)
    return path
