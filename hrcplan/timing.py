"""Timed joint trajectories of planned paths: the robot's limits, sampling, JSON and CSV export.

A path (L, dof) rad is time-parameterised by :class:`hrcplan.experiments.trajectory.Trajectory`
(ruckig's jerk-limited profiles, rest to rest along every straight segment, so the robot stays on
the collision-checked path) within the robot's joint velocity limits (the URDF's, from the
Pinocchio model), an acceleration limit (the URDF has none: :data:`DEFAULT_ACCELERATION_RAD_S2`
unless given) and a jerk limit (the trajectory module's default ratio to the acceleration). The samples are the shape
of a ROS ``trajectory_msgs/JointTrajectory``: joint names, then points with ``time_from_start_s``,
``positions`` (rad), ``velocities`` (rad/s) and ``accelerations`` (rad/s^2).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hrcplan.errors import InputError
from hrcplan.experiments.trajectory import Limits, Trajectory
from hrcplan.robot import Robot

SCHEMA = "hrcplan.trajectory/1"
# The URDF gives no acceleration limits. 1.4 rad/s^2 is the joint acceleration of Universal Robots'
# own move commands (movej's default), well inside what a UR5's joints can do.
DEFAULT_ACCELERATION_RAD_S2 = 1.4
DEFAULT_RATE_HZ = 100.0
WAYPOINT_TOL_S = 1e-9  # a waypoint's arrival closer than this to a grid sample is that sample


def robot_limits(robot: Robot, acceleration_rad_s2: float = DEFAULT_ACCELERATION_RAD_S2,
                 velocity_scale: float = 1.0) -> Limits:
    """Per-joint limits: the model's velocity limits (rad/s) times ``velocity_scale`` (0, 1], and
    ``acceleration_rad_s2`` for every joint."""
    if not 0 < velocity_scale <= 1:
        raise InputError(f"must be in (0, 1], got {velocity_scale:g}", key="--velocity-scale")
    if not acceleration_rad_s2 > 0:
        raise InputError(f"must be > 0 rad/s^2, got {acceleration_rad_s2:g}", key="--max-acceleration")
    velocity = np.asarray(robot.model.velocityLimit, float)
    if velocity.shape != (robot.dof,) or not np.all(velocity > 0) or not np.all(np.isfinite(velocity)):
        raise InputError("the robot model has no positive velocity limit for every joint", key="robot")
    return Limits(velocity * velocity_scale, np.full(robot.dof, float(acceleration_rad_s2)))


def joint_names(robot: Robot) -> list[str]:
    """The names of the robot's moving joints, in configuration order."""
    return [robot.model.names[j] for j in range(1, robot.model.njoints)]


@dataclass
class TimedPath:
    """Samples of a trajectory: ``times_s`` (N,), ``positions`` (N, dof) rad, ``velocities`` (N, dof)
    rad/s and ``accelerations`` (N, dof) rad/s^2, at ``rate_hz`` plus each waypoint's arrival."""

    joint_names: list[str]
    times_s: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    accelerations: np.ndarray
    rate_hz: float
    limits: Limits

    @property
    def duration_s(self) -> float:
        return float(self.times_s[-1])


def waypoint_times(trajectory: Trajectory) -> np.ndarray:
    """When the trajectory comes to rest at each waypoint after the first (s): the ends of its
    segments (one per waypoint)."""
    return np.array([seg.t1 for seg in trajectory.segments])


def check_rate(rate_hz: float) -> float:
    """``rate_hz`` if it is a sampling rate (> 0 Hz), else an InputError naming ``--rate``."""
    if not rate_hz > 0:
        raise InputError(f"must be > 0 Hz, got {rate_hz:g}", key="--rate")
    return rate_hz


def sample(robot: Robot, path: np.ndarray, limits: Limits, rate_hz: float = DEFAULT_RATE_HZ) -> TimedPath:
    """Time-parameterise ``path`` (L, dof) rad and sample it every 1 / ``rate_hz`` s, adding the instant
    each waypoint is reached (where the robot rests) so that every waypoint is a point."""
    check_rate(rate_hz)
    path = np.atleast_2d(np.asarray(path, float))
    trajectory = Trajectory.from_path(path, limits, blend=False)  # on the validated segments
    end = trajectory.t_end
    grid = np.arange(int(np.floor(end * rate_hz)) + 1) / rate_hz
    times = np.union1d(grid, np.concatenate([[0.0], waypoint_times(trajectory), [end]]))
    keep = np.concatenate([[True], np.diff(times) > WAYPOINT_TOL_S])
    times = times[keep]
    states = [trajectory.state(t) for t in times]
    q, qd, qdd = (np.array([s[i] for s in states]) for i in range(3))
    return TimedPath(joint_names(robot), times, q, qd, qdd, float(rate_hz), limits)


def to_document(timed: TimedPath) -> dict:
    """The ``hrcplan.trajectory/1`` document (a ROS JointTrajectory's shape, times in seconds)."""
    points = [{"time_from_start_s": float(t), "positions": q.tolist(), "velocities": v.tolist(),
               "accelerations": a.tolist()}
              for t, q, v, a in zip(timed.times_s, timed.positions, timed.velocities, timed.accelerations)]
    return {"schema": SCHEMA, "joint_names": timed.joint_names, "rate_hz": timed.rate_hz,
            "duration_s": timed.duration_s,
            "velocity_limits_rad_s": timed.limits.velocity.tolist(),
            "acceleration_limits_rad_s2": timed.limits.acceleration.tolist(),
            "points": points}


def to_csv(timed: TimedPath) -> str:
    """One row per point: ``time_from_start_s``, then ``pos_<joint>``, ``vel_<joint>``, ``acc_<joint>``."""
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    names = timed.joint_names
    writer.writerow(["time_from_start_s"] + [f"{k}_{n}" for k in ("pos", "vel", "acc") for n in names])
    for t, q, v, a in zip(timed.times_s, timed.positions, timed.velocities, timed.accelerations):
        writer.writerow([repr(float(t))] + [repr(float(x)) for x in np.concatenate([q, v, a])])
    return out.getvalue()


def render(timed: TimedPath, target: Path) -> str:
    """The file text for ``target``: CSV for a ``.csv`` name, else the JSON document."""
    from hrcplan.io import to_json

    return to_csv(timed) if target.suffix.lower() == ".csv" else to_json(to_document(timed), indent=1) + "\n"
