"""Arm kinematics: joint positions <-> bone unit vectors, anthropometric lengths, arm capsules.

Joint arrays are ``(..., 3, 3)``: (shoulder, elbow, wrist) x (x, y, z), metres, world frame.
Bone vectors are ``(..., 6)``: the upper-arm unit vector (shoulder -> elbow) then the forearm
unit vector (elbow -> wrist), the paper's x = (phi1, phi2).
"""

from __future__ import annotations

import numpy as np

SHOULDER, ELBOW, WRIST = 0, 1, 2
_EPS = 1e-12


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), _EPS)


def bone_lengths(joints: np.ndarray) -> np.ndarray:
    """Upper-arm and forearm lengths (m) of ``joints`` (..., 3, 3) -> (..., 2)."""
    joints = np.asarray(joints, dtype=float)
    return np.linalg.norm(np.diff(joints, axis=-2), axis=-1)


def bone_vectors(joints: np.ndarray) -> np.ndarray:
    """Bone unit vectors of ``joints`` (..., 3, 3) -> (..., 6): upper arm then forearm."""
    joints = np.asarray(joints, dtype=float)
    bones = _unit(np.diff(joints, axis=-2))  # (..., 2, 3)
    return bones.reshape(*bones.shape[:-2], 6)


def reconstruct(shoulder: np.ndarray, bones: np.ndarray, upper_arm_length: float,
                forearm_length: float) -> np.ndarray:
    """Joint positions (..., 3, 3) from the shoulder (..., 3) and bone vectors (..., 6).

    The bone vectors are renormalised first, so the bone lengths are exactly the given
    lengths (m) whatever a predictor returned. ``shoulder`` broadcasts against ``bones``.
    """
    bones = np.asarray(bones, dtype=float)
    phi = _unit(bones.reshape(*bones.shape[:-1], 2, 3))
    shoulder = np.broadcast_to(np.asarray(shoulder, dtype=float), phi.shape[:-2] + (3,))
    elbow = shoulder + upper_arm_length * phi[..., 0, :]
    wrist = elbow + forearm_length * phi[..., 1, :]
    return np.stack([shoulder, elbow, wrist], axis=-2)


def measure_lengths(joints: np.ndarray) -> tuple[float, float]:
    """Upper-arm and forearm lengths (m): the medians over all frames of ``joints`` (..., 3, 3)."""
    lengths = bone_lengths(joints).reshape(-1, 2)
    upper, fore = np.median(lengths, axis=0)
    return float(upper), float(fore)


def arm_segments(joints: np.ndarray, upper_radius: float, forearm_radius: float,
                 margin: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Capsules of the arm for collision checks.

    Returns the endpoints ``(..., 2, 2, 3)`` (segment: upper arm, forearm; end: proximal, distal;
    xyz in m) and the radii ``(2,)`` in m, each including the safety ``margin``.
    """
    joints = np.asarray(joints, dtype=float)
    ends = np.stack([joints[..., SHOULDER:ELBOW + 1, :], joints[..., ELBOW:WRIST + 1, :]], axis=-3)
    radii = np.array([upper_radius, forearm_radius], dtype=float) + margin
    return ends, radii


# ---- the heading-free frame --------------------------------------------------------------------

def rot_z(angle: np.ndarray) -> np.ndarray:
    """Rotations about the vertical (z) by ``angle`` (...,) rad -> (..., 3, 3)."""
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    rot = np.zeros(angle.shape + (3, 3))
    rot[..., 0, 0], rot[..., 0, 1], rot[..., 1, 0], rot[..., 1, 1], rot[..., 2, 2] = c, -s, s, c, 1.0
    return rot


def body_frame(observed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A frame computed from an observation itself: origin (..., 3) m and heading (...,) rad.

    ``observed`` (..., N, 3, 3). The origin is the mean shoulder position; the heading is the
    direction, about the vertical, of the mean horizontal arm vector (elbow + wrist relative to the
    shoulder). Both move exactly with the observation: translating it moves the origin by the same
    amount; rotating it about a vertical axis rotates the origin and adds the angle to the heading.
    """
    observed = np.asarray(observed, dtype=float)
    origin = observed[..., :, SHOULDER, :].mean(axis=-2)
    arm = (observed[..., :, ELBOW, :] + observed[..., :, WRIST, :] - 2 * observed[..., :, SHOULDER, :]).mean(axis=-2)
    return origin, np.arctan2(arm[..., 1], arm[..., 0])


def to_frame(joints: np.ndarray, origin: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """World points ``joints`` (B, ..., 3) into the frame (origin (B, 3), heading (B,)) of each batch item."""
    joints = np.asarray(joints, dtype=float)
    o = np.reshape(origin, (len(joints),) + (1,) * (joints.ndim - 2) + (3,))
    return np.einsum("b...j,bji->b...i", joints - o, rot_z(heading))  # R^T (x - o)


def from_frame(points: np.ndarray, origin: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """Inverse of :func:`to_frame`: frame points (B, ..., 3) back to the world."""
    points = np.asarray(points, dtype=float)
    o = np.reshape(origin, (len(points),) + (1,) * (points.ndim - 2) + (3,))
    return np.einsum("b...j,bij->b...i", points, rot_z(heading)) + o
