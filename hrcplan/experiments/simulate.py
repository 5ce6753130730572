"""The dynamic disassembly scenario (paper Sec. V-B, Figs. 7-8, Table III): the person replays an arm
motion while the robot carries a part from the task's start to its goal, in three cases —
``no-human`` (the arm is ignored), ``current`` (the arm's current pose, with the safety margin) and
``predicted`` (the current pose and the predictor's K Monte Carlo samples over the 2 s horizon,
merged per step into one envelope by the checker).

The loop runs at the 25 Hz observation rate. Each cycle the robot's position on its time-
parameterised trajectory is measured against the TRUE arm (real radii, no margin) and, unless a
plan is being computed, the path still ahead is checked against the case's arm model; a collision
found there (or foreseen, in the predicted case) triggers a re-plan from the robot's state.

Re-planning policy (time counts): a plan costs a fixed ``planning_latency_s`` of simulated time (the
wall time is measured and reported, but not used, so a seed gives the same run on any machine).
Paths are followed rest to rest per segment, so a new path begins at rest: the planner plans from the
point where the robot comes to rest if it keeps moving on its old path for the latency and then
brakes along its segment; if that stretch is not free under the case's arm model, the robot brakes
at once and the plan starts from that stopping point. The new path starts when the robot is at rest
and the plan is ready. A failed plan leaves the robot at rest; it retries once the latency has
passed. The first plan (from rest at the start) is free.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hrcplan import planning
from hrcplan.collision import CollisionChecker, HumanArm
from hrcplan.errors import InputError
from hrcplan.experiments.trajectory import Limits, Trajectory
from hrcplan.human.motions import DT_S, KINDS, OBSERVED_STEPS, load_dataset, load_motion, synthetic_motion
from hrcplan.paths import shortcut
from hrcplan.scene import Scene
from hrcplan.workspace import HumanSpec

SCHEMA = "hrcplan.simulate/1"
CASES = ("no-human", "current", "predicted")
REACH_THRESHOLD_M = 0.05  # the reach starts when the wrist leaves its working spot by this much
START_FRAME = OBSERVED_STEPS  # the robot starts at 2 s, when a full observation exists
GOAL_TOL_RAD = 1e-6
METRICS = ("contact_cycles", "contact_time_s", "min_clearance_m", "first_replan_after_reach_s", "replans",
           "completion_time_s", "ee_path_length_m", "mean_abs_acceleration_rad_s2", "mean_abs_jerk_rad_s3")



@dataclass(frozen=True)
class Settings:
    """How the loop runs: limits, the planner by name, simulated planning cost and time limits (s),
    the simulated horizon after the start (s), the Monte Carlo samples K and the stride of the predicted
    steps the checker keeps (2: every 0.08 s of the 2 s horizon); each path the planner returns is
    shortcut (``shortcut_attempts``, :func:`hrcplan.paths.shortcut`) before it is executed. Plans are made
    with the arm's capsules widened by ``planning_padding_m`` beyond the margin the path ahead is checked
    with: a hysteresis, so a shortcut path that grazes the arm is not re-planned at its every tremor."""

    limits: Limits
    planner: str
    planning_latency_s: float = 0.2  # the paper's graph planner: 0.197 s per plan (Table I)
    time_limit_s: float = 2.0
    horizon_s: float = 14.0
    samples: int = 5
    predicted_stride: int = 2
    resolution_rad: float = 0.02
    shortcut_attempts: int = 100
    planner_weights: str | None = None  # trained weights for the planner (a folder from `train planner`)
    planning_padding_m: float = 0.03

    @property
    def cycles(self) -> int:
        return int(round(self.horizon_s / DT_S)) + 1


@dataclass
class Event:
    """A planner call at ``t_s`` (s after the start): why ("initial", "collision", "retry"), the outcome."""

    t_s: float
    reason: str
    success: bool
    wall_time_s: float


@dataclass
class CaseRun:
    """One case of one trial: per cycle ``times_s`` (N,), ``q`` (N, dof) rad, ``clearance_m`` (N,) to the
    true arm, ``contact`` (N,); the planner ``events``; ``completion_s`` (None if the goal was not
    reached); ``predicted`` (N, K, M', 3, 3) m, the samples the predicted case used (NaN when it did not
    predict that cycle) or None."""

    case: str
    times_s: np.ndarray
    q: np.ndarray
    clearance_m: np.ndarray
    contact: np.ndarray
    events: list[Event] = field(default_factory=list)
    completion_s: float | None = None
    predicted: np.ndarray | None = None


# --- the person's motion ------------------------------------------------------------------------------
def parse_cases(text: str) -> list[str]:
    """"no-human,current,predicted" -> the cases, in the given order, each once."""
    cases = list(dict.fromkeys(c.strip() for c in text.split(",") if c.strip()))
    bad = [c for c in cases if c not in CASES]
    if bad or not cases:
        raise InputError(f"unknown case {bad[0] if bad else text!r}; expected a comma-separated subset of "
                         f"{', '.join(CASES)}", key="--cases")
    return cases


def trial_motions(motion: str, human: HumanSpec, trials: int, seed: int, frames: int) -> tuple[list[np.ndarray], list]:
    """The person's motion for each trial, each (frames, 3, 3) m at 25 Hz, and what made it.

    ``motion``: "A"/"B" (a synthetic trial per seed drawn from ``seed``), a motion dataset .npz (trial i
    replays its trajectory i mod N) or a captured file (the same motion every trial). A motion shorter
    than ``frames`` holds its last pose.
    """
    if trials < 1:
        raise InputError(f"must be >= 1, got {trials}", key="--trials")
    if motion in KINDS:
        seeds = np.random.SeedSequence(seed).generate_state(trials).astype(np.int64).tolist()
        duration = frames * DT_S
        return [synthetic_motion(motion, human, s, duration) for s in seeds], seeds
    path = Path(motion)
    if motion != "-" and not path.is_file():  # "-": a captured motion as text on standard input
        raise InputError(f"unknown motion {motion!r}: expected {' or '.join(KINDS)} or a motion file", key="--motion")
    if path.suffix.lower() == ".npz":
        motions, _ = load_dataset(path)
        picked = [motions[i % len(motions)] for i in range(trials)]
        sources = [f"{path.name}[{i % len(motions)}]" for i in range(trials)]
    else:
        picked, sources = [load_motion(path)] * trials, [path.name] * trials
    padded = [np.concatenate([m, np.repeat(m[-1:], max(0, frames - len(m)), axis=0)])[:frames] for m in picked]
    if len(padded[0]) <= START_FRAME:
        raise InputError(f"the motion must be longer than {START_FRAME * DT_S:g} s", path)
    return padded, sources


def reach_start_s(motion: np.ndarray) -> float | None:
    """When the reach begins (s after the start): the first frame whose wrist is more than
    :data:`REACH_THRESHOLD_M` from its mean over the observed 2 s before the start; None if never."""
    wrist = motion[:, 2]
    home = wrist[:START_FRAME + 1].mean(axis=0)
    away = np.flatnonzero(np.linalg.norm(wrist[START_FRAME:] - home, axis=1) > REACH_THRESHOLD_M)
    return float(away[0] * DT_S) if len(away) else None


# --- the loop -----------------------------------------------------------------------------------------
class _Arms:
    """The arm models of one trial: true capsules per frame, the case's checker per frame."""

    def __init__(self, scene: Scene, motion: np.ndarray, settings: Settings, predictor, seed: int):
        self.scene, self.motion, self.settings, self.predictor, self.seed = scene, motion, settings, predictor, seed
        h = scene.workspace.human
        self.human = h
        self.radii = (h.upper_arm_radius, h.forearm_radius)
        self.steps = np.arange(settings.predicted_stride - 1, predictor.config.predicted, settings.predicted_stride) \
            if predictor is not None else None

    def truth(self, frame: int) -> CollisionChecker:
        return CollisionChecker(self.scene.robot, [], HumanArm(self.motion[frame], self.radii), self_collision=False)

    def predict(self, frame: int) -> np.ndarray:
        """(K, M', 3, 3): the predictor's samples at the kept steps, from the 2 s observed up to ``frame``."""
        obs = self.motion[frame - OBSERVED_STEPS + 1:frame + 1]
        pred = self.predictor.predict(obs, self.settings.samples, int(self.seed * 100003 + frame),
                                      lengths=(self.human.upper_arm_length, self.human.forearm_length))
        return pred.joints[:, self.steps]

    def checker(self, case: str, frame: int, predicted: np.ndarray | None, padding: float = 0.0) -> CollisionChecker:
        """The case's arm at ``frame``: the current pose, or now and the ``predicted`` samples; capsules
        carry the safety margin plus ``padding`` (m)."""
        if case == "no-human":
            return self.scene.checker
        now = self.motion[frame]
        if case == "current":
            arm = HumanArm.from_spec(self.human, now)
        else:
            arm = HumanArm.now_and_ahead(self.human, now, predicted, (self.steps + 1) * DT_S)
        return self.scene.checker.with_human(arm.with_margin(arm.margin + padding))


