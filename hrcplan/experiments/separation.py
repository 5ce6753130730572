"""Speed and separation monitoring (ISO/TS 15066, clause 5.5.4) of the robot beside the measured arm.

Each control cycle the separation ``S`` (the smallest distance between the robot's links and the
arm's capsules, real radii, m) is compared with the protective separation distance

    S_p = v_h (T_r + T_s) + v_r T_r + S_s + Z

- ``v_h``: the arm's approach speed toward the robot, measured: how fast its own motion over the last
  frame shrinks the separation (m/s, >= 0; an arm moving past or away does not count); given a
  forecast of the arm (``ahead``, the predicted case with ``predicted_approach``), the larger of that
  and the predicted approach speed: the most the forecast arm (its capsules widened as given) shrinks
  the separation per second from now to any of its steps within ``forecast_s`` (at least ``T_r`` + the retreat's ``T_s``;
  conservative: ``S_p`` only grows, so a hand forecast to speed up is answered before it does);
- ``v_r``: the robot's approach speed toward the arm (the separation's rate of shrinking from the
  robot's velocity, m/s, >= 0);
- ``T_r``: the reaction time, one control cycle (s); ``T_s``: the robot's jerk-limited stopping time
  from its state (s, ruckig) within the safety limits (the robot's braking, e.g.
  :data:`hrcplan.experiments.trajectory.UR5_BRAKING_ACCELERATION_RAD_S2`; by default the comfort limits); when the answer is a retreat (the robot at rest, or the arm
  approaching), at least the stopping time from full speed (a move away takes as long to get going);
- ``S_s``: how much closer to the arm the robot's stop takes it (m, >= 0);
- ``Z``: the position uncertainty of the measurement and the robot: the workspace's safety margin (m).

Below ``S_p`` the robot stops (protective stop) or, if the arm is coming at it, retreats: both within
the same safety limits, so ``T_s`` is the stop it makes (their speed limit may exceed the planner's:
a retreat faster than the carry; ``T_s``'s full stop stays the one from the planner's speed). The
retreat is a jerk-limited move from its state away from the arm now and from where the arm's measured velocity takes it
(:data:`EXTRAPOLATE_S` ahead), free of the obstacles. It resumes
(re-plans) only once the separation exceeds ``S_p`` at full speed by :data:`RESUME_HYSTERESIS_M`; while
the arm keeps approaching within that distance the retreat is re-aimed every cycle from the robot's
moving state.
The monitor sees the measured arm (now and one frame before), so every case that senses the person
runs the same monitor; only if given a forecast (``ahead``: the predicted case, an option, off by
default) does it count the forecast's approach speed too.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import ruckig

from hrcplan.collision import CollisionChecker
from hrcplan.experiments.spacetime import LinkCapsuleCheck
from hrcplan.experiments.trajectory import Limits, NoProfile, Trajectory
from hrcplan.human.arm import arm_segments

RESUME_HYSTERESIS_M = 0.05  # the separation must exceed the full-speed S_p by this to resume
APPROACH_M_S = 0.05  # an arm approaching faster than this (m/s) makes the robot retreat, not only stop
EXTRAPOLATE_S = 0.3  # a retreat keeps away from the arm moved on at its measured velocity this long
RETREAT_STEPS_RAD = (0.1, 0.25, 0.45)  # the retreat's largest joint step (rad), the one ending farthest taken


@dataclass(frozen=True)
class Assessment:
    """One cycle's monitoring: ``separation_m`` S, ``protective_m`` S_p, ``resume_m`` (S_p at full speed
    plus the hysteresis), the arm's approach speed ``arm_speed_m_s`` (v_h) and the robot's stop time (s)."""

    separation_m: float
    protective_m: float
    resume_m: float
    arm_speed_m_s: float
    stop_time_s: float

    @property
    def violated(self) -> bool:
        return self.separation_m < self.protective_m

    @property
    def arm_approaching(self) -> bool:
        return self.arm_speed_m_s > APPROACH_M_S


class SeparationMonitor:
    """ISO/TS 15066 speed and separation monitoring (see the module docstring).

    Parameters
    ----------
    links : the robot's link checks (distances to capsules)
    checker : the scene's checker (obstacles, self-collision, limits) a retreat must keep free of
    limits : the robot's safety limits (its protective stop and retreats are jerk-limited within them)
    radii : the arm's real capsule radii (upper arm, forearm), m
    margin_m : Z, the position uncertainty, m
    cycle_s : T_r, the control cycle, s
    period_s : spacing of the checked samples of a retreat, s
    planned : the limits the planner plans within (default: ``limits``)
    forecast_s : how far ahead (s) a forecast's approach speed counts (at least T_r + the retreat's T_s)
    """

    def __init__(self, links: LinkCapsuleCheck, checker: CollisionChecker, limits: Limits,
                 radii: tuple[float, float], margin_m: float, cycle_s: float, period_s: float,
                 planned: Limits | None = None, forecast_s: float = 0.0):
        self.links, self.checker, self.limits, self.forecast_s = links, checker, limits, float(forecast_s)
        # braking harder than the planner's limits (``planned``), it hands the robot back only at rest
        self.at_rest_only = planned is not None and bool(
            np.any(limits.acceleration > planned.acceleration) or np.any(limits.jerk > planned.jerk)
            or np.any(limits.velocity > planned.velocity))
        self.radii, self.margin, self.cycle, self.period = radii, float(margin_m), float(cycle_s), float(period_s)
        # the longest jerk-limited stop from the planner's full speed at rest acceleration (s): v/a + a/j per joint
        v_max = (limits if planned is None else planned).velocity
        self.full_stop_s = float(np.max(v_max / limits.acceleration + limits.acceleration / limits.jerk))

    def _separation(self, q: np.ndarray, joints: np.ndarray) -> float:
        return self.links.clearance(q, *arm_segments(joints, *self.radii))

    def assess(self, traj: Trajectory, t: float, arm_now: np.ndarray, arm_before: np.ndarray,
               ahead: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> Assessment:
        """The monitor at time ``t`` (s) for the robot on ``traj``, the arm measured at ``arm_now`` and one
        cycle before at ``arm_before`` (each (3, 3) m); ``ahead``: the arm forecast from now, (times (S,) s
        after now, joints (S, 3, 3) m, widening of its two capsules (S, 2) m), whose approach speed counts
        if larger than the measured one."""
        q, v, _ = traj.state(t)
        s = self._separation(q, arm_now)
        v_h = max(0.0, (self._separation(q, arm_before) - s) / self.cycle)
        moving = bool(np.any(np.abs(v) > 1e-9))
        v_r = max(0.0, (s - self._separation(q + v * self.cycle, arm_now)) / self.cycle) if moving else 0.0
        stop = traj.brake(t, self.limits)
        t_s = stop.t_end - t if moving else 0.0
        if ahead is not None:  # at least within the longest response: T_r + the retreat's full stop (or the stop's)
            within = max(self.forecast_s, self.cycle + max(t_s, self.full_stop_s))
            v_h = max(v_h, self._predicted_approach(q, s, *ahead, within))
        s_s = max(0.0, s - self._separation(stop.final, arm_now)) if moving else 0.0
        # an arm coming at the robot is answered by a retreat, which takes a full stop's time to get going
        # (from rest, or reversing a stop under way); otherwise by the stop, which takes T_s
        respond_s = max(t_s, self.full_stop_s) if (not moving or v_h > APPROACH_M_S) else t_s
        protective = v_h * (self.cycle + respond_s) + v_r * self.cycle + s_s + self.margin
        resume = v_h * (self.cycle + self.full_stop_s) + self.margin + RESUME_HYSTERESIS_M
        return Assessment(s, protective, resume, v_h, t_s)

    def _predicted_approach(self, q: np.ndarray, s: float, times: np.ndarray, joints: np.ndarray,
                            widen: np.ndarray, within_s: float) -> float:
        """The forecast arm's approach speed toward the robot held at ``q`` (m/s, >= 0): the largest mean
        rate at which it (its capsules widened by ``widen``) shrinks the separation ``s`` from now to a step
        at most ``within_s`` ahead."""
        radii = np.asarray(self.radii, float)
        rates = [(s - self.links.clearance(q, arm_segments(joints[k], *self.radii)[0], radii + widen[k])) / times[k]
                 for k in range(len(times)) if 0.0 < times[k] <= within_s + 1e-9]
        return float(max([0.0] + rates))

    def _arm_and_ahead(self, arm_now: np.ndarray, arm_before: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The arm's capsules now and moved on at its measured velocity for :data:`EXTRAPOLATE_S`: ends
        (4, 2, 3) m, radii (4,) m."""
        ahead = arm_now + (arm_now - arm_before) * (EXTRAPOLATE_S / self.cycle)
        ends = np.concatenate([arm_segments(arm_now, *self.radii)[0], arm_segments(ahead, *self.radii)[0]])
        return ends, np.tile(np.asarray(self.radii, float), 2)

    def retreat(self, traj: Trajectory, t: float, arm_now: np.ndarray, arm_before: np.ndarray,
                beyond: np.ndarray | None = None) -> Trajectory | None:
        """``traj`` until ``t``, then a jerk-limited move from its state there away from the arm: along the
        gradient of the distance to the arm now and to where its measured velocity takes it in
        :data:`EXTRAPOLATE_S`, the step of :data:`RETREAT_STEPS_RAD` that ends farthest from both, its
        timed samples free of the obstacles, its end farther from the arm than the robot is (and than
        ``beyond``, the end of a retreat under way, if given). None if there is no such move (a shorter
        gentler step left more robots in the arm's way)."""
        ends, radii = self._arm_and_ahead(arm_now, arm_before)
        q, v, a = traj.state(t)
        here, h = self.links.clearance(q, ends, radii), 1e-3
        grad = np.array([self.links.clearance(q + h * e, ends, radii) - here for e in np.eye(len(q))]) / h
        if not np.max(np.abs(grad)) > 1e-9:
            return None
        direction = grad * self.limits.velocity
        direction /= np.max(np.abs(direction))
        best, best_clear = None, here if beyond is None else max(here, self.links.clearance(beyond, ends, radii))
        for step in RETREAT_STEPS_RAD:
            target = q + step * direction
            if not self.checker.valid_batch(target[None]).all():
                continue
            try:
                move = traj.then(Trajectory.from_path(np.array([q, target]), self.limits, t, (q, v, a), blend=False))
            except (ruckig.RuckigError, NoProfile):  # ruckig fails on rare exact inputs: the other steps remain
                continue
            if not self.checker.valid_batch(move.sample(t, self.period)[1]).all():
                continue
            clear = self.links.clearance(target, ends, radii)
            if clear > best_clear:
                best, best_clear = move, clear
        return best

    def respond(self, traj: Trajectory, t: float, arm_now: np.ndarray, arm_before: np.ndarray, protective: bool,
                ahead: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
                ) -> tuple[Trajectory, str | None, bool]:
        """One control cycle at ``t`` (s): the trajectory to follow, what the monitor did (None, "stop",
        "retreat", "reaim" or "resume": the planner may plan again) and whether it holds the robot
        (protective).

        Not holding: below ``S_p`` while the robot moves toward the arm or the arm toward the robot, it
        retreats if the arm approaches (stops if no retreat is free), else stops, and holds. Holding:
        it resumes once the separation reaches the full-speed ``S_p`` plus the hysteresis, or the robot is
        at rest and the arm no longer approaches — if it brakes harder than the planner may, a robot still
        moving first stops (a plan from its state within the planner's limits could overshoot); stopping
        or at rest with the arm coming within that distance (the robot at rest has no stop to make, but a retreat takes as long), it retreats;
        retreating with the arm still coming within it, it re-aims the retreat ("reaim"): a new one from
        the moving state, along the distance gradient now, if one ends farther from the arm than the
        retreat under way (an arm faster than the robot outruns a single target). ``ahead``: see
        :meth:`assess`."""
        verdict = self.assess(traj, t, arm_now, arm_before, ahead)
        if protective:
            at_rest = t >= traj.t_end
            braking = bool(traj.segments) and traj.segments[-1].target is None  # a stop, not a retreat
            if verdict.separation_m >= verdict.resume_m or (at_rest and not verdict.arm_approaching):
                if at_rest or not self.at_rest_only:
                    return traj, "resume", False
                # it hands the robot back at rest: its moves brake harder than the planner's limits may
                return (traj if braking else traj.brake(t, self.limits)), None, True
            if verdict.arm_approaching and verdict.separation_m < verdict.resume_m:
                # a retreat under way is re-aimed every cycle (an arm faster than the robot outruns one
                # target), to an end farther from the arm than the one it heads for
                under_way = not (at_rest or braking)
                back = self.retreat(traj, t, arm_now, arm_before, traj.final if under_way else None)
                if back is not None:
                    return back, ("reaim" if under_way else "retreat"), True
            return traj, None, True
        if verdict.violated and (verdict.arm_approaching or verdict.stop_time_s > 0):
            back = self.retreat(traj, t, arm_now, arm_before) if verdict.arm_approaching else None
            return (back, "retreat", True) if back is not None else (traj.brake(t, self.limits), "stop", True)
        return traj, None, False

