"""A reference for how far any predictor of a labelled motion dataset can get below zero velocity.

The plan oracle knows more than an observation shows: the path of the reach under way (to its end,
then held there, as :func:`~hrcplan.human.evaluation.reach_oracle`) and, when the arm is not reaching
at the last observed frame, the path of the next reach, whatever it will be (target, speed,
shape). What it does not know is when that reach starts: it predicts, per step and joint, the
geometric median (the point that minimises the expected distance) of where the arm would be for
each onset delay, weighted by the delays seen in other trajectories of the dataset after a dwell
as old as the observed one (the dwell's clock is what an observation does show). A predictor that
times onsets no better than that prior cannot beat this oracle's ADE in expectation, whatever it
knows of targets (on a test split a reference, not a strict bound: the prior is counted on other
trials, and after a reach under way the oracle holds its end, not knowing a next reach inside the horizon).
While a reach is more likely not to have started by a step than to have started, the median is the
resting pose: the zero-velocity prediction. ``exact_within`` also tells it the onset of a reach that
starts within the lead-in (a cue an observation may show), which makes the bound more generous.
"""

from __future__ import annotations

import numpy as np

from hrcplan.human.arm import ELBOW, WRIST

LEAD_IN_STEPS = 10  # 0.4 s: the generator's lead-in starts 0.15-0.4 s before the transport
DWELL_EDGES = (10, 20, 30, 40, 50)  # frames since the last reach frame (0.4 s bins; >= 50: none observed)
WEISZFELD_ITERATIONS = 30


def reach_starts(moving: np.ndarray) -> np.ndarray:
    """The first frames of the reaches in the labels ``moving`` (T,) bool."""
    return np.flatnonzero(moving & ~np.r_[False, moving[:-1]])


def window_clock(moving: np.ndarray, observed: int, stride: int, length: int
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per window of one trajectory's reach labels ``moving`` (T,) bool, cut as ``cut_windows`` cuts
    them: whether a reach is under way at the last observed frame, the frames from that frame to the
    next reach's first frame (a large number if none follows) and the dwell clock (frames since the
    last reach frame, ``observed`` if none in the observation)."""
    moving = np.asarray(moving, bool)
    starts = reach_starts(moving)
    under_way, delay, dwell = [], [], []
    for s in range(0, len(moving) - length + 1, stride):
        now = s + observed - 1
        under_way.append(moving[now])
        later = starts[starts > now]
        delay.append(later[0] - now if len(later) else 10 ** 6)
        seen = np.flatnonzero(moving[s:now + 1])
        dwell.append(now - s - seen[-1] if len(seen) else observed)
    return np.array(under_way), np.array(delay), np.array(dwell)


def onset_prior(delay: np.ndarray, dwell: np.ndarray, horizon: int) -> np.ndarray:
    """P(the next reach starts ``d`` steps ahead | dwell bin), (bins, horizon + 1): column d - 1 for d =
    1..horizon, the last column for later than the horizon; from windows with no reach under way."""
    bins = np.digitize(dwell, DWELL_EDGES)
    prior = np.zeros((len(DWELL_EDGES) + 1, horizon + 1))
    np.add.at(prior, (bins, np.minimum(delay, horizon + 1) - 1), 1.0)
    empty = prior.sum(1) == 0
    prior[empty] = prior.sum(0)  # a dwell bin no window fell in: the pooled delays
    return prior / prior.sum(1, keepdims=True)


def _geometric_median(points: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Weighted geometric median (..., 3) of ``points`` (..., C, 3) with ``weights`` (..., C) (Weiszfeld)."""
    x = (weights[..., None] * points).sum(-2) / weights.sum(-1)[..., None]
    for _ in range(WEISZFELD_ITERATIONS):
        w = weights / np.maximum(np.linalg.norm(points - x[..., None, :], axis=-1), 1e-9)
        x = (w[..., None] * points).sum(-2) / w.sum(-1)[..., None]
    return x


