"""Jerk-limited time parameterisation of joint-space paths (ruckig), from rest or from a moving state.

A path (L, dof) in rad is followed waypoint to waypoint by ruckig's time-optimal jerk-limited
profiles: each waypoint is a target state (position, a blending velocity, zero acceleration), the
next profile starts from the state the previous one ends in, so position, velocity and acceleration
are continuous everywhere, including where a new trajectory is spliced onto a moving robot
(:meth:`Trajectory.then`). Intermediate waypoints are passed at a blending velocity along the
bisector of the two segments (slower at sharp corners), so the robot does not stop at them; with
``blend=False`` every waypoint is reached at rest and, profiles being phase-synchronised, every
segment is followed on its straight line (the collision-checked geometry). A blended trajectory
leaves the straight segments near the corners: callers check its timed samples
(:meth:`Trajectory.sample`), not the path.

A :class:`Trajectory` is a list of ruckig profiles with start times; before the first and after the
last it rests. :meth:`Trajectory.brake` stops from any state (ruckig's velocity interface).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import ruckig

UR5_MAX_VELOCITY_RAD_S = np.pi  # every UR5 joint: 180 deg/s
# Defaults for a robot sharing the bench: about 1/8 of the UR5's joint speed, so the tool moves at
# about 0.25 m/s (the reduced speed of ISO 10218-1), a gentle acceleration and a jerk that reaches
# it in 0.25 s.
DEFAULT_VELOCITY_RAD_S = 0.4
DEFAULT_ACCELERATION_RAD_S2 = 1.0
DEFAULT_JERK_RAD_S3 = 4.0
# The UR5's braking, for the safety controller's protective stop and retreats (ISO/TS 15066's T_s;
# `simulate --safety-acceleration/--safety-jerk`, not the default: see the README). The UR5/CB3 user manual (v3.4.5, appendix A.1, Stop Category 0 from 183 deg/s,
# arm fully extended, 5 kg payload) gives the base 0.31 rad in 244 ms, the shoulder 0.70 rad in 530 ms,
# the elbow 0.22 rad in 164 ms: mean decelerations 13, 6.0 and 19.5 rad/s^2. We take 5 rad/s^2 on every
# joint, below the slowest (shoulder, worst case), for a controlled stop; the jerk (reaching it in 0.1 s)
# is an assumption: the manual gives no jerk. From 0.4 rad/s the stop takes 0.18 s (comfort: 0.65 s).
UR5_BRAKING_ACCELERATION_RAD_S2 = 5.0
UR5_BRAKING_JERK_RAD_S3 = 50.0
BLEND_SPEED = 0.8  # passing speed at a straight-through waypoint, as a fraction of the velocity limit
_SOLVED = (ruckig.Result.Working, ruckig.Result.Finished)


class NoProfile(ValueError):
    """Ruckig found no profile between two states within the limits."""


@dataclass(frozen=True)
class Limits:
    """Per-joint limits: ``velocity`` (dof,) rad/s, ``acceleration`` (dof,) rad/s^2 and ``jerk`` (dof,)
    rad/s^3, all > 0; ``jerk`` defaults to :data:`DEFAULT_JERK_RAD_S3` / :data:`DEFAULT_ACCELERATION_RAD_S2`
    times the acceleration limit."""

    velocity: np.ndarray
    acceleration: np.ndarray
    jerk: np.ndarray | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "velocity", np.asarray(self.velocity, float))
        object.__setattr__(self, "acceleration", np.asarray(self.acceleration, float))
        jerk = self.acceleration * (DEFAULT_JERK_RAD_S3 / DEFAULT_ACCELERATION_RAD_S2) if self.jerk is None \
            else np.broadcast_to(np.asarray(self.jerk, float), self.velocity.shape).copy()
        object.__setattr__(self, "jerk", jerk)
        for name in ("velocity", "acceleration", "jerk"):
            if not np.all(getattr(self, name) > 0):
                raise ValueError(f"{name} limits must be > 0")

    @classmethod
    def uniform(cls, dof: int, velocity: float = DEFAULT_VELOCITY_RAD_S,
                acceleration: float = DEFAULT_ACCELERATION_RAD_S2, jerk: float | None = None) -> "Limits":
        return cls(np.full(dof, float(velocity)), np.full(dof, float(acceleration)),
                   None if jerk is None else np.full(dof, float(jerk)))


@dataclass(frozen=True)
class Segment:
    """One ruckig profile ``profile`` starting at ``t0`` (s), used until ``t1`` (s; its end unless cut),
    heading for the path waypoint ``target`` (dof,) rad (None: a stop)."""

    t0: float
    t1: float
    profile: ruckig.Trajectory
    target: np.ndarray | None = None

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        p, v, a = self.profile.at_time(min(max(t - self.t0, 0.0), self.profile.duration))
        return np.asarray(p), np.asarray(v), np.asarray(a)


def _profile(q: np.ndarray, v: np.ndarray, a: np.ndarray, limits: Limits, target_q: np.ndarray | None = None,
             target_v: np.ndarray | None = None) -> ruckig.Trajectory:
    """The time-optimal jerk-limited profile from (q, v, a) to (``target_q``, ``target_v``, 0), phase-
    synchronised where possible; without ``target_q``, the stop to rest (velocity interface)."""
    dof = len(q)
    inp = ruckig.InputParameter(dof)
    inp.current_position, inp.current_velocity, inp.current_acceleration = list(q), list(v), list(a)
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = (list(limits.velocity), list(limits.acceleration),
                                                            list(limits.jerk))
    inp.synchronization = ruckig.Synchronization.Phase
    if target_q is None:
        inp.control_interface = ruckig.ControlInterface.Velocity
        inp.target_velocity, inp.target_acceleration = [0.0] * dof, [0.0] * dof
    else:
        inp.target_position = list(target_q)
        inp.target_velocity = list(np.zeros(dof) if target_v is None else target_v)
        inp.target_acceleration = [0.0] * dof
    out = ruckig.Trajectory(dof)
    if ruckig.Ruckig(dof).calculate(inp, out) not in _SOLVED:
        if target_q is not None and target_v is not None and np.any(target_v):
            return _profile(q, v, a, limits, target_q, None)  # a passing velocity it cannot reach: stop there
        raise NoProfile(f"ruckig found no profile from {q} to {target_q}")
    return out


def blend_velocities(path: np.ndarray, limits: Limits, speed: float = BLEND_SPEED) -> np.ndarray:
    """Passing velocities (L, dof) rad/s at the waypoints of ``path`` (L, dof): zero at both ends; at an
    intermediate waypoint along the bisector of its two segments (in joint space scaled by the
    velocity limits), at ``speed`` times the limit for a straight-through waypoint, less at a bend
    (x (1 + cos angle) / 2) and on short segments (no faster than a stop from rest within the shorter
    neighbour at the acceleration limit)."""
    path = np.atleast_2d(np.asarray(path, float))
    out = np.zeros_like(path)
    for i in range(1, len(path) - 1):
        d_in, d_out = (path[i] - path[i - 1]) / limits.velocity, (path[i + 1] - path[i]) / limits.velocity
        n_in, n_out = np.linalg.norm(d_in), np.linalg.norm(d_out)
        if n_in < 1e-9 or n_out < 1e-9:
            continue
        u_in, u_out = d_in / n_in, d_out / n_out
        cos = float(np.clip(u_in @ u_out, -1.0, 1.0))
        bis = u_in + u_out
        if np.linalg.norm(bis) < 1e-9:
            continue
        direction = bis / np.max(np.abs(bis))  # in units of the velocity limit, largest joint at 1
        shorter = min(np.max(np.abs(path[i] - path[i - 1])), np.max(np.abs(path[i + 1] - path[i])))
        reachable = float(np.min(np.sqrt(2.0 * limits.acceleration * shorter) / limits.velocity))
        scale = speed * 0.5 * (1.0 + cos) * min(1.0, reachable)
        out[i] = direction * limits.velocity * scale
    return out


class Trajectory:
    """A joint trajectory made of ruckig :class:`Segment` s; it rests at ``rest`` (dof,) rad before
    ``t_start`` (s) and at its final position after :attr:`t_end`. ``limits`` are those it was made with."""

    def __init__(self, segments: list[Segment], rest: np.ndarray, limits: Limits, t_start: float):
        self.segments = segments
        self.rest = np.asarray(rest, float)
        self.limits = limits
        self.t_start = float(t_start)
        self._t0 = np.array([s.t0 for s in segments])

    @classmethod
    def from_path(cls, path: np.ndarray, limits: Limits, t_start: float = 0.0,
                  start: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None, blend: bool = True) -> "Trajectory":
        """Follow ``path`` (L, dof) rad from ``t_start`` (s): from rest at ``path[0]`` or from the moving
        state ``start`` = (q, qd, qdd) (then path[0] is taken to be q), through the waypoints (passing
        them, or at rest with ``blend=False``) to rest at the last."""
        path = np.atleast_2d(np.asarray(path, float))
        q, v, a = (path[0], np.zeros(path.shape[1]), np.zeros(path.shape[1])) if start is None else \
            tuple(np.asarray(x, float) for x in start)
        passing = blend_velocities(path, limits) if blend else np.zeros_like(path)
        segments, t = [], float(t_start)
        for target, target_v in zip(path[1:], passing[1:]):
            if np.max(np.abs(target - q)) <= 1e-12 and not np.any(v) and not np.any(target_v):
                continue
            prof = _profile(q, v, a, limits, target, target_v)
            segments.append(Segment(t, t + prof.duration, prof, target))
            t += prof.duration
            q, v, a = segments[-1].state(t)
        if start is not None and not segments and (np.any(v) or np.any(a)):  # a single point, moving: stop
            prof = _profile(q, v, a, limits)
            segments.append(Segment(t, t + prof.duration, prof))
        return cls(segments, path[0] if start is None else start[0], limits, t_start)

    @property
    def t_end(self) -> float:
        """When the last segment ends (s): the robot rests from then on."""
        return self.segments[-1].t1 if self.segments else self.t_start

    @property
    def final(self) -> np.ndarray:
        """The configuration the trajectory ends at (rad), (dof,)."""
        return self.segments[-1].state(self.segments[-1].t1)[0] if self.segments else self.rest.copy()

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (rad), velocity (rad/s) and acceleration (rad/s^2) at time ``t`` (s), each (dof,)."""
        i = int(np.searchsorted(self._t0, t, side="right")) - 1
        zero = np.zeros_like(self.rest)
        if i < 0:
            return self.rest.copy(), zero, zero.copy()
        seg = self.segments[i]
        if t >= seg.t1 and i == len(self.segments) - 1:
            return seg.state(seg.t1)[0], zero, zero.copy()
        return seg.state(min(t, seg.t1))

    def position(self, t: float) -> np.ndarray:
        return self.state(t)[0]

    def positions(self, times: np.ndarray) -> np.ndarray:
        """Positions (N, dof) rad at ``times`` (N,) s."""
        return np.array([self.position(t) for t in np.asarray(times, float)]).reshape(-1, len(self.rest))

    def sample(self, t0: float, period: float, t1: float | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Times (N,) s from ``t0`` every ``period`` s up to ``t1`` (default :attr:`t_end`), the end
        included, and the positions (N, dof) rad there."""
        t1 = max(self.t_end if t1 is None else t1, t0)
        times = np.arange(t0, t1, period)
        times = np.append(times, t1) if not len(times) or t1 - times[-1] > 1e-9 else times
        return times, self.positions(times)

    def waypoints_after(self, t: float) -> np.ndarray:
        """The path waypoints (L, dof) rad still to be reached after ``t`` (s), in order."""
        ahead = [s.target for s in self.segments if s.t1 > t and s.target is not None]
        return np.array(ahead).reshape(-1, len(self.rest))

    def then(self, other: "Trajectory") -> "Trajectory":
        """This trajectory up to ``other.t_start``, then ``other`` (which must start in this one's state there)."""
        t = other.t_start
        kept = [s for s in self.segments if s.t0 < t]
        if kept and kept[-1].t1 > t:
            kept[-1] = Segment(kept[-1].t0, t, kept[-1].profile, kept[-1].target)
        return Trajectory(kept + other.segments, self.rest, self.limits, self.t_start)

    def brake(self, t: float, limits: Limits | None = None) -> "Trajectory":
        """This trajectory up to ``t``, then the time-optimal jerk-limited stop from its state there (within
        ``limits``, default its own: gentler limits make a longer, smoother stop)."""
        q, v, a = self.state(t)
        if not np.any(v) and not np.any(a):
            return self.then(Trajectory([], q, self.limits, t))
        prof = _profile(q, v, a, self.limits if limits is None else limits)
        return self.then(Trajectory([Segment(t, t + prof.duration, prof)], q, self.limits, t))

    @classmethod
    def hold(cls, q: np.ndarray, limits: Limits, t: float) -> "Trajectory":
        """Resting at ``q`` (rad) from ``t`` (s)."""
        return cls([], q, limits, t)