def _seed(*parts: int) -> int:
    return int(np.random.SeedSequence([int(p) for p in parts]).generate_state(1)[0])


def run_case(case: str, scene: Scene, arms: _Arms, settings: Settings, planner, seed: int) -> CaseRun:
    """Simulate one case on one trial's motion (see the module docstring for the policy)."""
    dt, n = DT_S, settings.cycles
    n = min(n, len(arms.motion) - START_FRAME)
    goal = scene.goal
    traj = Trajectory([], scene.start, settings.limits, 0.0)
    need_plan, busy_until = True, -np.inf
    times, qs, clear, contact, predicted = [], [], [], [], []
    run = CaseRun(case, np.zeros(0), np.zeros((0, scene.robot.dof)), np.zeros(0), np.zeros(0, bool))
    for k in range(n):
        t, frame = k * dt, START_FRAME + k
        q = traj.position(t)
        truth = arms.truth(frame)
        times.append(t)
        qs.append(q)
        clear.append(truth.clearance(q)[0])
        contact.append(truth.in_collision(q))
        pred = None
        if not need_plan and t >= traj.t_end and np.max(np.abs(q - goal)) <= GOAL_TOL_RAD:
            run.completion_s = t
            predicted.append(None)
            break
        if t < busy_until or (case == "no-human" and not need_plan):
            predicted.append(None)
            continue
        if case == "predicted":
            pred = arms.predict(frame)
        predicted.append(pred)
        checker = arms.checker(case, frame, pred)
        if need_plan:
            reason = "initial" if not run.events else "retry"
        elif checker.first_invalid(traj.remaining_path(t), settings.resolution_rad) is not None:
            reason = "collision"
        else:
            continue
        latency = 0.0 if not run.events else settings.planning_latency_s
        cont = traj.brake(t + latency)
        if latency > 0 and checker.first_invalid(cont.remaining_path(t), settings.resolution_rad) is not None:
            cont = traj.brake(t)
        padded = arms.checker(case, frame, pred, settings.planning_padding_m)
        problem = planning.PlanningProblem(padded, cont.final, goal, settings.time_limit_s,
                                           _seed(seed, CASES.index(case), len(run.events)),
                                           resolution_rad=settings.resolution_rad)
        wall = time.perf_counter()
        ends_free = padded.valid_batch(np.array([problem.start, goal])).all()  # else no planner can succeed
        outcome = planning.solve(planner, problem) if ends_free else None
        success = outcome is not None and outcome.success
        run.events.append(Event(t, reason, success, time.perf_counter() - wall))
        busy_until = t + latency
        need_plan = not success
        if success:
            path = shortcut(outcome.result.path, padded, settings.resolution_rad,
                            np.random.default_rng(problem.seed), settings.shortcut_attempts)
            traj = cont.then(Trajectory.from_path(path, settings.limits, max(cont.t_end, t + latency)))
        else:
            traj = cont
    run.times_s, run.q = np.array(times), np.array(qs)
    run.clearance_m, run.contact = np.array(clear), np.array(contact, bool)
    if case == "predicted":
        shape = next((p.shape for p in predicted if p is not None), (settings.samples, 0, 3, 3))
        run.predicted = np.stack([p if p is not None else np.full(shape, np.nan) for p in predicted])
    return run


