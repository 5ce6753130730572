"""Space-time collision checks: a timed robot trajectory against the arm where a forecast puts it then.

An :class:`ArmForecast` is one pose per step ahead of a time origin (the arm now, then the predicted
steps, or just the arm now), each capsule widened by the prediction's calibrated radius; beyond its
last step the arm is taken to stay there. A robot sample at time tau is checked against every step
within ``window_s`` of tau (the last step for every tau after it): with the window at least one
step, the two steps around tau are both checked, so an arm moving between them stays inside their
capsules up to half its travel per step (3 cm at 1.5 m/s and 25 Hz), which the safety margin covers.

Checks are batched: the samples are grouped in bins of a few steps, one arm-only checker per bin
(built once, on first use) holds the capsules of the steps any of its samples may meet, and each
bin's samples are checked in one batched call. Obstacles, self-collision and joint limits do not
depend on time: check them with the scene's checker.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrcplan.collision import CollisionChecker, HumanArm
from hrcplan.robot import Robot

BIN_STEPS = 5  # robot samples are grouped by 5 forecast steps (0.2 s at 25 Hz) per checker


@dataclass(frozen=True)
class ArmForecast:
    """The arm from time ``t0`` (s): ``joints`` (S, 3, 3) m at ``t0 + times_s`` ((S,) s, increasing, the
    first 0), real capsule ``radii`` (upper arm, forearm) m, the safety ``margin`` (m) and ``widen``
    (S, 2) m: each step's further widening of the two capsules (the calibrated prediction radius)."""

    t0: float
    times_s: np.ndarray
    joints: np.ndarray
    radii: tuple[float, float]
    margin: float
    widen: np.ndarray

    @property
    def t_last(self) -> float:
        """The time (s) of the last step: the arm holds that pose from then on."""
        return self.t0 + float(self.times_s[-1])

    def arm(self, steps: np.ndarray | None = None, padding: float = 0.0) -> HumanArm:
        """The capsules of ``steps`` (default all) as one HumanArm (one sample), margin + ``padding`` m."""
        steps = np.arange(len(self.times_s)) if steps is None else np.asarray(steps, int)
        return HumanArm(self.joints[steps][None], self.radii, self.margin + padding, self.times_s[steps],
                        self.widen[steps])

    def steps_between(self, t_from: float, t_to: float) -> np.ndarray:
        """Indices of the steps whose time is in [t_from, t_to] (s), and the last step if t_to is past it."""
        t = self.t0 + self.times_s
        sel = (t >= t_from - 1e-9) & (t <= t_to + 1e-9)
        sel[-1] |= t_to >= t[-1]
        return np.flatnonzero(sel)


class SpaceTimeChecker:
    """Checks timed robot configurations against a forecast arm (see the module docstring).

    Parameters
    ----------
    robot : Robot
    forecast : ArmForecast
    window_s : a sample at tau meets the steps within this many seconds of tau
    padding : m added to every capsule beyond the forecast's margin
    """

    def __init__(self, robot: Robot, forecast: ArmForecast, window_s: float, padding: float = 0.0):
        self.robot, self.forecast, self.window_s, self.padding = robot, forecast, float(window_s), float(padding)
        step = float(np.median(np.diff(forecast.times_s))) if len(forecast.times_s) > 1 else 1.0
        self._bin_s = BIN_STEPS * step
        self._bins = int(np.ceil((forecast.t_last - forecast.t0) / self._bin_s)) if len(forecast.times_s) > 1 else 0
        self._checkers: dict[int, CollisionChecker] = {}

    def _bin(self, times: np.ndarray) -> np.ndarray:
        """Bin of each time (N,): 0.._bins - 1 inside the forecast, _bins past its last step + window."""
        rel = (np.asarray(times, float) - self.forecast.t0) / self._bin_s
        b = np.clip(np.floor(rel), 0, self._bins).astype(int)
        b[np.asarray(times) > self.forecast.t_last + self.window_s] = self._bins
        return b

    def _checker(self, b: int) -> CollisionChecker:
        if b not in self._checkers:
            fc = self.forecast
            if b >= self._bins:
                lo, hi = fc.t_last - self.window_s, np.inf
            else:
                lo = fc.t0 + b * self._bin_s - self.window_s
                hi = fc.t0 + (b + 1) * self._bin_s + self.window_s
            steps = fc.steps_between(lo, hi)
            self._checkers[b] = CollisionChecker(self.robot, [], fc.arm(steps, self.padding), self_collision=False,
                                                 threads=1)
        return self._checkers[b]

    def collides(self, times: np.ndarray, qs: np.ndarray) -> np.ndarray:
        """Flags (N,): the robot at ``qs[i]`` (rad) at ``times[i]`` (s) meets the arm there."""
        times, qs = np.asarray(times, float), np.atleast_2d(np.asarray(qs, float))
        out = np.zeros(len(times), bool)
        bins = self._bin(times)
        for b in np.unique(bins):
            sel = bins == b
            out[sel] = self._checker(int(b)).check_batch(qs[sel])
        return out

    def first_collision(self, times: np.ndarray, qs: np.ndarray) -> int | None:
        """Index of the first sample that meets the arm, or None; bins are checked in time order, so a
        collision early on costs only the bins up to it."""
        times, qs = np.asarray(times, float), np.atleast_2d(np.asarray(qs, float))
        bins = self._bin(times)
        for b in np.unique(bins):
            idx = np.flatnonzero(bins == b)
            hit = self._checker(int(b)).check_batch(qs[idx])
            if hit.any():
                return int(idx[np.argmax(hit)])
        return None

    def checked_until(self, t_end: float, period: float) -> float:
        """How far (s) to sample a trajectory ending at ``t_end`` so that its rest there is checked
        against every step to come (one period past the last step)."""
        return max(t_end, self.forecast.t_last + period)
