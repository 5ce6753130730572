"""The graph planner's time limit, and the world's checks made to respect it.

Every phase of the planner asks one :class:`Deadline`. :class:`TimedValidity` wraps the problem's
validity so that no check runs on past it: motions and paths are checked in small batches (spread
first, as the core does) with the deadline asked between batches, and a check the time ran out on
answers False, "not proven valid". With the person's predicted arm a sample costs milliseconds, so
one long motion at the core's fine step would otherwise take seconds.
"""

from __future__ import annotations

import time
from typing import Callable

import numpy as np

from hrcplan.collision import CollisionChecker, spread_batches
from hrcplan.planning import Validity

MAX_BATCH = 32  # the most samples checked in one call between two looks at the clock


class Deadline:
    """``seconds`` from now on ``clock`` (default ``time.perf_counter``), remembering whether it stopped
    the planner and in which phase (:meth:`enter` names the phase running)."""

    def __init__(self, seconds: float, clock: Callable[[], float] = time.perf_counter):
        self.clock = clock
        self.at = clock() + seconds
        self.reached = False
        self.phase: str | None = None
        self.reached_in: str | None = None

    def enter(self, phase: str) -> None:
        """Name the phase now running (reported as ``reached_in`` if the time runs out in it)."""
        self.phase = phase

    def remaining(self) -> float:
        """Seconds left (negative once past)."""
        return self.at - self.clock()

    def passed(self, within: float = 0.0) -> bool:
        """Whether the time limit is up, or fewer than ``within`` s are left (and if so, remember that
        and the phase it stopped)."""
        if not self.reached and self.clock() >= self.at - within:
            self.reached, self.reached_in = True, self.phase
        return self.reached


class TimedValidity:
    """The problem's :class:`~hrcplan.planning.Validity` (same answers) that stops at ``deadline``:
    past it every state, motion or path check answers False (not proven valid).

    Motion answers are remembered (endpoints and resolution exactly as asked), so a motion asked
    again (a contraction's motions re-checked by repair, the tips that did not move) costs no
    samples; an answer the deadline cut short is not remembered. ``motions_checked`` and
    ``motions_remembered`` count the motions checked and those answered from memory."""

    def __init__(self, validity: Validity, deadline: Deadline):
        self.validity, self.deadline = validity, deadline
        self._motions: dict[tuple[bytes, bytes, float], bool] = {}
        self.motions_checked = 0
        self.motions_remembered = 0

    def valid_batch(self, qs: np.ndarray) -> np.ndarray:
        """Flags (N,) for the rows of ``qs`` (N, dof) rad, checked MAX_BATCH at a time; False from
        where the time ran out."""
        qs = np.atleast_2d(np.asarray(qs, float))
        ok = np.zeros(len(qs), dtype=bool)
        for start in range(0, len(qs), MAX_BATCH):
            if self.deadline.passed():
                break
            ok[start:start + MAX_BATCH] = self.validity.valid_batch(qs[start:start + MAX_BATCH])
        return ok

    def motion_valid(self, q0: np.ndarray, q1: np.ndarray, resolution_rad: float) -> bool:
        """The straight motion q0 -> q1 at ``resolution_rad``, checked spread first like the core's
        (batches of FIRST_BATCH, growing BATCH_GROWTH times but at most MAX_BATCH); False at the first
        invalid batch or when the deadline passes before every sample was checked."""
        if self.deadline.passed():  # asked first, as before every batch: it records that the time ran out
            return False
        q0, q1 = np.asarray(q0, float), np.asarray(q1, float)
        key = (q0.tobytes(), q1.tobytes(), float(resolution_rad))
        known = self._motions.get(key)
        if known is not None:
            self.motions_remembered += 1
            return known
        self.motions_checked += 1
        qs = CollisionChecker.interpolate(q0, q1, resolution_rad)
        ok = all(not self.deadline.passed() and self.validity.all_valid(qs[batch])
                 for batch in spread_batches(len(qs), MAX_BATCH))
        if ok or not self.deadline.reached:
            self._motions[key] = ok
        return ok

    def first_invalid(self, path: np.ndarray, resolution_rad: float) -> int | None:
        """Index of the first segment of ``path`` (L, dof) not proven valid in time, or None."""
        for i in range(len(path) - 1):
            if not self.motion_valid(path[i], path[i + 1], resolution_rad):
                return i
        return None