# --- metrics ------------------------------------------------------------------------------------------
def smoothness(q: np.ndarray, dt: float) -> tuple[float, float]:
    """Mean absolute joint acceleration (rad/s^2) and jerk (rad/s^3) per joint per step of ``q`` (N, dof)
    sampled every ``dt`` s, by finite differences (paper Table III); NaN if too short."""
    acc = np.diff(q, 2, axis=0) / dt**2
    jerk = np.diff(q, 3, axis=0) / dt**3
    return (float(np.abs(acc).mean()) if acc.size else float("nan"),
            float(np.abs(jerk).mean()) if jerk.size else float("nan"))


def case_metrics(run: CaseRun, scene: Scene, reach_s: float | None, resolution_rad: float) -> dict:
    """The metrics of one case run (keys :data:`METRICS`, plus ``completed`` and ``events``)."""
    first = next((e.t_s for e in run.events if e.reason == "collision"), None)
    acc, jerk = smoothness(run.q, DT_S)
    return {"contact_cycles": int(run.contact.sum()), "contact_time_s": float(run.contact.sum() * DT_S),
            "min_clearance_m": float(run.clearance_m.min()),
            "first_replan_after_reach_s": None if first is None or reach_s is None else first - reach_s,
            "replans": max(0, len(run.events) - 1),
            "completion_time_s": run.completion_s, "completed": run.completion_s is not None,
            "ee_path_length_m": planning.ee_path_length(scene.robot, run.q, resolution_rad),
            "mean_abs_acceleration_rad_s2": acc, "mean_abs_jerk_rad_s3": jerk,
            "events": [{"t_s": e.t_s, "reason": e.reason, "success": e.success} for e in run.events],
            "planning_wall_time_s": [e.wall_time_s for e in run.events]}


