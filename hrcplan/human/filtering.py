"""Cleaning an observed arm motion before prediction: spike removal, then lag-free smoothing.

Real captures jitter (camera skeletons, ~1 cm) and drop markers (a joint jumps for a frame or
three, or to the origin). :func:`clean_observation` applies, per coordinate,

1. a Hampel filter (window 7 frames): a sample further than max(3 scaled MADs, 2 cm) from the
   window's median is replaced by that median — isolated spikes of up to 3 frames vanish;
2. a quadratic Savitzky-Golay smoother (window 9 frames, 0.36 s at 25 Hz) whose windows shift
   inwards at the ends, so the last observed frame — the current pose — is smoothed without lag
   for motions of constant acceleration.

The predictor is trained on observations that went through this same function (after noise,
spike and capture-rate augmentation), so training and inference see the same kind of input.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

HAMPEL_HALF = 3
HAMPEL_SIGMAS = 3.0
HAMPEL_FLOOR_M = 0.02
SMOOTH_HALF = 4
SMOOTH_DEGREE = 2


@lru_cache(maxsize=8)
def smoothing_matrix(n: int, half: int = SMOOTH_HALF, degree: int = SMOOTH_DEGREE) -> np.ndarray:
    """The (n, n) linear Savitzky-Golay operator; windows are shifted inwards at the ends."""
    width = min(2 * half + 1, n)
    out = np.zeros((n, n))
    for i in range(n):
        lo = min(max(i - half, 0), n - width)
        t = np.arange(lo, lo + width) - i
        vander = np.vander(t, min(degree, width - 1) + 1, increasing=True)
        out[i, lo:lo + width] = np.linalg.pinv(vander)[0]  # the fitted polynomial's value at t = 0
    return out


def hampel(x: np.ndarray, half: int = HAMPEL_HALF) -> np.ndarray:
    """Replace outliers along axis -2 of ``x`` (..., T, C) by their window median.

    The ends are padded by reflection (not by repeating the end sample), so a spike in the last frame
    — the current pose — is judged against the frames before it, not against copies of itself."""
    pad = [(0, 0)] * (x.ndim - 2) + [(half, half), (0, 0)]
    mode = "reflect" if x.shape[-2] > half else "edge"
    windows = np.lib.stride_tricks.sliding_window_view(np.pad(x, pad, mode=mode), 2 * half + 1, axis=-2)
    med = np.median(windows, axis=-1)
    mad = np.median(np.abs(windows - med[..., None]), axis=-1)
    threshold = np.maximum(HAMPEL_SIGMAS * 1.4826 * mad, HAMPEL_FLOOR_M)
    return np.where(np.abs(x - med) > threshold, med, x)


def clean_observation(joints: np.ndarray) -> np.ndarray:
    """Despiked and smoothed joints: (..., T, 3, 3) -> (..., T, 3, 3), m."""
    joints = np.asarray(joints, dtype=float)
    flat = joints.reshape(*joints.shape[:-2], 9)
    flat = smoothing_matrix(flat.shape[-2]) @ hampel(flat)
    return flat.reshape(joints.shape)
