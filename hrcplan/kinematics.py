"""Forward kinematics of many configurations at once, in NumPy.

Pinocchio computes one configuration per call; a batch of N configurations through Python costs N
calls. :class:`BatchedKinematics` runs the same recursion (``oMi[j] = oMi[parent] * jointPlacement[j] *
joint motion(q)``) with every configuration of the batch in one array operation per joint, for the
joint types a fixed-base arm has: revolute and prismatic about the x, y or z axis or an unaligned one.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

_AXES = {"X": np.array([1.0, 0.0, 0.0]), "Y": np.array([0.0, 1.0, 0.0]), "Z": np.array([0.0, 0.0, 1.0])}


def _joint_axis(joint) -> tuple[str, np.ndarray] | None:
    """("R" or "P", unit axis (3,)) of a one-value revolute or prismatic joint model, else None."""
    name = joint.shortname()
    for kind, prefix in (("R", "JointModelR"), ("P", "JointModelP")):
        if name in (prefix + "X", prefix + "Y", prefix + "Z"):
            return kind, _AXES[name[-1]]
    if name in ("JointModelRevoluteUnaligned", "JointModelPrismaticUnaligned"):
        axis = np.asarray(joint.extract().axis, dtype=float)
        return ("R" if name.startswith("JointModelR") else "P"), axis / np.linalg.norm(axis)
    return None


class BatchedKinematics:
    """The joint placements of a Pinocchio model for a batch of configurations.

    Parameters
    ----------
    model : a model whose joints are all one-value revolute or prismatic joints (see
        :meth:`supports`); its joint placements are read at construction.
    """

    def __init__(self, model: pin.Model):
        if not self.supports(model):
            raise ValueError("only one-value revolute and prismatic joints are supported")
        self.njoints = model.njoints
        self.parents = [int(p) for p in model.parents]
        self.idx_q = [int(model.joints[j].idx_q) for j in range(model.njoints)]
        self.kinds, self.axes = [""], [np.zeros(3)]
        for j in range(1, model.njoints):
            kind, axis = _joint_axis(model.joints[j])
            self.kinds.append(kind)
            self.axes.append(axis)
        self.rotations = [np.ascontiguousarray(model.jointPlacements[j].rotation, dtype=float) for j in range(model.njoints)]
        self.translations = [np.asarray(model.jointPlacements[j].translation, float) for j in range(model.njoints)]
        # the two other axes (u, v), in cyclic order after the axis, of a joint about x, y or z (else None)
        self.aligned = [((int(np.argmax(a)) + 1) % 3, (int(np.argmax(a)) + 2) % 3)
                        if np.count_nonzero(a) == 1 and a.max() == 1.0 else None for a in self.axes]
        self.cross = [np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]) for a in self.axes]

    @staticmethod
    def supports(model: pin.Model) -> bool:
        """Whether every joint of ``model`` is one this class can move."""
        return all(_joint_axis(model.joints[j]) is not None for j in range(1, model.njoints))

    def placements(self, qs: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
        """World placements of every joint frame (joint 0 is the universe).

        Parameters
        ----------
        qs : (N, nq) configurations (rad for revolute joints, m for prismatic ones)

        Returns
        -------
        rotations, a list over the joints of (N, 3, 3), and translations, a list of (N, 3) (m):
        ``data.oMi[j]`` of every configuration. Each joint costs two matrix products of shape
        (3 N, 3) x (3, 3) or (3,) and a few element-wise operations (no per-configuration products).
        """
        qs = np.atleast_2d(np.asarray(qs, dtype=float))
        n = len(qs)
        rot, trans = [np.broadcast_to(np.eye(3), (n, 3, 3))], [np.zeros((n, 3))]
        for j in range(1, self.njoints):
            parent, q = self.parents[j], qs[:, self.idx_q[j]]
            if parent:  # parent * fixed placement
                flat = rot[parent].reshape(3 * n, 3)
                base = (flat @ self.rotations[j]).reshape(n, 3, 3)
                trans_j = trans[parent] + (flat @ self.translations[j]).reshape(n, 3)
            else:
                base = np.repeat(self.rotations[j][None], n, axis=0)
                trans_j = np.repeat(self.translations[j][None], n, axis=0)
            if self.kinds[j] == "R" and self.aligned[j] is not None:  # mix two columns
                u, v = self.aligned[j]
                c, s = np.cos(q)[:, None], np.sin(q)[:, None]
                col_u, col_v = base[:, :, u].copy(), base[:, :, v]
                base[:, :, u] = c * col_u + s * col_v
                base[:, :, v] = c * col_v - s * col_u
            elif self.kinds[j] == "R":  # base * (I + sin K + (1 - cos) K^2), K the axis' cross-product matrix
                flat_base, k = base.reshape(3 * n, 3), self.cross[j]
                base = base + np.sin(q)[:, None, None] * (flat_base @ k).reshape(n, 3, 3) \
                    + (1.0 - np.cos(q))[:, None, None] * (flat_base @ (k @ k)).reshape(n, 3, 3)
            else:
                trans_j = trans_j + (base.reshape(3 * n, 3) @ self.axes[j]).reshape(n, 3) * q[:, None]
            rot.append(base)
            trans.append(trans_j)
        return rot, trans