def summarise(values: list) -> dict:
    """mean, std (ddof 1; 0 for one value), min, max and n of the values that exist (None/NaN skipped)."""
    v = np.array([x for x in values if x is not None and np.isfinite(x)], float)
    if not len(v):
        return {"mean": None, "std": None, "min": None, "max": None, "n": 0}
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else 0.0,
            "min": float(v.min()), "max": float(v.max()), "n": int(len(v))}


# --- the experiment -----------------------------------------------------------------------------------
def simulate(scene: Scene, motion: str, cases: list[str], trials: int, seed: int, settings: Settings,
             progress=None) -> tuple[dict, list[dict[str, CaseRun]], list[np.ndarray]]:
    """Run every case on every trial. Returns the ``hrcplan.simulate/1`` document, the runs of each
    trial by case and the trials' motions (each (T, 3, 3) m). ``progress(trial)`` is called after each."""
    human = scene.workspace.human
    if human is None:
        raise InputError("the simulation needs a person in the workspace", scene.workspace.path, "human")
    motions, sources = trial_motions(motion, human, trials, seed, START_FRAME + settings.cycles)
    planner = planning.get_planner(settings.planner, settings.planner_weights)
    predictor = None
    if "predicted" in cases:
        import torch

        from hrcplan.human.predictor import load_shipped

        torch.set_num_threads(1)  # one small batch per cycle: threads only contend
        predictor = load_shipped()
    docs, runs = [], []
    for i, m in enumerate(motions):
        trial_seed = _seed(seed, i)
        arms = _Arms(scene, m, settings, predictor, trial_seed)
        reach = reach_start_s(m)
        by_case = {c: run_case(c, scene, arms, settings, planner, trial_seed) for c in cases}
        runs.append(by_case)
        docs.append({"trial": i, "motion": sources[i], "reach_start_s": reach,
                     "cases": {c: case_metrics(r, scene, reach, settings.resolution_rad) for c, r in by_case.items()}})
        if progress is not None:
            progress(i)
    summary = {c: {**{k: summarise([d["cases"][c][k] for d in docs]) for k in METRICS},
                   "collision_free_trials": sum(d["cases"][c]["contact_cycles"] == 0 for d in docs),
                   "completed_trials": sum(d["cases"][c]["completed"] for d in docs)} for c in cases}
    doc = {"schema": SCHEMA, "workspace": str(scene.workspace.path), "motion": motion, "cases": cases,
           "trials": trials, "seed": seed, "planner": settings.planner, "planner_weights": settings.planner_weights, "rate_hz": 1.0 / DT_S,
           "start_s": START_FRAME * DT_S, "horizon_s": settings.horizon_s,
           "planning_latency_s": settings.planning_latency_s, "time_limit_s": settings.time_limit_s,
           "samples": settings.samples, "predicted_stride": settings.predicted_stride,
           "velocity_limit_rad_s": settings.limits.velocity, "acceleration_limit_rad_s2": settings.limits.acceleration,
           "summary": summary, "per_trial": docs}
    return doc, runs, motions
