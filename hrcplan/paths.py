"""Operations on joint-space paths (L, dof) in rad that every planner and dataset may use."""

from __future__ import annotations

import time

import numpy as np

from typing import Protocol

from hrcplan.collision import CollisionChecker


class MotionCheck(Protocol):
    """Anything that checks straight motions: the core's checker or a planner's Validity."""

    def motion_valid(self, q0: np.ndarray, q1: np.ndarray, resolution_rad: float) -> bool: ...


def contract(path: np.ndarray, checker: MotionCheck, resolution_rad: float,
             deadline: float | None = None) -> np.ndarray:
    """Lazy state contraction: from each kept waypoint, jump to the farthest later waypoint that it
    connects to in a straight, valid motion; the waypoints skipped are dropped. (L', dof), L' <= L.
    Past ``deadline`` (a ``time.perf_counter()`` value) the remaining waypoints are kept as they are."""
    path = np.atleast_2d(np.asarray(path, float))
    kept = [0]
    while kept[-1] < len(path) - 1:
        i = kept[-1]
        if deadline is not None and time.perf_counter() > deadline:
            return path[kept + list(range(i + 1, len(path)))]
        nxt = i + 1
        for j in range(len(path) - 1, i + 1, -1):
            if checker.motion_valid(path[i], path[j], resolution_rad):
                nxt = j
                break
        kept.append(nxt)
    return path[kept]


def shortcut(path: np.ndarray, checker: MotionCheck, resolution_rad: float, rng: np.random.Generator,
             attempts: int = 100, deadline: float | None = None) -> np.ndarray:
    """Random shortcutting: join two random points on the path (anywhere along its segments) by a
    straight motion where that motion is valid, ``attempts`` times (fewer if ``deadline``, a
    ``time.perf_counter()`` value, passes first), then contract."""
    path = np.atleast_2d(np.asarray(path, float))
    for _ in range(attempts):
        if len(path) < 3 or (deadline is not None and time.perf_counter() > deadline):
            break
        seg_len = np.linalg.norm(np.diff(path, axis=0), axis=1)
        cum = np.concatenate([[0.0], np.cumsum(seg_len)])
        if cum[-1] <= 0:
            break
        s0, s1 = np.sort(rng.uniform(0, cum[-1], 2))
        i0, i1 = np.searchsorted(cum, [s0, s1], side="right") - 1
        if i0 == i1:
            continue
        p0 = path[i0] + (path[i0 + 1] - path[i0]) * (s0 - cum[i0]) / max(seg_len[i0], 1e-12)
        p1 = path[i1] + (path[i1 + 1] - path[i1]) * (s1 - cum[i1]) / max(seg_len[i1], 1e-12)
        if checker.motion_valid(p0, p1, resolution_rad):
            path = np.vstack([path[: i0 + 1], p0, p1, path[i1 + 1:]])
    return contract(path, checker, resolution_rad, deadline)


def resample(path: np.ndarray, step: float) -> np.ndarray:
    """Waypoints along ``path`` no farther apart than ``step`` rad in any joint, the original
    corners kept, every segment cut into equal pieces: (L', dof)."""
    return CollisionChecker.densify(path, step)
