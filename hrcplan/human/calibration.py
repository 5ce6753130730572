"""Finite-sample split-conformal calibration of the predictor's uncertainty, per horizon step.

The nonconformity score of a calibration window at step m and joint j is |error| / u: the
distance (m) of the true joint from the MC mean over the combined uncertainty u (m). With n
calibration windows, the conformal quantile is the ceil((n + 1) * level)-th smallest score
(infinite when that rank exceeds n); a ball of radius q * u then holds the truth of a new,
exchangeable window with probability >= level (Vovk et al.; Lei et al. 2018, "Distribution-free
predictive inference for regression"). Windows cut from one trajectory are not independent, so
the guarantee holds for trajectories drawn like the calibration split's; coverage on the test
split is reported beside it.
"""

from __future__ import annotations

import math

import numpy as np

SCORE_FLOOR_M = 1e-9


def conformal_quantile(scores: np.ndarray, level: float) -> np.ndarray:
    """The finite-sample conformal quantile over axis 0 of ``scores`` (n, ...) at ``level`` in (0, 1)."""
    scores = np.asarray(scores, dtype=float)
    if not 0.0 < level < 1.0:
        raise ValueError(f"level must lie in (0, 1), got {level}")
    n = len(scores)
    rank = math.ceil((n + 1) * level)  # 1-based
    if rank > n:
        return np.full(scores.shape[1:], np.inf)
    return np.sort(scores, axis=0)[rank - 1]


def scores(error_m: np.ndarray, uncertainty_m: np.ndarray) -> np.ndarray:
    """|error| / u, elementwise, for errors and uncertainties of one shape (m)."""
    return np.asarray(error_m, float) / np.maximum(np.asarray(uncertainty_m, float), SCORE_FLOOR_M)


def calibrate(error_m: np.ndarray, uncertainty_m: np.ndarray, level: float = 0.95) -> np.ndarray:
    """Per step and joint quantiles (M, 3) from calibration errors and uncertainties (n, M, 3), m."""
    return conformal_quantile(scores(error_m, uncertainty_m), level)


def coverage(error_m: np.ndarray, radius_m: np.ndarray) -> np.ndarray:
    """Share of windows (axis 0) whose error is within the radius, per remaining index."""
    return (np.asarray(error_m) <= np.asarray(radius_m)).mean(axis=0)


def calibrate_by_group(error_m: np.ndarray, uncertainty_m: np.ndarray, groups: np.ndarray, names: tuple[str, ...],
                       level: float = 0.95) -> tuple[dict[str, np.ndarray], list[str]]:
    """Group-conditional (Mondrian) split conformal: per group, step and joint quantiles (M, 3).

    ``groups`` (n,) gives each calibration window's group, one of ``names``. Each group's
    quantile is :func:`conformal_quantile` of its own windows' scores, so a new window of that
    group is covered with probability >= ``level`` (Vovk 2012, "Conditional validity of inductive
    conformal predictors"). A group too small for a finite quantile (fewer than
    ceil(level / (1 - level)) windows) takes the pooled quantile instead and is listed in the
    second return value.
    """
    groups = np.asarray(groups)
    pooled = calibrate(error_m, uncertainty_m, level)
    out, fallback = {}, []
    for name in names:
        member = groups == name
        q = calibrate(np.asarray(error_m)[member], np.asarray(uncertainty_m)[member], level) if member.any() else None
        if q is None or not np.isfinite(q).all():
            q = pooled
            fallback.append(name)
        out[name] = q
    return out, fallback