def plan_oracle(traj: np.ndarray, moving: np.ndarray, now: int, horizon: int, prior: np.ndarray) -> np.ndarray:
    """The plan oracle's prediction (horizon, 3, 3) m for frames now + 1 .. now + horizon of one
    trajectory ``traj`` (T, 3, 3) with reach labels ``moving`` (T,); ``prior`` a row of
    :func:`onset_prior` (horizon + 1,) for the window's dwell bin."""
    moving = np.asarray(moving, bool)
    last = len(traj) - 1
    if moving[now]:  # the reach under way, to its end, then held
        ends = np.flatnonzero(~moving[now:now + horizon + 1])
        end = now + (ends[0] if len(ends) else horizon)
        idx = np.minimum(np.arange(now + 1, now + horizon + 1), end)
        return traj[np.minimum(idx, last)]
    starts = reach_starts(moving)
    later = starts[starts > now]
    if not len(later):
        return np.repeat(traj[now][None], horizon, axis=0)
    onset = later[0]
    steps = np.arange(1, horizon + 1)[:, None]  # m
    d = np.arange(1, horizon + 1)[None, :]  # a delay: the reach starts at now + d
    path = np.where(steps >= d, np.minimum(onset + steps - d, last), now)  # (M, D) frames
    points = np.concatenate([traj[path], np.repeat(traj[now][None, None], horizon, axis=0)], axis=1)  # (M, D+1, 3, 3)
    weights = np.concatenate([np.where(steps >= d, prior[None, :horizon], 0.0),
                              (1.0 - np.cumsum(prior[:horizon]))[:, None]], axis=1)  # P(d) or P(not yet)
    weights = np.maximum(weights, 0.0)
    return _geometric_median(points.transpose(0, 2, 1, 3), np.repeat(weights[:, None], 3, axis=1))


def _told_start(moving: np.ndarray, now: int, horizon: int, exact_within: int) -> int | None:
    """The first frame of the next reach in the labels ``moving`` (T,) bool if none is under way at frame
    ``now`` and it starts at most ``exact_within`` (and ``horizon``) steps ahead: the onset a lead-in
    read perfectly would tell; else None."""
    if moving[now]:
        return None
    later = reach_starts(moving)
    later = later[later > now]
    return int(later[0]) if len(later) and later[0] - now <= min(exact_within, horizon) else None


def told_onset(moving: np.ndarray, now: int, horizon: int, exact_within: int, prior: np.ndarray) -> np.ndarray:
    """``prior`` (horizon + 1,), or certainty of the delay if no reach is under way at frame ``now`` of the
    labels ``moving`` (T,) and the next starts at most ``exact_within`` (and ``horizon``) steps ahead."""
    start = _told_start(np.asarray(moving, bool), now, horizon, exact_within)
    return prior if start is None else np.eye(horizon + 1)[start - now - 1]


def reach_forecast(traj: np.ndarray, moving: np.ndarray, now: int, horizon: int, exact_within: int = 0) -> np.ndarray:
    """(horizon, 3, 3) m for frames now + 1 .. now + horizon of ``traj`` (T, 3, 3): the reach under way at
    ``now`` (labels ``moving`` (T,)) to its end, then held; the pose at ``now`` held (zero velocity) when
    none is under way, unless a reach starts at most ``exact_within`` steps ahead (:func:`told_onset`'s
    rule): the pose now until its onset, then that reach to its end, held there. What a predictor that
    extrapolates reaches under way perfectly but foresees no onset (or only within a lead-in it reads
    perfectly) would say: never anything past the end of the one reach it knows."""
    moving = np.asarray(moving, bool)
    last, start = len(traj) - 1, now if moving[now] else _told_start(moving, now, horizon, exact_within)
    if start is None:
        return np.repeat(traj[now][None], horizon, axis=0)
    ends = np.flatnonzero(~moving[start:])
    end = start + ends[0] if len(ends) else last  # the first frame after the reach
    steps = np.arange(now + 1, now + horizon + 1)
    return traj[np.minimum(np.where(steps < start, now, np.minimum(steps, end)), last)]


def plan_oracle_windows(trajs: list[np.ndarray], moves: list[np.ndarray], observed: int, horizon: int, stride: int,
                        prior: np.ndarray, exact_within: int = 0) -> np.ndarray:
    """:func:`plan_oracle` for every window (B, horizon, 3, 3) of ``trajs``, cut as ``cut_windows`` cuts
    them; a reach starting at most ``exact_within`` steps ahead is also known to start then (as if the
    lead-in announcing it were read perfectly)."""
    out = []
    for traj, moving in zip(trajs, moves):
        _, _, dwell = window_clock(moving, observed, stride, observed + horizon)
        bins = np.digitize(dwell, DWELL_EDGES)
        for k, s in enumerate(range(0, len(moving) - observed - horizon + 1, stride)):
            now = s + observed - 1
            out.append(plan_oracle(traj, moving, now, horizon, told_onset(moving, now, horizon, exact_within,
                                                                            prior[bins[k]])))
    return np.stack(out)


def ade(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Elbow + wrist ADE (B,) m of predictions against truth (B, M, 3, 3)."""
    return np.linalg.norm(pred - truth, axis=-1)[..., [ELBOW, WRIST]].mean(axis=1).sum(axis=-1)
