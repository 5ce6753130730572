"""Space-time collision checks: a timed robot trajectory against the arm where a forecast puts it then.

An :class:`ArmForecast` is one pose per step ahead of a time origin (the arm now, then the predicted
steps, or just the arm now), each capsule widened by the prediction's calibrated radius. The
current pose holds for ever; a prediction says nothing past its horizon, which recedes each cycle
(whatever comes into it is checked then, 2 s ahead). A robot sample at time tau is checked against
every step within ``window_s`` of tau (a held pose for every tau after it): with the window at least one
step, the two steps around tau are both checked, so an arm moving between them stays inside their
capsules up to half its travel per step (3 cm at 1.5 m/s and 25 Hz), which the safety margin covers.

The check of many (sample, capsule) pairs is batched: :class:`LinkCapsuleCheck` bounds every moving
robot link by a sphere (its convex hull's bounding box), keeps the pairs whose sphere reaches the
capsule (vectorised, one NumPy pass for all samples) and runs Coal's exact narrow phase (GJK) on
those only — the links' convex hulls and the capsule placement of :class:`hrcplan.collision.CollisionChecker`,
with the answers of its hull checks (tested): a hull contains its mesh, so this is conservative. Obstacles, self-collision and joint limits do not depend on time:
check them with the scene's checker.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import coal
import numpy as np
import pinocchio as pin

from hrcplan.collision import HumanArm, segment_placement
from hrcplan.robot import Robot


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance (m) from points ``p`` (..., 3) to segments a -> b (..., 3), broadcasting."""
    ab = b - a
    t = np.clip(np.sum((p - a) * ab, -1) / np.maximum(np.sum(ab * ab, -1), 1e-12), 0.0, 1.0)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


