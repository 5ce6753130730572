"""Varied synthetic arm motion for training and testing the predictor (25 Hz, world frame).

Where the paper's motions A and B (:func:`hrcplan.human.motions.synthetic_motion`) are one
person at one bench doing two tasks, :func:`varied_motion` draws a whole scene per seed:

* the person: upper arm 0.26-0.36 m, forearm 0.22-0.30 m, shoulder 1.15-1.55 m high, standing
  anywhere within 2 m of the origin facing any heading, working with the right or the left arm;
* the bench: 0.20-0.45 m below the shoulder, a work spot on it and 1-4 more targets (tool box,
  parts, a shelf) anywhere within reach;
* a timeline of work cycles until the trial ends: a dwell at a spot — screwdriving work (at times
  followed by a still pause) at the work spot, a grab (a hold with a dip) elsewhere, the arm
  resting at the side — then a minimum-jerk reach through a lifted via point at a per-trial pace
  to the next spot; three dwells in ten are instead an irregular break (still or idle
  fidgeting, 2-6 s);
* cues a person gives before a reach, as real bench work has them (the old generator started
  reaches at random from a still arm, with nothing observed to announce them):
  - a work rhythm: each person's dwell at a spot has their own mean (2.0-7.1 s at the work spot,
    longer for a slower person; 0.2-0.4 of it for a grab) and varies 15-25 % about it
    (lognormal), so the chance that a reach starts grows with the time spent at the spot;
  - an anticipatory lead-in (:func:`hrcplan.human.motions.add_lead_ins`): the hand lifts 1-3 cm,
    partly toward the target, over 0.15-0.4 s before the transport and blends into it;
  the reach labels (``with_moves``) mark the transport alone, so a window that ends in a lead-in
  counts as an onset (:func:`hrcplan.human.evaluation.window_types`), now one with a cue;
* the body: sway, occasional walking sway (a 0.8-1.1 Hz step rhythm), steps of 0.1-0.4 m and
  turns of up to 30 deg that carry the arm along, a lean into reaches, a small tremor, a slowly
  varying elbow swivel.

Capture noise, marker dropouts and capture rates are not drawn here: training adds them to the
observed part of each window (:func:`hrcplan.human.training.corrupt`), so targets stay clean.
"""

from __future__ import annotations

import numpy as np

from hrcplan.human.arm import rot_z
from hrcplan.human.motions import DT_S, DURATION_S, RATE_HZ, _min_jerk, _smooth_noise, add_lead_ins, arm_ik


def _within_reach(p: np.ndarray, reach: float) -> np.ndarray:
    d = np.linalg.norm(p)
    return p if d <= reach else p * (reach / d)


def _targets(rng: np.random.Generator, reach: float, drop: float) -> dict[str, np.ndarray]:
    """Spots as (forward, lateral outward, up) offsets from the shoulder, m, all within ``reach``."""
    spots = {"work": np.array([rng.uniform(0.18, 0.42), rng.uniform(-0.15, 0.20), -drop + rng.uniform(0.02, 0.10)]),
             "rest": np.array([rng.uniform(0.0, 0.08), rng.uniform(0.02, 0.10), -0.97 * reach])}
    for i in range(rng.integers(1, 5)):
        spots[f"t{i}"] = np.array([rng.uniform(0.0, 0.55), rng.uniform(-0.35, 0.55), rng.uniform(-drop, 0.25)])
    return {k: _within_reach(v, 0.93 * reach) for k, v in spots.items()}


def _dwell(rng: np.random.Generator, mean_s: float, cv: float) -> float:
    """A lognormal duration, s, with mean ``mean_s`` and coefficient of variation ``cv``."""
    sigma = np.sqrt(np.log1p(cv**2))
    return float(mean_s * np.exp(sigma * rng.standard_normal() - sigma**2 / 2))


