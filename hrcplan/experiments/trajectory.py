"""Time parameterisation of joint-space paths under per-joint velocity and acceleration limits.

A path (L, dof) in rad is followed exactly, segment by segment: each straight segment gets the
time-optimal synchronised trapezoidal profile from rest to rest (all joints start and stop together,
the limiting joint at its velocity and acceleration limit). Stopping at the corners is what keeps the
robot on the collision-checked straight segments; blending corners would leave them.

A :class:`Trajectory` is a list of :class:`Piece` — constant path acceleration along one straight
segment — so positions, velocities and accelerations are exact at any time, and braking along the
current segment (:meth:`Trajectory.brake`) is one more piece.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

UR5_MAX_VELOCITY_RAD_S = np.pi  # every UR5 joint: 180 deg/s
# Defaults for a robot sharing the bench: about 1/8 of the UR5's joint speed, so the tool moves at
# about 0.25 m/s (the reduced speed of ISO 10218-1), and a gentle acceleration.
DEFAULT_VELOCITY_RAD_S = 0.4
DEFAULT_ACCELERATION_RAD_S2 = 1.0


@dataclass(frozen=True)
class Limits:
    """Per-joint limits: ``velocity`` (dof,) rad/s and ``acceleration`` (dof,) rad/s^2, all > 0."""

    velocity: np.ndarray
    acceleration: np.ndarray

    @classmethod
    def uniform(cls, dof: int, velocity: float = DEFAULT_VELOCITY_RAD_S,
                acceleration: float = DEFAULT_ACCELERATION_RAD_S2) -> "Limits":
        return cls(np.full(dof, float(velocity)), np.full(dof, float(acceleration)))


@dataclass(frozen=True)
class Piece:
    """From ``t0`` for ``duration`` s: q(t) = ``origin`` + ``delta`` * s(t), s = s0 + v0 tau + a tau^2 / 2
    (tau = t - t0; s, v0 = ds/dt, a = d2s/dt2 along the segment ``origin`` -> ``origin + delta``)."""

    t0: float
    duration: float
    origin: np.ndarray
    delta: np.ndarray
    s0: float
    v0: float
    a: float

    @property
    def t1(self) -> float:
        return self.t0 + self.duration

    def s(self, tau):
        return self.s0 + self.v0 * tau + 0.5 * self.a * tau**2

    def sd(self, tau):
        return self.v0 + self.a * tau


def segment_rates(delta: np.ndarray, limits: Limits) -> tuple[float, float]:
    """Largest path speed (1/s) and path acceleration (1/s^2) along ``delta`` within the joint limits."""
    mag = np.abs(delta)
    moving = mag > 1e-12
    return float(np.min(limits.velocity[moving] / mag[moving])), float(np.min(limits.acceleration[moving] / mag[moving]))


def segment_pieces(q0: np.ndarray, q1: np.ndarray, limits: Limits, t0: float) -> list[Piece]:
    """The rest-to-rest time-optimal trapezoid (or triangle) along q0 -> q1, starting at ``t0``."""
    delta = np.asarray(q1, float) - np.asarray(q0, float)
    if np.max(np.abs(delta)) <= 1e-12:
        return []
    vmax, amax = segment_rates(delta, limits)
    ta = vmax / amax
    if vmax * ta >= 1.0:  # never reaches full speed: a triangle
        ta = float(np.sqrt(1.0 / amax))
        vmax, cruise = amax * ta, 0.0
    else:
        cruise = (1.0 - vmax * ta) / vmax
    q0 = np.asarray(q0, float)
    s_acc = 0.5 * amax * ta**2
    pieces = [Piece(t0, ta, q0, delta, 0.0, 0.0, amax)]
    if cruise > 0:
        pieces.append(Piece(t0 + ta, cruise, q0, delta, s_acc, vmax, 0.0))
    pieces.append(Piece(t0 + ta + cruise, ta, q0, delta, 1.0 - s_acc, vmax, -amax))
    return pieces


class Trajectory:
    """A joint trajectory made of :class:`Piece` s; before the first piece and after the last it rests
    at the first and last position. ``limits`` are those it was parameterised with."""

    def __init__(self, pieces: list[Piece], rest: np.ndarray, limits: Limits, t_start: float):
        self.pieces = pieces
        self.rest_start = np.asarray(rest, float) if not pieces else pieces[0].origin + pieces[0].delta * pieces[0].s0
        self.limits = limits
        self.t_start = t_start
        self._t0 = np.array([p.t0 for p in pieces])

    @classmethod
    def from_path(cls, path: np.ndarray, limits: Limits, t_start: float = 0.0) -> "Trajectory":
        """Follow ``path`` (L, dof) rad from rest at ``t_start`` (s), stopping at every waypoint."""
        path = np.atleast_2d(np.asarray(path, float))
        pieces: list[Piece] = []
        t = t_start
        for q0, q1 in zip(path[:-1], path[1:]):
            seg = segment_pieces(q0, q1, limits, t)
            pieces += seg
            t = seg[-1].t1 if seg else t
        return cls(pieces, path[0], limits, t_start)

    @property
    def t_end(self) -> float:
        """When the last piece ends (s): the robot rests from then on."""
        return self.pieces[-1].t1 if self.pieces else self.t_start

    @property
    def final(self) -> np.ndarray:
        """The configuration the trajectory ends at (rad), (dof,)."""
        if not self.pieces:
            return self.rest_start.copy()
        p = self.pieces[-1]
        return p.origin + p.delta * p.s(p.duration)

    def _piece(self, t: float) -> tuple[Piece | None, float]:
        i = int(np.searchsorted(self._t0, t, side="right")) - 1
        if i < 0 or not self.pieces:
            return None, 0.0
        p = self.pieces[i]
        return p, min(t - p.t0, p.duration)

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position (rad), velocity (rad/s) and acceleration (rad/s^2) at time ``t`` (s), each (dof,)."""
        p, tau = self._piece(t)
        if p is None:
            zero = np.zeros_like(self.rest_start)
            return self.rest_start.copy(), zero, zero
        if t >= p.t1:  # resting after the last piece
            zero = np.zeros_like(p.delta)
            return p.origin + p.delta * p.s(p.duration), zero, zero
        return p.origin + p.delta * p.s(tau), p.delta * p.sd(tau), p.delta * p.a

    def position(self, t: float) -> np.ndarray:
        return self.state(t)[0]

    def positions(self, times: np.ndarray) -> np.ndarray:
        """Positions (N, dof) rad at ``times`` (N,) s."""
        return np.array([self.position(t) for t in np.asarray(times, float)])

    def remaining_path(self, t: float) -> np.ndarray:
        """The geometric path still ahead at ``t``: the current position, then every waypoint to come, (L, dof)."""
        pts = [self.position(t)]
        for p in self.pieces:
            if p.t1 > t and p.a < 0:  # a decelerating piece ends at a waypoint (or a braking stop)
                pts.append(p.origin + p.delta * p.s(p.duration))
        return np.array(pts)

    def brake(self, t: float) -> "Trajectory":
        """This trajectory up to ``t``, then braking along the current segment at the path acceleration
        limit to rest (the first and only path-limited stop: never past the segment's end)."""
        kept = [p for p in self.pieces if p.t1 <= t]
        p, tau = self._piece(t)
        if p is None or t >= p.t1:
            return Trajectory(kept, self.position(t), self.limits, self.t_start)
        s, v = p.s(tau), p.sd(tau)
        kept.append(Piece(p.t0, tau, p.origin, p.delta, p.s0, p.v0, p.a))
        if v > 1e-12:
            amax = segment_rates(p.delta, self.limits)[1]
            kept.append(Piece(t, v / amax, p.origin, p.delta, s, v, -amax))
        return Trajectory(kept, self.position(t), self.limits, self.t_start)

    def then(self, other: "Trajectory") -> "Trajectory":
        """This trajectory, then ``other`` (which must start at rest where and after this one ends)."""
        return Trajectory(self.pieces + other.pieces, self.rest_start, self.limits, self.t_start)