class LinkCapsuleCheck:
    """Exact collision checks of the robot's moving links against capsules given per sample.

    Capsules are (C, 2, 3) segment ends (m) with radii (C,) m; ``mask`` (N, C) says which capsules
    each robot configuration (row of ``qs`` (N, dof)) meets.
    """

    def __init__(self, robot: Robot):
        self.robot = robot
        self.model, self.data = robot.model, robot.model.createData()
        self.geom = robot.collision_model
        self.gdata = self.geom.createData()
        self.links = [i for i, go in enumerate(self.geom.geometryObjects) if go.parentJoint != 0]
        centres, radii = [], []
        for i in self.links:
            shape = self.geom.geometryObjects[i].geometry
            shape.computeLocalAABB()
            box = shape.aabb_local
            centres.append(np.asarray(box.center()))
            radii.append(0.5 * float(np.linalg.norm(np.asarray(box.max_) - np.asarray(box.min_))))
        self.centres, self.radii = np.array(centres), np.array(radii)
        self._request = coal.CollisionRequest()

    def placements(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World rotations (N, L, 3, 3) and translations (N, L, 3) of the moving links at ``qs``."""
        rot = np.empty((len(qs), len(self.links), 3, 3))
        pos = np.empty((len(qs), len(self.links), 3))
        for n, q in enumerate(qs):
            pin.framesForwardKinematics(self.model, self.data, q)
            pin.updateGeometryPlacements(self.model, self.data, self.geom, self.gdata)
            for j, i in enumerate(self.links):
                m = self.gdata.oMg[i]
                rot[n, j], pos[n, j] = m.rotation, m.translation
        return rot, pos

    def collides(self, qs: np.ndarray, ends: np.ndarray, radii: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """Flags (N,): configuration n meets a capsule c with ``mask[n, c]``."""
        qs = np.atleast_2d(np.asarray(qs, float))
        out = np.zeros(len(qs), bool)
        if not len(qs) or not len(ends) or not mask.any():
            return out
        rows = np.flatnonzero(mask.any(axis=1))
        rot, pos = self.placements(qs[rows])
        centres = np.einsum("nlij,lj->nli", rot, self.centres) + pos  # (R, L, 3)
        pn, pc = np.nonzero(mask[rows])  # the (sample, capsule) pairs to check
        d = _segment_distance(centres[pn], ends[pc, None, 0], ends[pc, None, 1])  # (P, L)
        pair, link = np.nonzero(d <= self.radii[None, :] + radii[pc, None])
        shapes, tfs = {}, {}
        result = coal.CollisionResult()
        for p, lk in zip(pair, link):
            n, c = pn[p], pc[p]
            if out[rows[n]]:
                continue
            if c not in shapes:
                e = ends[c]
                shapes[c] = coal.Capsule(float(radii[c]), max(float(np.linalg.norm(e[1] - e[0])), 1e-6))
                cap = segment_placement(e[0], e[1])
                tfs[c] = coal.Transform3s(cap.rotation, cap.translation)
            result.clear()
            go = self.geom.geometryObjects[self.links[lk]]
            if coal.collide(go.geometry, coal.Transform3s(rot[n, lk], pos[n, lk]), shapes[c], tfs[c],
                            self._request, result):
                out[rows[n]] = True
        return out

    def clearance(self, q: np.ndarray, ends: np.ndarray, radii: np.ndarray) -> float:
        """The smallest signed distance (m) between the links at ``q`` and the capsules (negative: overlap)."""
        rot, pos = self.placements(np.atleast_2d(q))
        request, result, best = coal.DistanceRequest(), coal.DistanceResult(), np.inf
        for e, r in zip(ends, radii):
            shape = coal.Capsule(float(r), max(float(np.linalg.norm(e[1] - e[0])), 1e-6))
            cap = segment_placement(e[0], e[1])
            tf = coal.Transform3s(cap.rotation, cap.translation)
            for j, i in enumerate(self.links):
                result.clear()
                best = min(best, coal.distance(self.geom.geometryObjects[i].geometry,
                                               coal.Transform3s(rot[0, j], pos[0, j]), shape, tf, request, result))
        return float(best)


@dataclass(frozen=True)
class ArmForecast:
    """The arm from time ``t0`` (s): ``joints`` (S, 3, 3) m at ``t0 + times_s`` ((S,) s, increasing, the
    first 0), real capsule ``radii`` (upper arm, forearm) m, the safety ``margin`` (m) and ``widen``
    (S, 2) m: each step's further widening of the two capsules (the calibrated prediction radius).
    ``holds``: the arm stays at its last step after it (the current pose, held), else nothing is
    known past the horizon (a prediction: the horizon recedes, and what comes into it is checked then)."""

    t0: float
    times_s: np.ndarray
    joints: np.ndarray
    radii: tuple[float, float]
    margin: float
    widen: np.ndarray
    holds: bool = True

    @property
    def t_last(self) -> float:
        """The time (s) of the last step: the arm holds that pose from then on."""
        return self.t0 + float(self.times_s[-1])

    def arm(self, steps: np.ndarray | None = None, padding: float = 0.0) -> HumanArm:
        """The capsules of ``steps`` (default all) as one HumanArm (one sample), margin + ``padding`` m."""
        steps = np.arange(len(self.times_s)) if steps is None else np.asarray(steps, int)
        return HumanArm(self.joints[steps][None], self.radii, self.margin + padding, self.times_s[steps],
                        self.widen[steps])

    def capsules(self, steps: np.ndarray | None = None, padding: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        """Segment ends (2S', 2, 3) m and radii (2S',) m of the upper arms then the forearms of ``steps``
        (default all), margin + ``padding`` and widening included."""
        steps = np.arange(len(self.times_s)) if steps is None else np.asarray(steps, int)
        j = self.joints[steps]
        radii = np.array(self.radii) + self.margin + padding + self.widen[steps]  # (S', 2)
        return np.concatenate([j[:, 0:2], j[:, 1:3]]), np.concatenate([radii[:, 0], radii[:, 1]])

    def until(self, ahead_s: float) -> "ArmForecast":
        """The forecast cut to its steps at most ``ahead_s`` (s) after its origin (step 0 always kept);
        a held pose keeps holding, a prediction's horizon ends there."""
        keep = max(1, int(np.searchsorted(self.times_s, ahead_s + 1e-9, side="right")))
        if keep == len(self.times_s):
            return self
        return replace(self, times_s=self.times_s[:keep], joints=self.joints[:keep], widen=self.widen[:keep])

    def widened_until(self, ahead_s: float) -> "ArmForecast":
        """The same poses, widened only at the steps at most ``ahead_s`` (s) after the origin (the mean
        arm with its real radii and the margin after them)."""
        widen = np.where((self.times_s <= ahead_s + 1e-9)[:, None], self.widen, 0.0)
        return replace(self, widen=widen)

    def unwidened(self) -> "ArmForecast":
        """The same poses with no widening: the mean arm with its real radii and the margin."""
        return replace(self, widen=np.zeros_like(self.widen))

    def bone_speeds(self) -> np.ndarray:
        """(S, 2) m/s: how fast each bone (upper arm, forearm) moves at each step — the faster of its two
        ends, by central differences over the steps (one-sided at the ends); zero for a single pose."""
        if len(self.times_s) < 2:
            return np.zeros((len(self.times_s), 2))
        speed = np.linalg.norm(np.gradient(self.joints, self.times_s, axis=0), axis=-1)  # (S, 3) joints
        return np.stack([speed[:, :2].max(1), speed[:, 1:].max(1)], axis=1)

    def speed_clearance(self, reaction_s: float, spread: float, widened_s: float = 0.0) -> "ArmForecast":
        """The mean arm (no calibrated widening), each bone at step tau widened by
        ``v(tau) * (reaction_s + spread * tau)`` m: what a speed and separation monitor would ask of a
        robot beside an arm moving at its predicted speed v (m/s) — the distance it covers while the
        robot reacts and stops (``reaction_s``, s) — plus a share ``spread`` of its predicted travel to
        tau, the prediction's error growing with speed and horizon — and at least the calibrated widening
        over the first ``widened_s`` (s). A still arm is not widened beyond that."""
        widen = self.bone_speeds() * (float(reaction_s) + float(spread) * self.times_s[:, None])
        return replace(self, widen=np.maximum(widen, self.widened_until(widened_s).widen))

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
    robot : Robot, or a :class:`LinkCapsuleCheck` of it to share
    forecast : ArmForecast
    window_s : a sample at tau meets the steps within this many seconds of tau
    padding : m added to every capsule beyond the forecast's margin
    """

    def __init__(self, robot: Robot | LinkCapsuleCheck, forecast: ArmForecast, window_s: float, padding: float = 0.0):
        self.links = robot if isinstance(robot, LinkCapsuleCheck) else LinkCapsuleCheck(robot)
        self.forecast, self.window_s, self.padding = forecast, float(window_s), float(padding)
        self.ends, self.cap_radii = forecast.capsules(padding=padding)  # (2S, 2, 3), (2S,)
        self.step_times = forecast.t0 + forecast.times_s

    def mask(self, times: np.ndarray) -> np.ndarray:
        """(N, 2S): which capsules a sample at each of ``times`` (N,) s meets."""
        t = np.asarray(times, float)[:, None]
        steps = np.abs(self.step_times[None] - t) <= self.window_s + 1e-9
        if self.forecast.holds:
            steps[:, -1] |= t[:, 0] >= self.step_times[-1]
        return np.concatenate([steps, steps], axis=1)

    def collides(self, times: np.ndarray, qs: np.ndarray) -> np.ndarray:
        """Flags (N,): the robot at ``qs[i]`` (rad) at ``times[i]`` (s) meets the arm there."""
        return self.links.collides(qs, self.ends, self.cap_radii, self.mask(times))

    def first_collision(self, times: np.ndarray, qs: np.ndarray) -> int | None:
        """Index of the first sample that meets the arm, or None."""
        hit = self.collides(times, qs)
        return int(np.argmax(hit)) if hit.any() else None

    def rest_collides(self, q: np.ndarray, t_from: float) -> bool:
        """Whether the robot resting at ``q`` (rad) from ``t_from`` (s) on meets the arm at any step to come
        (and, if the forecast holds, at its last step)."""
        mask = self.step_times >= t_from - self.window_s - 1e-9
        mask[-1] |= self.forecast.holds
        return bool(self.links.collides(np.atleast_2d(q), self.ends, self.cap_radii, np.tile(mask, 2)[None])[0])