def _phases(rng: np.random.Generator, spots: dict[str, np.ndarray], duration_s: float) -> list[tuple]:
    """("work"|"hold"|"still"|"fidget", spot, s) and ("move", from, to, s) until ``duration_s``.

    A work cycle: a dwell at a spot whose length is this person's own (lognormal, mean ``cycle`` at
    the work spot and at the rest spot, 0.2-0.4 of it for a grab elsewhere, coefficient of variation
    15-25 %), then a reach to the next spot. Three dwells in ten are instead an irregular break
    (still or fidgeting, 2-6 s) that no rhythm announces, after which the next dwell starts. The
    trial starts part-way through a dwell.
    """
    pace = rng.uniform(0.6, 1.6)  # this person's speed
    cycle = rng.uniform(2.5, 5.5) / np.sqrt(pace)  # this person's mean dwell at the work spot, s (2.0-7.1 s)
    grab = rng.uniform(0.2, 0.4) * cycle
    cv = rng.uniform(0.15, 0.25)
    others = [k for k in spots if k not in ("work",)]
    here, t, out = "work" if rng.random() < 0.7 else str(rng.choice(list(spots))), 0.0, []
    elapsed = rng.uniform(0.0, 1.0)  # the share of the first dwell already over when the trial starts
    while t < duration_s:
        if rng.random() < 0.3:  # a break
            dwell = [(str(rng.choice(["still", "fidget"])), here, rng.uniform(2.0, 6.0))]
        else:
            length = _dwell(rng, grab if here not in ("work", "rest") else cycle, cv) * (1.0 - elapsed)
            if here == "work":
                split = rng.uniform(0.5, 0.8) if rng.random() < 0.25 else 1.0  # work, then a still pause
                dwell = [("work", here, split * length), ("still", here, (1.0 - split) * length)]
            elif here == "rest":
                dwell = [("still", here, length)]
            else:
                dwell = [("hold", here, length)]
            to = "work" if here != "work" and rng.random() < 0.5 else str(rng.choice([k for k in others if k != here]))
            dist = np.linalg.norm(spots[to] - spots[here])
            dwell.append(("move", here, to, (0.45 + 1.6 * dist) / pace * rng.uniform(0.85, 1.15)))
            here = to
        elapsed = 0.0
        for phase in dwell:
            if phase[-1] > 0:
                out.append(phase)
                t += phase[-1]
    return out


