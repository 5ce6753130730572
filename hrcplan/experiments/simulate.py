"""The dynamic disassembly scenario (paper Sec. V-B, Figs. 7-8, Table III): the person replays an arm
motion while the robot carries a part from the task's start to its goal, in three cases —
``no-human`` (the arm is ignored), ``current`` (the arm's current pose, held, with the safety margin)
and ``predicted`` (the arm now and where the predictor puts it at each step of its 2 s horizon:
the mean of its K Monte Carlo samples widened by the calibrated radius; the horizon recedes).
Ablations (:data:`ABLATIONS`, not paper cases) replace the forecast by what no predictor knows: the
true next 2 s (``oracle``), or the true arm only while the reach under way lasts (``oracle-in-motion``,
:func:`hrcplan.human.bounds.reach_forecast`: no onset foreseen) and also from an onset within the
lead-in (``oracle-lead-in``, ``Settings.lead_in_s``: 0.4 s by default); none is widened.

The loop runs at the 25 Hz observation rate. Each cycle the robot's position on its trajectory is
measured against the TRUE arm (real radii, no margin). In every case that senses the person, a speed
and separation monitor (:mod:`hrcplan.experiments.separation`, ISO/TS 15066) then compares the
robot's distance to the measured arm with the protective separation distance from the arm's
approach speed and the robot's speed and stopping: below it the robot stops or, if the arm comes at
it, retreats, and the planner waits until the monitor lets go. Otherwise, unless a plan is being
computed, the trajectory still ahead is checked in space and time against the case's
:class:`ArmForecast` (:mod:`hrcplan.experiments.spacetime`): each timed sample against the arm where
the forecast puts it then, in two ways. The hard part, the mean arm with the margin over the first
``commit_s`` (0.5 s; the planning latency and most of a stop): the trajectory must be free of it,
and a conflict there triggers a re-plan at once. The steering forecast, over the whole horizon
(:meth:`_Replanner.steering`): the mean arm at each step with the clearance the monitor would ask
beside an arm moving at its predicted speed v, v (``steer_reaction_s`` + ``steer_spread`` tau) at tau
ahead, and at least the calibrated widening over the first ``steer_widened_s`` (0.5 s) — not the
95 % envelope of the whole 2 s, which is wider than the robot's workspace beside the person. A
conflict with it is looked at (every 0.2 s at most) for a plan free of it, timed gently (within
``yield_scale`` of the acceleration and jerk limits: it is seen early); with none, the robot yields
— a gentle jerk-limited stop short of the arm if resting there is free of the steering forecast,
else a gentle move off its way, else whichever of those meets it ``yield_gain_s`` later than going
on — or else keeps going ("keep"). Past both, a trajectory that meets the arm's envelope (the steering
forecast with the calibrated widening over the first ``envelope_s``: where the arm may be by then,
which over 1 s covers a reach the mean arm does not yet show; by default ``envelope_s`` is the
steering forecast's own 0.5 s, and the envelope is the steering forecast: off) is looked at the
same way for a plan free of it (the path ahead slowed down, or the planner's way round it), gently;
with none the robot keeps going — it never yields or waits on the envelope (a still arm's envelope
stays where it is: waiting on it would hold the robot there). A yielding robot, and one the monitor has let go, waits (at most
``yield_wait_s``) for a way free of the steering forecast, and its next plan is gentle once it has
waited; a robot the monitor has let go plans gently in every case (it has just been stopped beside
the arm: no hurry). The current-pose case runs the same loop with the forecast replaced by the
current pose, held (which has no speed and no widening: its steering forecast and its envelope are
its hard part, and it waits only after the monitor has let it go).

With ``steering`` "monitor" (an option, not the default) the steering forecast asks, at each step,
the clearance the monitor itself would ask there: the forecast arm's approach speed toward the robot
where its trajectory puts it then (an arm passing by or moving away has none; absolute speed would
hold the robot back for an arm that never comes near) times the monitor's reaction and full stop
within the safety limits (:attr:`Settings.steer_response_s`), no spread over the horizon, and the
calibrated widening over the first ``steer_widened_s`` as before; a yield tries moving off the arm's
way before stopping (a robot stopped where the arm is going waits long); and a robot on a way round
goes straight to the goal, gently, once that is free and :data:`REJOIN_GAIN_S` sooner.

Re-planning (time counts). A plan costs ``planning_latency_s`` of simulated time (``latency`` "fixed",
the deterministic default) or its measured wall time, but never less ("measured"; a resume to full
speed or a rejoin, free with "fixed", then costs its wall time too). During it the
robot keeps its trajectory if that is free of the hard part, else it stops at once (jerk-limited) —
unless the arm is forecast to come at the stopped robot sooner than at the moving one. The re-plan
starts from the robot's state when the plan is ready; every candidate trajectory is time-
parameterised by ruckig from that state (velocity and acceleration continuous, jerk-limited,
passing the waypoints) and accepted only if its timed samples are free of the obstacles and, in
space-time, of the hard part with half the planning padding (else the same path at rest at each
waypoint, on its straight segments); the first also free of the steering forecast is taken, else the
one that meets it latest. Candidates in order: the path ahead slowed down (only when the forecast
moves: an arm predicted to pass lets a slower robot through; full speed resumes, gently, once that
is free of the envelope), then the planner's path (shortcut) in each view the robot and the goal are outside of: the
steering arm at every step from the plan's start on, the hard part, the mean arm at every step, the
obstacles alone. With none acceptable the robot finds a way out: it stops if the
stop is free of the hard part; else it retreats to a configuration nearby free of it (along the
clearance gradient or at random, most clearance first); else, the last resort, it takes whichever
of going on, stopping and those retreats meets the forecast arm latest. It tries again after the
latency. The first plan (from rest at the start) is free.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import ruckig

from hrcplan import planning
from hrcplan.collision import CollisionChecker
from hrcplan.errors import InputError
from hrcplan.experiments.separation import APPROACH_M_S, SeparationMonitor
from hrcplan.experiments.spacetime import ArmForecast, LinkCapsuleCheck, SpaceTimeChecker
from hrcplan.experiments.trajectory import Limits, NoProfile, Trajectory
from hrcplan.human import bounds
from hrcplan.human.arm import arm_segments
from hrcplan.human.motions import DT_S, KINDS, OBSERVED_STEPS, load_dataset, load_motion, load_moves, synthetic_motion
from hrcplan.paths import shortcut
from hrcplan.scene import Scene
from hrcplan.workspace import HumanSpec

SCHEMA = "hrcplan.simulate/2"
CASES = ("no-human", "current", "predicted")
ORACLE = "oracle"  # an ablation, not one of the paper's cases: the true arm over the next 2 s as the forecast
IN_MOTION, LEAD_IN = "oracle-in-motion", "oracle-lead-in"  # ablations between the current pose and the oracle
REACH_ABLATIONS = (IN_MOTION, LEAD_IN)  # they need the motion's reach labels
ABLATIONS = {  # forecasts no predictor makes: yardsticks for what a better one could buy (not paper cases)
    ORACLE: "ablation: the true arm over the next 2 s",
    IN_MOTION: "ablation: the true arm while the reach under way lasts, then held at its end; the pose now held "
               "when no reach is under way (no onset foreseen)",
    LEAD_IN: f"ablation: as {IN_MOTION}, and told a reach's onset within the lead-in (lead_in_s, by default "
             f"{bounds.LEAD_IN_STEPS * DT_S:g} s: the generator's longest): the pose now held until the reach "
             "starts, then that reach to its end, held there (no later onset foreseen)"}
LATENCIES = ("fixed", "measured")
STEERINGS = ("speed", "monitor")  # how the forecast steers: see Settings.steering
REACTIONS = ("arm", "separation")  # the events the arm causes: a re-plan for its forecast, the monitor's stop or retreat
REACH_THRESHOLD_M = 0.05  # the reach starts when the wrist leaves its working spot by this much
START_FRAME = OBSERVED_STEPS  # the robot starts at 2 s, when a full observation exists
GOAL_TOL_RAD = 1e-6
RESUME_EVERY = 5  # a slowed robot tries to resume full speed every 5 cycles (0.2 s)
LOOK_AGAIN_EVERY = 5  # a conflict beyond the hard part is looked at again after 5 cycles (0.2 s)
REJOIN_GAIN_S = 0.3  # a robot on a way round goes straight to the goal if that arrives this much sooner (s)
OUTCOMES = ("plan", "keep", "yield", "wait", "retreat", "stuck", "stop")
REPLAY_AHEAD_S = (0.0, 0.4, 1.0, 2.0)  # the forecast steps a replay keeps (s ahead; the last one the forecast has)
METRICS = ("contact_cycles", "contact_time_s", "min_clearance_m", "reaction_lead_s", "first_replan_after_reach_s",
           "replans", "retreats", "completion_time_s", "ee_path_length_m", "mean_abs_acceleration_rad_s2",
           "mean_abs_jerk_rad_s3")


@dataclass(frozen=True)
class Settings:
    """How the loop runs: joint ``limits``, the ``planner`` by name, the simulated planning latency (s)
    and whether it is ``fixed`` or ``measured``, the planner's time limit (s), the simulated horizon
    after the start (s), the Monte Carlo samples K, the motion resolution (rad), the shortcut attempts
    per path, the planning padding (m, beyond the margin: a hysteresis), ``near_s`` (the predicted
    steps a way out moves away from), ``commit_s`` (s:
    the forecast's hard part, see the module docstring), the steering forecast's clearance
    (``steer_reaction_s`` s, ``steer_spread``, ``steer_widened_s`` s, or ``steering`` "monitor": the
    monitor's own) and the envelope's widening
    (``envelope_s`` s), the early re-plans' and yields'
    share of the acceleration and jerk limits ``yield_scale``, what a yield must gain when none is
    free of the forecast (``yield_gain_s``, s) and the longest wait on the forecast ``yield_wait_s``
    (s), the retreat
    step sizes (rad) and directions tried, the trial randomisation: the person's placement
    (uniform within +- ``placement_m`` in x and y, m) and heading (+- ``heading_rad`` about the
    vertical through the shoulder), and the safety limits of the monitor's stop and retreats
    (``safety_acceleration_rad_s2``, ``safety_jerk_rad_s3``, and the retreats' speed limit
    ``safety_velocity_rad_s``; planned motion keeps ``limits``), and whether (and how far ahead, s) the
    predicted case's monitor counts the forecast arm's approach speed (``predicted_approach_s``; the
    mean arm's, or with ``predicted_approach_widened`` its capsules widened by the calibrated radius), and how
    far ahead the ``oracle-lead-in`` ablation is told a reach's onset (``lead_in_s``)."""

    limits: Limits
    planner: str
    planning_latency_s: float = 0.2  # the paper's graph planner: 0.197 s per plan (Table I)
    latency: str = "fixed"
    time_limit_s: float = 2.0
    horizon_s: float = 14.0
    samples: int = 5
    resolution_rad: float = 0.02
    shortcut_attempts: int = 100
    planner_weights: str | None = None  # trained weights for the planner (a folder from `train planner`)
    predictor: str | None = None  # the predictor's folder (from `train predictor`); None: the shipped one
    planning_padding_m: float = 0.02
    near_s: float = 0.6
    commit_s: float = 0.5
    slow_speeds: tuple[float, ...] = (0.6,)
    steer_reaction_s: float = 0.5  # the monitor's reaction and full stop (T_r + T_s, s): see _Replanner.steering
    steer_spread: float = 0.3  # the share of the arm's predicted travel added to its clearance
    steer_widened_s: float = 0.5  # and at least the calibrated widening this far ahead (s)
    envelope_s: float = 0.5  # the envelope, a way round which is taken if there is one: the widening this far (s);
    # at steer_widened_s (the default) it is the steering forecast: off. 1.0 s: measured in the README, not the default
    # "speed" (the default) or "monitor": the steering clearance is the monitor's own (its reaction and full stop
    # times the forecast arm's approach toward the robot on its way), a yield moves off the arm's way before it
    # stops, and a way round goes straight to the goal once that is free and sooner (measured in the README)
    steering: str = "speed"
    yield_scale: float = 0.6  # a yield (an early stop short of the forecast arm) at this share of the acc./jerk limits
    yield_gain_s: float = 0.5  # or, none free of the forecast arm, one that meets it this much later (s) than going on
    yield_wait_s: float = 1.5  # a yielding robot waits this long at most for a way free of the forecast arm
    retreat_steps_rad: tuple[float, ...] = (0.1, 0.25, 0.45)
    retreat_directions: int = 8
    placement_m: float = 0.05
    heading_rad: float = 0.15
    # the monitor's stop and retreats, in every case alike; None: those of planned motion (``limits``). The UR5's
    # braking (trajectory.UR5_BRAKING_*: 5 rad/s^2, 50 rad/s^3) is measured in the README, not the default
    safety_acceleration_rad_s2: float | None = None
    safety_jerk_rad_s3: float | None = None
    safety_velocity_rad_s: float | None = None  # the monitor's retreats' speed limit; None: that of planned motion
    # the predicted case's monitor also counts the forecast arm's approach speed this far ahead (s; at least
    # T_r + T_s); None: off, the measured speed alone (as in every other case). Measured in the README, not the default
    predicted_approach_s: float | None = None
    predicted_approach_widened: bool = False  # and the forecast's capsules with their calibrated widening (else the mean)
    lead_in_s: float = bounds.LEAD_IN_STEPS * DT_S  # the oracle-lead-in ablation is told onsets this far ahead (s)

    @property
    def safety_limits(self) -> Limits:
        """The monitor's protective stop and retreats: the velocity limits, the safety acceleration and jerk."""
        lim, acc, jerk = self.limits, self.safety_acceleration_rad_s2, self.safety_jerk_rad_s3
        vel = self.safety_velocity_rad_s
        return Limits(lim.velocity if vel is None else np.full(len(lim.velocity), vel),
                      lim.acceleration if acc is None else np.full(len(lim.velocity), acc),
                      lim.jerk if jerk is None else np.full(len(lim.velocity), jerk))

    @property
    def steer_response_s(self) -> float:
        """The steering forecast's reaction time (s): ``steer_reaction_s``, or with ``steering`` "monitor" the
        speed and separation monitor's own response: one cycle and its full stop from the planner's speed
        within the safety limits (0.22 s with the UR5's braking)."""
        if self.steering != "monitor":
            return self.steer_reaction_s
        lim = self.safety_limits
        return DT_S + float(np.max(self.limits.velocity / lim.acceleration + lim.acceleration / lim.jerk))

    @property
    def steer_spread_share(self) -> float:
        """The share of the arm's forecast travel added to the steering clearance (none with "monitor")."""
        return 0.0 if self.steering == "monitor" else self.steer_spread

    @property
    def cycles(self) -> int:
        return int(round(self.horizon_s / DT_S)) + 1

    @property
    def period_s(self) -> float:
        """The spacing (s) of checked trajectory samples: no joint moves more than the resolution between them."""
        return min(DT_S, self.resolution_rad / float(np.max(self.limits.velocity)))


@dataclass
class Event:
    """A re-plan decided at ``t_s`` (s after the start): why ("initial", "arm", "retry", "resume"; or
    "separation": the monitor's "stop" or "retreat"), the ``outcome`` (:data:`OUTCOMES`), its wall time
    and the simulated latency charged (s)."""

    t_s: float
    reason: str
    outcome: str
    wall_time_s: float
    latency_s: float

    @property
    def success(self) -> bool:
        return self.outcome == "plan"


@dataclass
class CaseRun:
    """One case of one trial: per cycle ``times_s`` (N,), ``q`` (N, dof) rad, ``clearance_m`` (N,) to the
    true arm, ``contact`` (N,); the re-plan ``events``; ``completion_s`` (None if the goal was not
    reached); ``initial`` the first trajectory; ``forecast`` (N, S, 3, 3) m and ``widen`` (N, S, 2) m:
    the arm the case checked against each cycle (NaN where it did not check), or None."""

    case: str
    times_s: np.ndarray
    q: np.ndarray
    clearance_m: np.ndarray
    contact: np.ndarray
    events: list[Event] = field(default_factory=list)
    completion_s: float | None = None
    initial: Trajectory | None = None
    forecast: np.ndarray | None = None
    widen: np.ndarray | None = None


# --- the person's motion ------------------------------------------------------------------------------
def parse_cases(text: str) -> list[str]:
    """"no-human,current,predicted" -> the cases, in the given order, each once."""
    cases = list(dict.fromkeys(c.strip() for c in text.split(",") if c.strip()))
    bad = [c for c in cases if c not in CASES + tuple(ABLATIONS)]
    if bad or not cases:
        raise InputError(f"unknown case {bad[0] if bad else text!r}; expected a comma-separated subset of "
                         f"{', '.join(CASES + tuple(ABLATIONS))}", key="--cases")
    return cases


def check_motion(motion: str) -> Path | None:
    """None for a synthetic motion ("A", "B"), else the motion file's path; an InputError if it is neither."""
    if motion in KINDS:
        return None
    path = Path(motion)
    if motion != "-" and not path.is_file():  # "-": a captured motion as text on standard input
        raise InputError(f"unknown motion {motion!r}: expected {' or '.join(KINDS)} or a motion file", key="--motion")
    return path


def place(motion: np.ndarray, pivot: np.ndarray, shift_xy: np.ndarray, heading_rad: float) -> np.ndarray:
    """``motion`` (T, 3, 3) m turned by ``heading_rad`` about the vertical through ``pivot`` (3,) m, then
    shifted by ``shift_xy`` (2,) m: the same motion by a person standing elsewhere (rigid, lengths kept)."""
    c, s = np.cos(heading_rad), np.sin(heading_rad)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return (motion - pivot) @ rot.T + pivot + np.r_[shift_xy, 0.0]


def trial_motions(motion: str, human: HumanSpec, trials: int, seed: int, frames: int, placement_m: float = 0.0,
                  heading_rad: float = 0.0) -> tuple[list[np.ndarray], list[dict], list[np.ndarray] | None]:
    """The person's motion for each trial, each (frames, 3, 3) m at 25 Hz, what made it, and its reach
    labels (each (frames,) bool: frames in a reach's transport; None for a captured file or a dataset
    without them).

    ``motion``: "A"/"B" (a synthetic trial per seed drawn from ``seed``: its own timing, pace and
    targets), a motion dataset .npz (trial i replays its trajectory i mod N) or a captured file (the
    same motion every trial). Each trial's person stands at a random placement (x, y within
    +-``placement_m`` m) and heading (+-``heading_rad``). A motion shorter than ``frames`` holds its
    last pose.
    """
    if trials < 1:
        raise InputError(f"must be >= 1, got {trials}", key="--trials")
    rng = np.random.default_rng([seed, 7])
    if motion in KINDS:
        seeds = np.random.SeedSequence(seed).generate_state(trials).astype(np.int64).tolist()
        picked, moves = zip(*[synthetic_motion(motion, human, s, frames * DT_S, with_moves=True) for s in seeds])
        sources = [f"{motion}[seed {s}]" for s in seeds]
    else:
        path = check_motion(motion)
        if path.suffix.lower() == ".npz":
            motions, _ = load_dataset(path)
            labels = load_moves(path)
            picked = [motions[i % len(motions)] for i in range(trials)]
            moves = None if labels is None else [labels[i % len(motions)] for i in range(trials)]
            sources = [f"{path.name}[{i % len(motions)}]" for i in range(trials)]
        else:
            picked, sources, moves = [load_motion(path)] * trials, [path.name] * trials, None
    out, made = [], []
    if moves is not None:  # a held last pose is no reach
        moves = [np.r_[np.asarray(v, bool), np.zeros(max(0, frames - len(v)), bool)][:frames] for v in moves]
    for m, src in zip(picked, sources):
        m = np.concatenate([m, np.repeat(m[-1:], max(0, frames - len(m)), axis=0)])[:frames]
        if len(m) <= START_FRAME:
            raise InputError(f"the motion must be longer than {START_FRAME * DT_S:g} s", motion)
        shift, heading = rng.uniform(-placement_m, placement_m, 2), float(rng.uniform(-heading_rad, heading_rad))
        out.append(place(m, m[START_FRAME, 0], shift, heading))
        made.append({"motion": src, "shift_xy_m": shift.tolist(), "heading_rad": heading})
    return out, made, moves


def check_reach_labels(motion: str, cases: list[str]) -> None:
    """An InputError if a case of :data:`REACH_ABLATIONS` is asked for a motion without reach labels (a
    captured file, a dataset without 'moving')."""
    told = [c for c in cases if c in REACH_ABLATIONS]
    path = check_motion(motion)
    if told and path is not None and (path.suffix.lower() != ".npz" or load_moves(path) is None):
        raise InputError(f"case {told[0]} needs reach labels: motion A or B, or a motion dataset with 'moving'",
                         key="--cases")


def reach_start_s(motion: np.ndarray) -> float | None:
    """When the reach begins (s after the start): the first frame whose wrist is more than
    :data:`REACH_THRESHOLD_M` from its mean over the observed 2 s before the start; None if never."""
    wrist = motion[:, 2]
    home = wrist[:START_FRAME + 1].mean(axis=0)
    away = np.flatnonzero(np.linalg.norm(wrist[START_FRAME:] - home, axis=1) > REACH_THRESHOLD_M)
    return float(away[0] * DT_S) if len(away) else None


# --- what each case knows of the arm ------------------------------------------------------------------
def prediction_widening(pred) -> np.ndarray:
    """(M, 2) m: how far the prediction's capsules reach beyond the mean pose at each step — the
    predictor's calibrated capsule radius where it reports one (``capsule_radius_m``), else the
    samples' largest distance from their mean (their envelope)."""
    radius = getattr(pred, "capsule_radius_m", None)
    if radius is not None:
        return np.asarray(radius, float)
    dev = np.linalg.norm(pred.joints - pred.joints.mean(axis=0), axis=-1).max(axis=0)  # (M, 3)
    return np.stack([dev[:, :2].max(1), dev[:, 1:].max(1)], axis=1)


class _Arms:
    """The arm of one trial: the true pose per frame (and its reach labels ``moving`` (T,) bool, which the
    :data:`REACH_ABLATIONS` need), and each case's forecast of it."""

    def __init__(self, motion: np.ndarray, human: HumanSpec, settings: Settings, predictor, seed: int,
                 moving: np.ndarray | None = None):
        self.motion, self.human, self.settings, self.predictor, self.seed = motion, human, settings, predictor, seed
        self.moving = moving
        self.radii = (human.upper_arm_radius, human.forearm_radius)

    def truth(self, links: LinkCapsuleCheck, q: np.ndarray, frame: int) -> tuple[float, bool]:
        """The robot at ``q`` against the true arm at ``frame`` (real radii, no margin): clearance (m), contact."""
        ends, radii = arm_segments(self.motion[frame], *self.radii)
        clearance = links.clearance(q, ends, radii)
        return clearance, clearance < 0.0 and bool(links.collides(q[None], ends, radii, np.ones((1, 2), bool))[0])

    def _known(self, t0: float, ahead: np.ndarray) -> ArmForecast:
        """A forecast no predictor makes (an ablation): the arm poses ``ahead`` (S, 3, 3) m from ``t0`` on,
        one per cycle, taken as known (no widening)."""
        return ArmForecast(t0, np.arange(len(ahead)) * DT_S, ahead, self.radii, self.human.safety_margin,
                           np.zeros((len(ahead), 2)), False)

    def forecast(self, case: str, frame: int) -> ArmForecast | None:
        """The case's arm at ``frame`` (time origin: the frame's time after the start)."""
        t0 = (frame - START_FRAME) * DT_S
        now = self.motion[frame]
        if case == "no-human":
            return None
        if case == "current":
            return ArmForecast(t0, np.zeros(1), now[None], self.radii, self.human.safety_margin, np.zeros((1, 2)), True)
        if case == ORACLE:  # what a perfect predictor would say: the true motion, no widening
            return self._known(t0, self.motion[frame:frame + OBSERVED_STEPS + 1])
        if case in REACH_ABLATIONS:  # the reach under way known, onsets not (or only within the lead-in)
            steps = min(OBSERVED_STEPS, len(self.motion) - 1 - frame)
            told = 0 if case == IN_MOTION else int(round(self.settings.lead_in_s / DT_S))
            ahead = np.concatenate([now[None], bounds.reach_forecast(self.motion, self.moving, frame, steps, told)]
                                   ) if steps else now[None]
            return self._known(t0, ahead)
        obs = self.motion[frame - OBSERVED_STEPS + 1:frame + 1]
        pred = self.predictor.predict(obs, self.settings.samples, int(self.seed * 100003 + frame) % 2**62,
                                      lengths=(self.human.upper_arm_length, self.human.forearm_length))
        steps = pred.joints.shape[1]
        return ArmForecast(t0, np.arange(steps + 1) * pred.dt_s, np.concatenate([now[None], pred.joints.mean(axis=0)]),
                           self.radii, self.human.safety_margin,
                           np.concatenate([np.zeros((1, 2)), prediction_widening(pred)]), False)


def _seed(*parts: int) -> int:
    return int(np.random.SeedSequence([int(p) for p in parts]).generate_state(1)[0])


# --- one re-plan ----------------------------------------------------------------------------------------
class _Replanner:
    """Plans, times and verifies the robot's next trajectory for one case (see the module docstring)."""

    def __init__(self, scene: Scene, settings: Settings, planner):
        self.scene, self.settings, self.planner = scene, settings, planner
        self.period = settings.period_s
        self.links = LinkCapsuleCheck(scene.robot)
        self.reference: Trajectory | None = None  # the trajectory "monitor" steering measures the arm's approach along
        self._approach = None


    def steering(self, fc: ArmForecast, wide: bool = False) -> ArmForecast:
        """The forecast that steers: the mean arm at each step with the clearance a speed and separation
        monitor would ask beside it at its predicted speed, growing with the horizon
        (:meth:`ArmForecast.speed_clearance`); a held pose is not widened. ``wide``: the envelope, the
        same with the calibrated widening over the first ``envelope_s`` (where the arm may be by then;
        never less than the steering forecast's: an ``envelope_s`` at most ``steer_widened_s`` is off)."""
        s = self.settings
        widened_s = max(s.envelope_s, s.steer_widened_s) if wide else s.steer_widened_s
        if s.steering == "monitor" and self.reference is not None and len(fc.times_s) > 1:
            approach = self.approach_speeds(fc, self.reference)
            return replace(fc, widen=np.maximum(approach[:, None] * s.steer_response_s,
                                                fc.widened_until(widened_s).widen))
        return fc.speed_clearance(s.steer_response_s, s.steer_spread_share, widened_s)

    def approach_speeds(self, fc: ArmForecast, traj: Trajectory) -> np.ndarray:
        """(S,) m/s: how fast the forecast arm comes at the robot following ``traj`` at each step — the rate
        at which its move from the step before shrinks the separation (real radii) from where ``traj`` puts
        the robot then (>= 0: an arm passing by or moving away does not count; the first step takes the
        second's), the monitor's v_h as it would measure it there. Cached for the last forecast and trajectory."""
        if self._approach is not None and self._approach[0] is fc and self._approach[1] is traj:
            return self._approach[2]
        speeds, radii = np.zeros(len(fc.times_s)), fc.radii
        moving = fc.bone_speeds().max(axis=1) > APPROACH_M_S
        for k in np.flatnonzero(moving[1:]) + 1:
            q = traj.position(fc.t0 + float(fc.times_s[k]))
            before = self.links.clearance(q, *arm_segments(fc.joints[k - 1], *radii))
            now = self.links.clearance(q, *arm_segments(fc.joints[k], *radii))
            speeds[k] = max(0.0, (before - now) / float(fc.times_s[k] - fc.times_s[k - 1]))
        speeds[0] = speeds[1]
        self._approach = (fc, traj, speeds)
        return speeds

    def hard_part(self, fc: ArmForecast) -> ArmForecast:
        """The part of the forecast the trajectory must be free of: the mean arm (with the margin) over its
        first ``commit_s``. The calibrated widening steers (:meth:`steering`) but does not stop the robot:
        the separation monitor on the measured arm is the safety layer."""
        return fc.until(self.settings.commit_s).unwidened()

    def spacetime(self, fc: ArmForecast | None, padding: float = 0.0) -> SpaceTimeChecker | None:
        return SpaceTimeChecker(self.links, fc, DT_S, padding) if fc is not None else None

    def free(self, traj: Trajectory, t_from: float, st: SpaceTimeChecker | None, t_to: float | None = None,
             static: bool = True) -> bool:
        """Whether ``traj`` from ``t_from`` (to ``t_to``, default to its end and then its rest there, checked
        against every step to come) is inside the limits, free of obstacles and itself (``static``) and
        of the forecast arm."""
        times, qs = traj.sample(t_from, self.period, traj.t_end if t_to is None else t_to)
        if static and not self.scene.checker.valid_batch(qs).all():
            return False
        if st is None:
            return True
        if st.first_collision(times, qs) is not None:
            return False
        return t_to is not None or not st.rest_collides(traj.final, max(traj.t_end, t_from))

    def planning_views(self, fc: ArmForecast | None, t_s: float, q_s: np.ndarray, union_only: bool = False,
                       wide: bool = False) -> list[CollisionChecker]:
        """The checkers to plan in, in order, each only if the robot and the goal are outside it: the
        arm at every step from ``t_s`` on, then (unless ``union_only``) at the steps of the hard part
        (``commit_s``), the mean arm (no widening) at every step, and the obstacles alone (the timed
        result is checked in space-time). A view the same as one before it is left out (a held pose:
        one step, no widening, is its own hard part and mean arm)."""
        if fc is None:
            return [self.scene.checker]
        pad, window = self.settings.planning_padding_m, DT_S
        ends = np.array([q_s, self.scene.goal])
        views, seen = [], []
        steer = self.steering(fc, wide)
        arms = (steer,) if union_only else (steer, self.hard_part(fc), fc.unwidened())
        for arm in arms:
            human = arm.arm(arm.steps_between(t_s - window, np.inf), pad)
            if any(np.array_equal(human.joints, h.joints) and np.array_equal(human.extra_radius, h.extra_radius)
                   for h in seen):
                continue
            seen.append(human)
            checker = self.scene.checker.with_human(human)
            if checker.valid_batch(ends).all():
                views.append(checker)
        return views if union_only else views + [self.scene.checker]

    def gentle_limits(self, cont: Trajectory, t_s: float, speed: float = 1.0) -> Limits:
        """The limits of an early re-plan from ``cont``'s state at ``t_s``: ``speed`` times the velocity
        limits, ``yield_scale`` times the acceleration (not below the robot's there) and jerk limits."""
        lim, scale = self.settings.limits, self.settings.yield_scale
        return Limits(lim.velocity * speed, np.maximum(lim.acceleration * scale, np.abs(cont.state(t_s)[2])),
                      lim.jerk * scale)

    def timed(self, path: np.ndarray, cont: Trajectory, t_s: float, st: SpaceTimeChecker | None,
              blends: tuple[bool, ...] = (True, False), speed: float = 1.0, gentle: bool = False
              ) -> Trajectory | None:
        """``cont`` until ``t_s``, then ``path`` (its first waypoint replaced by where the robot is then)
        from the robot's state there, at ``speed`` times the velocity limits, passing the waypoints or
        else at rest at each; ``gentle`` (an early re-plan, with time to spare): first passing them
        within :meth:`gentle_limits`. None if none is free."""
        path = np.vstack([cont.position(t_s), np.atleast_2d(path)[1:]])
        lim = self.settings.limits
        limits = lim if speed == 1.0 else Limits(lim.velocity * speed, lim.acceleration, lim.jerk)
        tries = ([(self.gentle_limits(cont, t_s, speed), True)] if gentle else []) + [(limits, b) for b in blends]
        for limits, blend in tries:
            try:
                traj = cont.then(Trajectory.from_path(path, limits, t_s, cont.state(t_s), blend=blend))
            except (ruckig.RuckigError, NoProfile):  # no (gentle) profile from this state; a bug still raises
                continue
            if self.free(traj, t_s, st):
                return traj
        return None

    def candidates(self, fc: ArmForecast | None, t_s: float, q_s: np.ndarray, seed: int, ahead: np.ndarray,
                   thorough: bool = True, wide: bool = False):
        """Paths (L, dof) rad to the goal and their speeds, lazily, in order: the path ``ahead`` slowed
        down (only when the forecast moves: an arm predicted to pass lets a slower robot through), the
        planner's path (shortcut) in each of :meth:`planning_views`, ``ahead`` slower still; not
        ``thorough`` (a conflict beyond the hard part: a way round it or none), the planner's path in
        the union view only."""
        s = self.settings
        slowing = fc is not None and len(fc.times_s) > 1 and len(ahead) and np.allclose(ahead[-1], self.scene.goal)
        ahead = np.vstack([q_s, ahead]) if len(ahead) else ahead
        if slowing:
            yield ahead, s.slow_speeds[0]
        for i, checker in enumerate(self.planning_views(fc, t_s, q_s, union_only=not thorough, wide=wide)):
            problem = planning.PlanningProblem(checker, q_s, self.scene.goal, s.time_limit_s, _seed(seed, i),
                                               resolution_rad=s.resolution_rad)
            outcome = planning.solve(self.planner, problem)
            if outcome.success:
                yield shortcut(outcome.result.path, checker, s.resolution_rad, np.random.default_rng(problem.seed),
                               s.shortcut_attempts), 1.0
        for speed in s.slow_speeds[1:] if slowing else ():
            yield ahead, speed

    def plan(self, fc: ArmForecast | None, cont: Trajectory, t_s: float, seed: int, ahead: np.ndarray,
             thorough: bool = True, gentle: bool = False, wide: bool = False
             ) -> tuple[Trajectory | None, np.ndarray | None, float, float]:
        """A verified trajectory from ``cont``'s state at ``t_s`` to the goal, its path, speed (1: the
        limits) and when it first meets the whole forecast (inf: never) — (None, None, 0, -inf) if none.
        Each candidate (:meth:`candidates`) is accepted if free of the obstacles and of the forecast's
        first ``commit_s`` (the hard part); the first also free of the whole forecast is taken at
        once, else the one that meets it latest."""
        s = self.settings
        q_s = cont.position(t_s)
        st = self.spacetime(self.steering(fc, wide), s.planning_padding_m / 2) if fc is not None else None
        hard = self.spacetime(self.hard_part(fc), s.planning_padding_m / 2) if fc is not None else None
        best = (None, None, 0.0, -np.inf)
        for path, speed in self.candidates(fc, t_s, q_s, seed, ahead, thorough, wide):
            traj = self.timed(path, cont, t_s, hard, speed=speed, gentle=gentle)
            if traj is None:
                continue
            meets = np.inf if st is None else self.first_conflict_s(traj, t_s, st)
            if meets > best[3]:
                best = (traj, path, speed, meets)
            if meets == np.inf:
                break
        return best

    def retimed(self, path: np.ndarray, cont: Trajectory, t_s: float, fc: ArmForecast | None, speed: float,
                gentle: bool = False, wide: bool = False) -> tuple[Trajectory | None, float]:
        """``path`` at ``speed`` timed again from ``cont``'s state at ``t_s`` (a plan ready later than it was
        timed for) and checked as :meth:`plan` checks a candidate: the trajectory if free of the hard part,
        and when it first meets the whole forecast (inf: never) — (None, -inf) if not free."""
        pad = self.settings.planning_padding_m / 2
        hard = self.spacetime(self.hard_part(fc), pad) if fc is not None else None
        traj = self.timed(path, cont, t_s, hard, speed=speed, gentle=gentle)
        if traj is None:
            return None, -np.inf
        return traj, np.inf if fc is None else self.first_conflict_s(traj, t_s, self.spacetime(self.steering(fc, wide), pad))

    def rejoined(self, fc: ArmForecast, traj: Trajectory, t_s: float) -> Trajectory | None:
        """``traj`` until ``t_s``, then straight to the goal from its state there, gently, if that is free of the
        obstacles and of the steering forecast (and the envelope) and arrives :data:`REJOIN_GAIN_S` sooner than
        ``traj``: the way back from a way round taken when the arm was in the way. None otherwise."""
        if t_s >= traj.t_end:
            return None
        st = self.spacetime(self.steering(fc, wide=True), self.settings.planning_padding_m / 2)
        direct = self.timed(np.vstack([traj.position(t_s), self.scene.goal]), traj, t_s, st, gentle=True)
        return direct if direct is not None and direct.t_end < traj.t_end - REJOIN_GAIN_S else None

    def continuation(self, traj: Trajectory, t: float, st: SpaceTimeChecker | None) -> Trajectory:
        """What the robot does while a plan is computed from ``t``: keep ``traj`` if it is free of ``st``
        (the forecast's hard part), else stop at once if that is free, else whichever of the two meets
        the forecast arm later (an arm coming at a stopped robot still meets it)."""
        if st is None or self.free(traj, t, st, static=False):
            return traj
        stop = traj.brake(t)
        if self.free(stop, t, st, static=False):
            return stop
        return max((stop, traj), key=lambda o: self.first_conflict_s(o, t, st))

    def yielding(self, fc: ArmForecast, cont: Trajectory, t_s: float, seed: int) -> Trajectory | None:
        """An early way out of the forecast arm's path ("yield"): ``cont`` until ``t_s``, then a jerk-limited
        stop from its state there at ``yield_scale`` of the acceleration and jerk limits (smoother,
        longer), else at the limits, else a move away from the steering arm within those gentle limits
        (:meth:`retreat_targets`; with ``steering`` "monitor" the moves come first) — the first free of the
        obstacles, of the hard part and, resting where it ends, of the whole steering forecast; with none, the one free of the obstacles and the hard
        part that meets the steering forecast latest, if ``yield_gain_s`` later than ``cont`` does;
        None if the robot is at rest or there is no such way."""
        s = self.settings
        if t_s >= cont.t_end:
            return None
        pad = s.planning_padding_m / 2
        hard, steer = self.spacetime(self.hard_part(fc), pad), self.spacetime(self.steering(fc), pad)
        gentle = self.gentle_limits(cont, t_s)
        options = []
        for limits in (gentle, None):
            try:
                options.append(cont.brake(t_s, limits))
            except ruckig.RuckigError:  # no phase-synchronised gentle stop from this state
                continue
        q, moves = cont.position(t_s), []
        for target in self.retreat_targets(self.steering(fc), q, t_s, seed, ahead_s=np.inf)[0]:
            try:
                moves.append(cont.then(Trajectory.from_path(np.array([q, target]), gentle, t_s, cont.state(t_s),
                                                            blend=False)))
            except (ruckig.RuckigError, NoProfile):
                continue
        options = moves + options if s.steering == "monitor" else options + moves  # "monitor": off its way first
        best, latest = None, self.first_conflict_s(cont, t_s, steer) + s.yield_gain_s
        for option in options:
            if not self.free(option, t_s, hard):
                continue
            meets = self.first_conflict_s(option, t_s, steer)
            if meets == np.inf and self.free(option, t_s, steer, static=False):
                return option
            if meets > latest:
                best, latest = option, meets
        return best

    def first_conflict_s(self, traj: Trajectory, t_from: float, st: SpaceTimeChecker) -> float:
        """When (s) ``traj`` first meets the forecast arm after ``t_from`` (inf if never): how long it buys."""
        times, qs = traj.sample(t_from, self.period, st.forecast.t_last + self.period)
        first = st.first_collision(times, qs)
        return np.inf if first is None else float(times[first])

    def retreat_targets(self, fc: ArmForecast, q: np.ndarray, t_s: float, seed: int, ahead_s: float | None = None,
                        best: int = 6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Configurations (best, dof) rad near ``q`` to move away to from the arm of ``fc`` over the next
        ``ahead_s`` (default ``near_s``) after ``t_s``: along the direction that increases the clearance to it fastest, and
        random ones, each at the retreat steps, inside the limits and free of the obstacles, the ``best``
        of them by that clearance, most first; and that arm's capsules (ends (C, 2, 3) m, radii (C,) m)."""
        s = self.settings
        ends, radii = fc.capsules(fc.steps_between(t_s - DT_S, t_s + (s.near_s if ahead_s is None else ahead_s)))
        clear0, h = self.links.clearance(q, ends, radii), 1e-3
        grad = np.array([self.links.clearance(q + h * e, ends, radii) - clear0 for e in np.eye(len(q))]) / h
        rng = np.random.default_rng(seed)
        dirs = np.vstack([grad * s.limits.velocity, rng.normal(size=(s.retreat_directions, len(q)))])
        dirs = dirs[np.abs(dirs).max(axis=1) > 1e-12]
        dirs /= np.max(np.abs(dirs), axis=1, keepdims=True)
        targets = np.vstack([q + step * dirs for step in s.retreat_steps_rad])
        targets = targets[self.scene.checker.valid_batch(targets)]
        clear = np.array([self.links.clearance(x, ends, radii) for x in targets])
        return targets[np.argsort(-clear)[:best]], ends, radii

    def way_out(self, fc: ArmForecast, cont: Trajectory, t_s: float, seed: int, going: Trajectory
                ) -> tuple[Trajectory, str]:
        """No path: stop where the robot will be if that is free of the forecast's hard part ("wait");
        else retreat ("retreat"): of the configurations nearby (along the direction that increases the
        clearance to the arm of the next ``near_s`` fastest, and random ones), the first free of it in
        order of that clearance; else (the last resort, "stuck") whichever of going on, stopping and
        those retreats meets the whole forecast latest, ``going`` (the trajectory before the re-plan)
        among them."""
        s = self.settings
        stop = cont.brake(t_s)
        st, hard = self.spacetime(self.steering(fc)), self.spacetime(self.hard_part(fc))
        if self.free(stop, t_s, hard, static=False):
            return stop, "wait"
        q, v, a = cont.state(t_s)
        targets, ends, radii = self.retreat_targets(fc, q, t_s, seed)
        ahead = going.waypoints_after(t_s)
        going_on = self.timed(np.vstack([q, ahead]), cont, t_s, None) if len(ahead) else None  # from the state at t_s
        options = [cont, stop] + ([going_on] if going_on is not None else [])
        for target in targets:
            traj = cont.then(Trajectory.from_path(np.array([q, target]), s.limits, t_s, (q, v, a), blend=False))
            if self.free(traj, t_s, None):
                if self.free(traj, t_s, hard, static=False):
                    return traj, "retreat"
                options.append(traj)
        options = [o for o in options if o is stop or self.free(o, t_s, None)]
        # the latest meeting, and between meetings equally soon, the most clearance where it ends up
        score = [(round(self.first_conflict_s(o, t_s, st), 6), self.links.clearance(o.final, ends, radii))
                 for o in options]
        return options[max(range(len(options)), key=lambda i: score[i])], "stuck"


# --- the loop -----------------------------------------------------------------------------------------
def charged(make, t_s: float, measured: bool) -> tuple[Trajectory | None, float, float]:
    """``make(t)``, a trajectory timed from the robot's state at ``t`` (or None), made at ``t_s``; with
    ``measured`` latency made again from where the robot is once the first was ready (``t_s`` + its wall
    time, which is charged). Returns it, the wall time (s) and the simulated latency charged (s)."""
    wall0 = time.perf_counter()
    traj = make(t_s)
    wall = time.perf_counter() - wall0
    if traj is None or not measured:
        return traj, wall, 0.0
    return make(t_s + wall), wall, wall


def run_case(case: str, scene: Scene, arms: _Arms, settings: Settings, planner, seed: int) -> CaseRun:
    """Simulate one case on one trial's motion (see the module docstring for the policy)."""
    dt, n = DT_S, min(settings.cycles, len(arms.motion) - START_FRAME)
    replanner = _Replanner(scene, settings, planner)
    envelope = settings.envelope_s > settings.steer_widened_s  # else the envelope is the steering forecast
    goal = scene.goal
    traj = Trajectory.hold(scene.start, settings.limits, 0.0)
    need_plan, busy_until, slowed, next_try, protective = True, -np.inf, False, 0, False
    yielded_s = None  # since when (s) the robot has yielded to the forecast arm, waiting for a way free of it
    early = False  # whether it yielded early on the forecast, or the monitor let it go: its next plan is gentle
    person = scene.workspace.human
    monitor = None if case == "no-human" else SeparationMonitor(
        replanner.links, scene.checker, settings.safety_limits, (person.upper_arm_radius, person.forearm_radius),
        person.safety_margin, dt, settings.period_s, settings.limits, settings.predicted_approach_s or 0.0)
    foresee = case == "predicted" and settings.predicted_approach_s is not None  # the monitor sees the forecast
    times, qs, clear, contact, forecasts = [], [], [], [], []
    run = CaseRun(case, np.zeros(0), np.zeros((0, scene.robot.dof)), np.zeros(0), np.zeros(0, bool))
    for k in range(n):
        t, frame = k * dt, START_FRAME + k
        q = traj.position(t)
        clearance, touching = arms.truth(replanner.links, q, frame)
        times.append(t)
        qs.append(q)
        clear.append(clearance)
        contact.append(touching)
        forecasts.append(None)
        if not need_plan and t >= traj.t_end and np.max(np.abs(q - goal)) <= GOAL_TOL_RAD:
            run.completion_s = t
            break
        fc = arms.forecast(case, frame) if foresee else None  # this cycle's forecast, computed once
        if monitor is not None and k > 0:  # speed and separation monitoring of the measured arm, every cycle
            ahead = None if fc is None else (fc.times_s, fc.joints, fc.widen if settings.predicted_approach_widened
                                                 else np.zeros_like(fc.widen))
            traj, action, protective = monitor.respond(traj, t, arms.motion[frame], arms.motion[frame - 1], protective,
                                                       ahead)
            if action in ("stop", "retreat"):
                run.events.append(Event(t, "separation", action, 0.0, 0.0))
            if action is not None:  # a pending plan is dropped; the planner plans again once the monitor lets go
                need_plan, busy_until = True, -np.inf
            if action == "resume":  # let go beside the arm: its next plan is gentle, in every case,
                early = True
                if yielded_s is None:  # and waits (a while) for a way free of the forecast arm
                    yielded_s = t
            if protective:
                continue
        if t < busy_until or (case == "no-human" and not need_plan):
            continue
        fc = fc if foresee else arms.forecast(case, frame)
        forecasts[-1] = fc
        replanner.reference = traj  # the arm's approach (monitor steering) is measured along the robot's way
        st = replanner.spacetime(replanner.steering(fc)) if fc is not None else None
        hard = replanner.spacetime(replanner.hard_part(fc)) if fc is not None else None
        # the envelope, only where it is wider than the steering forecast (off: nothing more to check)
        env = replanner.spacetime(replanner.steering(fc, wide=True)) if fc is not None and envelope else None
        soft = wide = False
        if need_plan:
            reason = "initial" if not run.events else "retry"
        elif hard is not None and not replanner.free(traj, t, hard, static=False):
            reason = "arm"
        elif st is not None and k >= next_try and not replanner.free(traj, t, st, static=False):
            reason, soft = "arm", True  # met beyond the hard part: look for a way round, keep going if none
        elif env is not None and k >= next_try and not replanner.free(traj, t, env, static=False):
            reason, soft, wide = "arm", True, True  # in the arm's envelope: a way round it if there is one, else on
        else:
            measured = settings.latency == "measured"
            if slowed and k % RESUME_EVERY == 0:  # back to full speed once that is free again
                steer = replanner.spacetime(replanner.steering(fc, wide=True), settings.planning_padding_m / 2)

                def resumed(ts):  # the waypoints still ahead at ``ts``; no hurry: timed gently
                    ahead = traj.waypoints_after(ts)
                    return replanner.timed(np.vstack([q, ahead]), traj, ts, steer, gentle=True) if len(ahead) else None
                full, wall, lag = charged(resumed, t, measured)
                if full is not None:
                    traj, slowed, busy_until = full, False, t + lag
                    run.events.append(Event(t, "resume", "plan", wall, lag))
            elif settings.steering == "monitor" and fc is not None and k % RESUME_EVERY == 0:
                # a way round taken earlier: straight on once free
                direct, wall, lag = charged(lambda ts: replanner.rejoined(fc, traj, ts), t, measured)
                if direct is not None:
                    traj, busy_until = direct, t + lag
                    run.events.append(Event(t, "resume", "plan", wall, lag))
            continue
        nominal = 0.0 if not run.events else settings.planning_latency_s
        cont = replanner.continuation(traj, t, hard)
        wall0 = time.perf_counter()
        gentle = soft or early  # seen early, or after yielding early: no hurry
        new, path, speed, meets = replanner.plan(fc, cont, t + nominal, _seed(seed, len(run.events)),
                                                 traj.waypoints_after(t + nominal), thorough=not soft, gentle=gentle,
                                                 wide=wide)
        wall = time.perf_counter() - wall0
        latency = max(nominal, wall) if settings.latency == "measured" and run.events else nominal
        if new is not None and latency > nominal:  # the plan is late: follow it from where the robot is then
            new, meets = replanner.retimed(path, cont, t + latency, fc, speed, gentle, wide)
        waiting = yielded_s is not None and t - yielded_s < settings.yield_wait_s and cont is traj
        if wide and (new is None or meets < np.inf):
            traj, outcome = cont, "keep"  # no way round where the arm may be: on, the steering forecast watching
        elif soft and (new is None or meets < np.inf):
            # no plan free of the whole forecast: stop short of the arm early and smoothly, else go on
            stop = replanner.yielding(fc, cont, t + latency, _seed(seed, len(run.events), 2))
            traj, outcome = (stop, "yield") if stop is not None else (cont, "keep")
        elif waiting and (new is None or meets < np.inf):
            traj, outcome = cont, "wait"  # yielded, and still no way free of the forecast arm: wait on
            early = True  # it waited on the forecast: its next plan is in no hurry
        elif new is not None:
            traj, outcome = new, "plan"
            slowed = speed < 1.0
        elif fc is None:
            traj, outcome = cont.brake(t + latency), "stuck"
        else:
            traj, outcome = replanner.way_out(fc, cont, t + latency, _seed(seed, len(run.events), 1), traj)
        if soft:
            next_try = k + LOOK_AGAIN_EVERY
        if not run.events:
            run.initial = traj
        run.events.append(Event(t, reason, outcome, time.perf_counter() - wall0, latency))
        busy_until = t + latency
        need_plan = outcome not in ("plan", "keep")
        if outcome == "yield":
            yielded_s, early = t, True
        elif outcome != "wait":
            yielded_s, early = None, False
    run.times_s, run.q = np.array(times), np.array(qs)
    run.clearance_m, run.contact = np.array(clear), np.array(contact, bool)
    if case != "no-human":
        size = max((len(f.times_s) for f in forecasts if f is not None), default=1)
        run.forecast = np.full((len(forecasts), size, 3, 3), np.nan)
        run.widen = np.full((len(forecasts), size, 2), np.nan)
        for i, f in enumerate(forecasts):
            if f is not None:
                run.forecast[i, :len(f.times_s)], run.widen[i, :len(f.times_s)] = f.joints, f.widen
    return run

# --- metrics ------------------------------------------------------------------------------------------
def smoothness(q: np.ndarray, dt: float) -> tuple[float, float]:
    """Mean absolute joint acceleration (rad/s^2) and jerk (rad/s^3) per joint per step of ``q`` (N, dof)
    sampled every ``dt`` s, by finite differences (paper Table III); NaN if too short."""
    acc = np.diff(q, 2, axis=0) / dt**2
    jerk = np.diff(q, 3, axis=0) / dt**3
    return (float(np.abs(acc).mean()) if acc.size else float("nan"),
            float(np.abs(jerk).mean()) if jerk.size else float("nan"))


def arrival_s(traj: Trajectory, links: LinkCapsuleCheck, motion: np.ndarray, human: HumanSpec, cycles: int
              ) -> float | None:
    """When (s after the start) the true arm ``motion`` (T, 3, 3) m first comes within the safety margin
    of the robot following ``traj``, checked at each of the first ``cycles`` frames; None if never."""
    k = min(cycles, len(motion) - START_FRAME)
    times = np.arange(k) * DT_S
    truth = ArmForecast(0.0, times, motion[START_FRAME:START_FRAME + k], (human.upper_arm_radius, human.forearm_radius),
                        human.safety_margin, np.zeros((k, 2)))
    first = SpaceTimeChecker(links, truth, 0.0).first_collision(times, traj.positions(times))
    return None if first is None else float(times[first])


def task_plan(scene: Scene, settings: Settings, planner, seed: int) -> Trajectory | None:
    """The robot's plan with no person: from rest at the start to the goal among the obstacles alone, as
    the trial's first plan (``seed``) times it — the no-human case's initial trajectory. Every case's
    reaction lead is measured against it, so that the cases share one arrival (their own first plans
    differ with the arm each plans around, and with them when, or whether, the arm would arrive)."""
    hold = Trajectory.hold(scene.start, settings.limits, 0.0)
    return _Replanner(scene, settings, planner).plan(None, hold, 0.0, _seed(seed, 0), hold.waypoints_after(0.0))[0]


def onset_to_arrival_s(moving: np.ndarray | None, arrival: float | None) -> tuple[list[float] | None, float | None]:
    """The reach transports' onsets (s after the start) in the labels ``moving`` (T,) bool, and ``arrival``
    (s) minus the last of them at or before it: the most a forecast that foresees no onset can react
    ahead of the arm (it knows nothing of the reach that brings the arm before that reach starts).
    None where the labels, the arrival or such an onset are missing."""
    if moving is None:
        return None, None
    onsets = [float((f - START_FRAME) * DT_S) for f in bounds.reach_starts(moving) if f >= START_FRAME]
    before = [o for o in onsets if arrival is not None and o <= arrival + 1e-9]
    return onsets, (arrival - before[-1] if before else None)


def reaction_lead_s(run: CaseRun, arrival: float | None) -> float | None:
    """``arrival`` (s, see :func:`arrival_s` of the trial's :func:`task_plan`) minus the time of the first
    re-plan the arm caused; positive: the robot reacted before the arm arrived. None if either is missing."""
    first = next((e.t_s for e in run.events if e.reason in REACTIONS and e.outcome != "keep"), None)
    return None if first is None or arrival is None else arrival - first


def case_metrics(run: CaseRun, scene: Scene, reach_s: float | None, arrival: float | None,
                 resolution_rad: float) -> dict:
    """The metrics of one case run (keys :data:`METRICS`, plus ``completed``, ``arrival_s`` and ``events``)."""
    first = next((e.t_s for e in run.events if e.reason in REACTIONS and e.outcome != "keep"), None)
    acc, jerk = smoothness(run.q, DT_S)
    return {"contact_cycles": int(run.contact.sum()), "contact_time_s": float(run.contact.sum() * DT_S),
            "min_clearance_m": float(run.clearance_m.min()),
            "reaction_lead_s": reaction_lead_s(run, arrival), "arrival_s": arrival,
            "first_replan_after_reach_s": None if first is None or reach_s is None else first - reach_s,
            "replans": sum(e.outcome != "keep" for e in run.events[1:]), "retreats": sum(e.outcome == "retreat" for e in run.events),
            "completion_time_s": run.completion_s, "completed": run.completion_s is not None,
            "ee_path_length_m": planning.ee_path_length(scene.robot, run.q, resolution_rad),
            "mean_abs_acceleration_rad_s2": acc, "mean_abs_jerk_rad_s3": jerk,
            "events": [{"t_s": e.t_s, "reason": e.reason, "outcome": e.outcome, "latency_s": e.latency_s}
                       for e in run.events],
            "planning_wall_time_s": [e.wall_time_s for e in run.events]}


def summarise(values: list) -> dict:
    """mean, std (ddof 1; 0 for one value), min, median, max and n of the values that exist (None/NaN skipped)."""
    v = np.array([x for x in values if x is not None and np.isfinite(x)], float)
    if not len(v):
        return {"mean": None, "std": None, "min": None, "median": None, "max": None, "n": 0}
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else 0.0,
            "min": float(v.min()), "median": float(np.median(v)), "max": float(v.max()), "n": int(len(v))}


# --- what a viewer replays -----------------------------------------------------------------------------
def replay(runs: dict[str, CaseRun], motion: np.ndarray, human: HumanSpec) -> dict:
    """One trial, compactly, for ``hrcplan view --simulation``: at every cycle (``dt_s``), the true arm
    (shoulder, elbow, wrist; m, 3 decimals) and per case the robot's joints (rad, 4 decimals) and the
    arm the case checked against (held from its last check), at :data:`REPLAY_AHEAD_S` ahead where its
    forecast reaches: the pose and each bone's capsule radius (real radius + margin + widening, m)."""
    n = max(len(r.times_s) for r in runs.values())
    doc = {"dt_s": DT_S, "cycles": n, "arm_m": np.round(motion[START_FRAME:START_FRAME + n], 3).tolist(),
           "cases": {}}
    for case, r in runs.items():
        entry = {"q_rad": np.round(r.q, 4).tolist(), "completion_s": r.completion_s, "forecast": None}
        if r.forecast is not None:
            checked = np.isfinite(r.forecast[:, 0, 0, 0])
            last = np.maximum.accumulate(np.where(checked, np.arange(len(checked)), 0))  # held from the last check
            size = int(np.isfinite(r.forecast[:, :, 0, 0]).sum(axis=1).max())
            steps = sorted({min(int(round(a / DT_S)), size - 1) for a in REPLAY_AHEAD_S})
            radii = np.array([human.upper_arm_radius, human.forearm_radius]) + human.safety_margin
            entry["forecast"] = {"ahead_s": [k * DT_S for k in steps],
                                 "joints_m": np.round(r.forecast[last][:, steps], 3).tolist(),
                                 "radius_m": np.round(radii + r.widen[last][:, steps], 3).tolist()}
        doc["cases"][case] = entry
    return doc


# --- the experiment -----------------------------------------------------------------------------------
def load_predictor(spec: str | None = None):
    """The predictor in folder ``spec`` (None: the shipped one), on one torch thread (one small batch per
    cycle: threads only contend); an InputError naming the folder if it holds no readable predictor."""
    import torch

    from hrcplan.human.predictor import load_model

    torch.set_num_threads(1)
    return load_model(spec)


def simulate(scene: Scene, motion: str, cases: list[str], trials: int, seed: int, settings: Settings,
             progress=None, jsonl: Path | None = None) -> tuple[dict, list[dict[str, CaseRun]], list[np.ndarray]]:
    """Run every case on every trial. Returns the ``hrcplan.simulate/2`` document, the runs of each
    trial by case and the trials' motions (each (T, 3, 3) m). ``progress(trial, case)`` is called after
    each case run; each trial's document is also written to ``jsonl`` (one JSON line) as it finishes."""
    from hrcplan.io import to_json

    human = scene.workspace.human
    if human is None:
        raise InputError("the simulation needs a person in the workspace", scene.workspace.path, "human")
    if settings.latency not in LATENCIES:
        raise InputError(f"unknown latency {settings.latency!r}; expected {' or '.join(LATENCIES)}", key="--latency")
    check_reach_labels(motion, cases)
    motions, made, moves = trial_motions(motion, human, trials, seed, START_FRAME + settings.cycles,
                                         settings.placement_m, settings.heading_rad)

    planner = planning.get_planner(settings.planner, settings.planner_weights)
    links = LinkCapsuleCheck(scene.robot)
    predictor = load_predictor(settings.predictor) if "predicted" in cases else None
    docs, runs = [], []
    sink = open(jsonl, "w") if jsonl is not None else None
    for i, m in enumerate(motions):
        trial_seed = _seed(seed, i)
        arms = _Arms(m, human, settings, predictor, trial_seed, None if moves is None else moves[i])
        reach = reach_start_s(m)
        reference = task_plan(scene, settings, planner, trial_seed)  # the same clock for every case's lead
        arrival = arrival_s(reference, links, m, human, settings.cycles) if reference is not None else None
        by_case, metrics = {}, {}
        for c in cases:
            r = by_case[c] = run_case(c, scene, arms, settings, planner, trial_seed)
            metrics[c] = case_metrics(r, scene, reach, arrival, settings.resolution_rad)
            if progress is not None:
                progress(i, c)
        runs.append(by_case)
        if i == 0:
            record = replay(by_case, m, human)
        onsets, blind = onset_to_arrival_s(None if moves is None else moves[i], arrival)
        docs.append({"trial": i, **made[i], "reach_start_s": reach, "reach_onsets_s": onsets,
                     "onset_to_arrival_s": blind, "cases": metrics})
        if sink is not None:
            sink.write(to_json(docs[-1]) + "\n")
            sink.flush()
    if sink is not None:
        sink.close()
    summary = {c: {**{k: summarise([d["cases"][c][k] for d in docs]) for k in METRICS},
                   "collision_free_trials": sum(d["cases"][c]["contact_cycles"] == 0 for d in docs),
                   "completed_trials": sum(d["cases"][c]["completed"] for d in docs)} for c in cases}
    doc = {"schema": SCHEMA, "workspace": str(scene.workspace.path), "motion": motion, "cases": cases,
           "ablations": {c: ABLATIONS[c] for c in cases if c in ABLATIONS}, "lead_in_s": settings.lead_in_s,
           "trials": trials, "seed": seed, "planner": settings.planner, "planner_weights": settings.planner_weights,
           "predictor": settings.predictor or "shipped", "rate_hz": 1.0 / DT_S,
           "start_s": START_FRAME * DT_S, "horizon_s": settings.horizon_s,
           "latency": settings.latency, "planning_latency_s": settings.planning_latency_s,
           "time_limit_s": settings.time_limit_s, "samples": settings.samples,
           "placement_m": settings.placement_m, "heading_rad": settings.heading_rad,
           "velocity_limit_rad_s": settings.limits.velocity, "acceleration_limit_rad_s2": settings.limits.acceleration,
           "jerk_limit_rad_s3": settings.limits.jerk,
           "safety_acceleration_limit_rad_s2": settings.safety_limits.acceleration,
           "safety_jerk_limit_rad_s3": settings.safety_limits.jerk,
           "safety_velocity_limit_rad_s": settings.safety_limits.velocity,
           "predicted_approach_s": settings.predicted_approach_s,
           "predicted_approach_widened": settings.predicted_approach_widened, "commit_s": settings.commit_s,
           "steering": settings.steering, "steer_reaction_s": settings.steer_response_s,
           "steer_spread": settings.steer_spread_share,
           "steer_widened_s": settings.steer_widened_s, "envelope_s": settings.envelope_s, "yield_scale": settings.yield_scale,
           "yield_gain_s": settings.yield_gain_s, "yield_wait_s": settings.yield_wait_s, "summary": summary,
           "onset_to_arrival_s": summarise([d["onset_to_arrival_s"] for d in docs]),
           "per_trial": docs, "replay": {"trial": 0, **record}}
    return doc, runs, motions