def _wrist_path(rng: np.random.Generator, spots: dict[str, np.ndarray], t: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """The wrist (T, 3) in the body frame (forward, lateral, up) relative to the shoulder, m, with the
    reaches' lead-ins (:func:`hrcplan.human.motions.add_lead_ins`), and which frames (T,) bool lie in
    a reach's transport ("move" phase)."""
    out, moving = np.empty((len(t), 3)), np.zeros(len(t), bool)
    start, reaches = 0.0, []
    for phase in _phases(rng, spots, t[-1] + DT_S):
        seconds = phase[-1]
        sel = (t >= start) & (t < start + seconds)
        count = int(sel.sum())
        local = t[sel] - start
        tau = local / seconds
        if phase[0] == "move":
            p0, p1 = spots[phase[1]], spots[phase[2]]
            via = (p0 + p1) / 2 + np.r_[rng.normal(0.0, 0.03, 2), rng.uniform(0.0, 0.12)]
            ctrl = 2.0 * via - (p0 + p1) / 2
            s = _min_jerk(tau)[:, None]
            out[sel] = (1 - s) ** 2 * p0 + 2 * s * (1 - s) * ctrl + s**2 * p1
            moving[sel] = True
            reaches.append((start, seconds, p0, p1))
        elif count == 0:
            pass
        elif phase[0] == "hold":
            out[sel] = spots[phase[1]] - rng.uniform(0.01, 0.03) * np.sin(np.pi * tau)[:, None] ** 2 * [0, 0, 1.0]
        elif phase[0] == "still":
            out[sel] = spots[phase[1]]
        elif phase[0] == "fidget":
            ramp = (_min_jerk(local / 0.3) * _min_jerk((seconds - local) / 0.3))[:, None]
            wander = _smooth_noise(rng, count, 3, rng.uniform(0.01, 0.04), rng.uniform(0.03, 0.1))
            out[sel] = spots[phase[1]] + ramp * (wander - wander[:1])
        else:  # work: screwdriving circles that fade in and out
            ramp = (_min_jerk(local / 0.4) * _min_jerk((seconds - local) / 0.4))[:, None]
            phi = 2 * np.pi * rng.uniform(1.0, 2.4) * local + rng.uniform(0, 2 * np.pi)
            radius = rng.uniform(0.004, 0.02)
            circle = radius * np.stack([np.cos(phi), np.sin(phi), 0.3 * np.sin(2 * phi)], axis=-1)
            out[sel] = spots[phase[1]] + ramp * circle
        start += seconds
    return add_lead_ins(out, t, reaches, rng, np.array([0.0, 0.0, 1.0])), moving


def _body(rng: np.random.Generator, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shoulder displacement (T, 3), m, and heading change (T,), rad, of the body over the trial."""
    n = len(t)
    freq = rng.uniform(0.15, 0.35, 2)
    amp = rng.uniform(0.002, 0.01)
    disp = amp * np.stack([np.sin(2 * np.pi * freq[0] * t + rng.uniform(0, 6.3)),
                           np.sin(2 * np.pi * freq[1] * t + rng.uniform(0, 6.3)), np.zeros(n)], axis=-1)
    turn = np.zeros(n)
    for _ in range(rng.poisson(0.6)):  # steps and turns
        t0, length = rng.uniform(0.0, t[-1]), rng.uniform(0.6, 1.4)
        s = _min_jerk((t - t0) / length)
        direction = rng.uniform(0, 2 * np.pi)
        disp += rng.uniform(0.1, 0.4) * s[:, None] * [np.cos(direction), np.sin(direction), 0.0]
        turn += rng.uniform(-0.5, 0.5) * s
    if rng.random() < 0.2:  # walking sway: a step rhythm in the shoulder for a while
        t0, t1 = np.sort(rng.uniform(0.0, t[-1], 2))
        window = _min_jerk((t - t0) / 0.5) * _min_jerk((t1 - t) / 0.5)
        f = rng.uniform(0.8, 1.1)
        disp += window[:, None] * np.stack([0.004 * np.sin(4 * np.pi * f * t), 0.015 * np.sin(2 * np.pi * f * t),
                                            0.01 * np.abs(np.sin(2 * np.pi * f * t))], axis=-1)
    return disp, turn


def varied_motion(seed: int, duration_s: float = DURATION_S, with_moves: bool = False
                  ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """One varied trial (see the module docstring) -> joints (T, 3, 3), m, world frame, 25 Hz;
    with ``with_moves`` also which frames (T,) bool lie in a reach (a "move" phase)."""
    rng = np.random.default_rng([seed, 7919])
    t = np.arange(int(round(duration_s * RATE_HZ))) * DT_S
    upper, fore = rng.uniform(0.26, 0.36), rng.uniform(0.22, 0.30)
    side = 1.0 if rng.random() < 0.6 else -1.0  # right arm or left arm
    heading0 = rng.uniform(0, 2 * np.pi)
    origin = np.r_[rng.uniform(-2.0, 2.0, 2), rng.uniform(1.15, 1.55)]
    reach = upper + fore
    spots = _targets(rng, reach, rng.uniform(0.20, 0.45))
    local, moving = _wrist_path(rng, spots, t)  # (forward, lateral outward, up)
    disp, turn = _body(rng, t)
    lean = 0.06 * (local - spots["work"]) * [1, 1, 0.5]
    heading = heading0 + turn
    rot = rot_z(heading)  # body frame (forward, left, up) -> world
    to_body = np.array([1.0, -side, 1.0])  # lateral outward is the person's right (-left) for a right arm
    shoulder = origin + disp + np.einsum("tij,tj->ti", rot, lean * to_body)
    wrist_local = local * to_body + _smooth_noise(rng, len(t), 3, 0.0012, 0.35)
    wrist = shoulder + np.einsum("tij,tj->ti", rot, wrist_local)
    reference = np.einsum("tij,j->ti", rot, np.array([0.0, -0.5 * side, -1.0]) / np.sqrt(1.25))
    swivel = rng.normal(0.0, 0.2) + _smooth_noise(rng, len(t), 1, 0.08, 0.03)[:, 0]
    joints = arm_ik(shoulder, wrist, upper, fore, side * swivel, reference)
    return (joints, moving) if with_moves else joints
