"""Human arm motions at 25 Hz: the paper's synthetic disassembly motions A and B, captured files.

All motions are joint arrays ``(T, 3, 3)``: frames x (shoulder, elbow, wrist) x xyz, metres,
world frame, sampled at :data:`RATE_HZ`.

Synthetic motions model a person standing across the workstation facing -x (the robot is at
the world origin) and working with the right arm (the person's right is +y). The wrist follows
a timeline of phases — work at the table with small screwdriving oscillations, minimum-jerk
reaches along smooth paths through a lifted via point, holds while grabbing — with seeded
variability of speed, targets and paths between trials and a small tremor. Every reach starts with
an anticipatory lead-in (:func:`add_lead_ins`): a slow 1-3 cm lift of the hand, partly toward the
target, over 0.15-0.4 s before the main transport, as real reaches do; the elbow comes from
an analytic two-link IK with a natural swivel (elbow below and outward), so the bone lengths
are exactly the :class:`~hrcplan.workspace.HumanSpec` lengths.
"""

from __future__ import annotations

import sys

from pathlib import Path
from typing import Callable

import numpy as np

from hrcplan.errors import InputError
from hrcplan.human.arm import bone_lengths
from hrcplan.io import atomic_save
from hrcplan.workspace import HumanSpec, MotionSource

RATE_HZ = 25.0
DT_S = 1.0 / RATE_HZ
OBSERVED_STEPS = 50  # 2 s of observation
DURATION_S = 12.0  # length of a synthetic trial
KINDS = ("A", "B")  # the paper's named tasks
VARIED = "varied"  # the label of varied_motion trials in a dataset
DATASET_SCHEMA = "hrcplan.motions/1"

# Wrist targets as offsets from the shoulder in world axes, m.
SPOTS = {
    "table": np.array([-0.25, -0.05, -0.33]),  # a: the hard disk being disassembled
    "toolbox": np.array([-0.20, 0.35, -0.27]),  # b
    "desktop": np.array([-0.33, -0.35, -0.10]),  # c
    "put": np.array([-0.28, 0.10, -0.33]),  # where motion B puts the part down, near a
}
LEAD_S = (0.15, 0.4)  # s: how long before a reach's transport its lead-in starts
LEAD_M = (0.01, 0.03)  # m: how far the hand has moved when the transport starts
_ELBOW_REFERENCE = np.array([0.0, 0.5, -1.0]) / np.sqrt(1.25)  # down and outward (+y, the right)

DEFAULT_HUMAN = HumanSpec(shoulder=(0.80, 0.0, 0.40), motion=MotionSource(synthetic="A"))


def _min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk time scaling s(tau), tau in [0, 1]: zero velocity and acceleration at both ends."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def _smooth_noise(rng: np.random.Generator, n: int, dims: int, std: float, alpha: float) -> np.ndarray:
    """Low-pass (exponential smoothing, factor ``alpha``) Gaussian noise (n, dims) scaled to ``std``."""
    white = rng.standard_normal((n, dims))
    out = np.empty_like(white)
    acc = white[0]
    for i in range(n):
        acc = (1.0 - alpha) * acc + alpha * white[i]
        out[i] = acc
    return out * (std / max(out.std(), 1e-12))


def add_lead_ins(wrist: np.ndarray, t: np.ndarray, reaches: list[tuple], rng: np.random.Generator,
                 up: np.ndarray) -> np.ndarray:
    """The wrist path (T, 3), m, with an anticipatory lead-in before each reach.

    Real reaches do not start from rest with the transport: the hand lifts off (unloads) and starts
    toward the target slowly first. Each reach ``(start_s, seconds, p0, p1)`` (transport from ``p0``
    to ``p1``, m, in the frame of ``wrist``) gets an offset along a blend of ``up`` (3,) and the
    reach direction that rises with a minimum-jerk profile over twice a lead time L (``LEAD_S``),
    centred on the transport's start, and fades out with the transport (so it ends at ``p1``). The
    hand has moved ``LEAD_M`` when the transport starts, at the profile's peak speed, so lead-in and
    transport blend without a stop. L is cut to the time since the previous reach ended; a lead-in
    shorter than 0.1 s is left out. Every reach draws the same numbers from ``rng``.
    """
    out = wrist.copy()
    previous_end = -np.inf
    for start, seconds, p0, p1 in reaches:
        lead, moved, lift = rng.uniform(*LEAD_S), rng.uniform(*LEAD_M), rng.uniform(0.3, 0.8)
        lead = min(lead, start - previous_end)
        previous_end = start + seconds
        if lead < 0.1:
            continue
        toward = (p1 - p0) / max(float(np.linalg.norm(p1 - p0)), 1e-9)
        direction = lift * up + (1.0 - lift) * toward
        direction /= np.linalg.norm(direction)
        rise = _min_jerk((t - (start - lead)) / (2.0 * lead))
        fade = 1.0 - _min_jerk((t - start) / seconds)
        out += (2.0 * moved) * (rise * fade)[:, None] * direction
    return out


def _timeline(kind: str, rng: np.random.Generator) -> list[tuple]:
    """Phases of one trial: ("work"|"hold", spot, seconds) and ("move", from, to, seconds)."""
    speed = rng.uniform(0.8, 1.25)  # a trial's pace
    first_work = rng.uniform(2.5, 5.0)
    if kind == "A":
        return [("work", "table", first_work),
                ("move", "table", "toolbox", rng.uniform(0.9, 1.3) / speed),
                ("hold", "toolbox", rng.uniform(0.4, 0.9)),
                ("move", "toolbox", "table", rng.uniform(0.9, 1.3) / speed),
                ("work", "table", np.inf)]
    return [("work", "table", first_work),
            ("move", "table", "desktop", rng.uniform(1.0, 1.4) / speed),
            ("hold", "desktop", rng.uniform(0.3, 0.7)),
            ("move", "desktop", "put", rng.uniform(0.9, 1.3) / speed),
            ("hold", "put", rng.uniform(0.3, 0.6)),
            ("move", "put", "table", rng.uniform(0.5, 0.8) / speed),
            ("work", "table", np.inf)]


def _wrist_offsets(kind: str, rng: np.random.Generator, t: np.ndarray, lead_rng: np.random.Generator
                   ) -> tuple[np.ndarray, np.ndarray]:
    """The wrist's path (T, 3) as offsets from the nominal shoulder, m, at times ``t`` (s), and which
    frames (T,) bool lie in a reach's transport (a "move" phase); ``lead_rng`` draws the lead-ins."""
    spots = {name: p + rng.normal(0.0, 0.015, 3) for name, p in SPOTS.items()}  # this trial's targets
    out, moving = np.empty((len(t), 3)), np.zeros(len(t), bool)
    start, reaches = 0.0, []
    for phase in _timeline(kind, rng):
        seconds = phase[-1]
        sel = (t >= start) & (t < start + seconds)
        tau = (t[sel] - start) / seconds if np.isfinite(seconds) else t[sel] - start
        if phase[0] == "move":
            p0, p1 = spots[phase[1]], spots[phase[2]]
            via = (p0 + p1) / 2 + np.r_[rng.normal(0.0, 0.02, 2), rng.uniform(0.05, 0.12)]
            ctrl = 2.0 * via - (p0 + p1) / 2  # quadratic Bezier through ``via`` at s = 0.5
            s = _min_jerk(tau)[:, None]
            out[sel] = (1 - s) ** 2 * p0 + 2 * s * (1 - s) * ctrl + s**2 * p1
            moving[sel] = True
            reaches.append((start, seconds, p0, p1))
        elif phase[0] == "hold":  # grab: a small dip and back
            dip = rng.uniform(0.01, 0.025)
            out[sel] = spots[phase[1]] - dip * np.sin(np.pi * tau)[:, None] ** 2 * np.array([0, 0, 1.0])
        else:  # work: screwdriving circles that fade in and out at the ends of the phase
            local = t[sel] - start
            ramp = _min_jerk(local / 0.4)
            if np.isfinite(seconds):
                ramp = ramp * _min_jerk((seconds - local) / 0.4)
            freq = rng.uniform(1.2, 2.2)
            radius = rng.uniform(0.006, 0.015)
            phi = 2 * np.pi * freq * local + rng.uniform(0, 2 * np.pi)
            circle = radius * np.stack([np.cos(phi), np.sin(phi), 0.3 * np.sin(2 * phi)], axis=-1)
            drift = _smooth_noise(rng, int(sel.sum()) or 1, 3, 0.006, 0.02)[: int(sel.sum())]
            out[sel] = spots[phase[1]] + ramp[:, None] * (circle + drift)
        start += seconds
    return add_lead_ins(out, t, reaches, lead_rng, np.array([0.0, 0.0, 1.0])), moving


def arm_ik(shoulder: np.ndarray, wrist: np.ndarray, upper_arm_length: float, forearm_length: float,
           swivel: np.ndarray | float = 0.0, reference: np.ndarray = _ELBOW_REFERENCE) -> np.ndarray:
    """Joints (T, 3, 3) of a two-link arm from shoulder and wrist positions (T, 3), m.

    The elbow sits on the circle of solutions at ``swivel`` (rad, (T,) or scalar) from the
    natural pose, the direction ``reference`` ((3,) or (T, 3) unit vector; default below and
    outward to the person's right, +y). A wrist out of reach is pulled in along the
    shoulder-wrist line, so both bone lengths are always exact.
    """
    l1, l2 = upper_arm_length, forearm_length
    span = wrist - shoulder
    dist = np.linalg.norm(span, axis=-1, keepdims=True)
    n = span / np.maximum(dist, 1e-12)
    d = np.clip(dist, abs(l1 - l2) + 1e-3, 0.995 * (l1 + l2))
    a = (l1**2 - l2**2 + d**2) / (2 * d)  # distance along n from the shoulder to the circle's centre
    r = np.sqrt(np.maximum(l1**2 - a**2, 0.0))
    reference = np.broadcast_to(np.asarray(reference, dtype=float), span.shape)
    e1 = reference - np.sum(n * reference, axis=-1, keepdims=True) * n
    degenerate = np.linalg.norm(e1, axis=-1) < 1e-6  # arm along the reference: any side will do
    e1[degenerate] = np.cross(n[degenerate], [1.0, 0.0, 0.0])
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)
    e2 = np.cross(n, e1)
    swivel = np.broadcast_to(np.asarray(swivel, dtype=float), (len(span),))[:, None]
    elbow = shoulder + a * n + r * (np.cos(swivel) * e1 + np.sin(swivel) * e2)
    wrist = shoulder + d * n
    return np.stack([shoulder, elbow, wrist], axis=-2)


def synthetic_motion(kind: str, human: HumanSpec = DEFAULT_HUMAN, seed: int = 0,
                     duration_s: float = DURATION_S, with_moves: bool = False
                     ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """One trial of disassembly motion ``kind`` ("A" or "B") -> joints (T, 3, 3), m, world frame, 25 Hz
    (with ``with_moves`` also which frames (T,) bool lie in a reach).

    A: work at the table, reach to the tool box, grab, return, resume work. B: work at the table,
    grab a part from the desktop, put it down on the table, resume work. The first reach's transport
    starts 2.5-5 s in, its lead-in (:func:`add_lead_ins`) 0.15-0.4 s earlier; the lead-ins draw from
    their own stream (seed, kind, 1), so the timeline, targets and paths are those of the same seed
    without them. The shoulder stays within about 2 cm of ``human.shoulder`` (sway, a slight lean
    into reaches); the bone lengths are ``human.upper_arm_length`` and ``human.forearm_length``.
    """
    if kind not in KINDS:
        raise InputError(f"unknown synthetic motion {kind!r}; expected one of {', '.join(KINDS)}",
                         key="human.motion.synthetic")
    rng = np.random.default_rng([seed, KINDS.index(kind)])
    t = np.arange(int(round(duration_s * RATE_HZ))) * DT_S
    n = len(t)
    offsets, moving = _wrist_offsets(kind, rng, t, np.random.default_rng([seed, KINDS.index(kind), 1]))
    nominal = np.asarray(human.shoulder, dtype=float)
    sway_freq = rng.uniform(0.15, 0.35, 2)
    sway = 0.004 * np.stack([np.sin(2 * np.pi * sway_freq[0] * t + rng.uniform(0, 6.3)),
                             np.sin(2 * np.pi * sway_freq[1] * t + rng.uniform(0, 6.3)),
                             np.zeros(n)], axis=-1)
    lean = 0.06 * (offsets - SPOTS["table"])  # the trunk follows a reach a little
    shoulder = nominal + sway + lean
    wrist = nominal + offsets + _smooth_noise(rng, n, 3, 0.0012, 0.35)  # tremor
    swivel = rng.normal(0.0, 0.12) + _smooth_noise(rng, n, 1, 0.05, 0.03)[:, 0]
    joints = arm_ik(shoulder, wrist, human.upper_arm_length, human.forearm_length, swivel)
    return (joints, moving) if with_moves else joints


def motion_dataset(n_per_kind: int = 120, human: HumanSpec = DEFAULT_HUMAN, seed: int = 0, varied: int = 0,
                   advance: Callable[[], None] | None = None) -> dict:
    """``n_per_kind`` trials of each motion kind and ``varied`` trials of
    :func:`hrcplan.human.generator.varied_motion`, as the arrays of a motion dataset file
    (``advance()`` is called after each trial, e.g. for a progress bar).

    Keys: ``trajectories`` (N, T, 3, 3) m, ``moving`` (N, T) bool (frames inside a reach), ``kinds`` (N,)
    "A"/"B"/"varied", ``trial_seeds`` (N,), ``seed``, ``per_kind``, ``varied``, ``rate_hz``, ``upper_arm_length``, ``forearm_length`` (m, of A and B),
    ``shoulder`` (3,) m, ``schema``.
    """
    from hrcplan.human.generator import varied_motion

    total = n_per_kind * len(KINDS) + varied
    trial_seeds = np.random.SeedSequence(seed).generate_state(total).astype(np.int64)
    kinds = np.array([*np.repeat(np.array(KINDS), n_per_kind), *([VARIED] * varied)])
    trials = []
    for k, s in zip(kinds, trial_seeds):
        trials.append(varied_motion(int(s), with_moves=True) if k == VARIED else
                      synthetic_motion(k, human, int(s), with_moves=True))
        if advance is not None:
            advance()
    trajectories, moving = np.stack([x for x, _ in trials]), np.stack([m for _, m in trials])
    return {"schema": np.array(DATASET_SCHEMA), "trajectories": trajectories, "moving": moving, "kinds": kinds,
            "trial_seeds": trial_seeds, "seed": np.array(seed), "per_kind": np.array(n_per_kind),
            "varied": np.array(varied), "rate_hz": np.array(RATE_HZ),
            "upper_arm_length": np.array(human.upper_arm_length),
            "forearm_length": np.array(human.forearm_length),
            "shoulder": np.asarray(human.shoulder, dtype=float)}


def save_dataset(path: str | Path, data: dict) -> None:
    """Write a motion dataset (:func:`motion_dataset`) to an .npz file, atomically."""
    atomic_save(path, lambda tmp: np.savez_compressed(tmp, **data))


def load_dataset(path: str | Path) -> tuple[list[np.ndarray], list[str]]:
    """Trajectories (each (T, 3, 3), m, 25 Hz) and their kind labels from a motion dataset .npz."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as f:
            if "trajectories" not in f:
                raise InputError("not a motion dataset: no 'trajectories' array", path)
            traj, kinds = f["trajectories"], f["kinds"] if "kinds" in f else None
            rate = float(f["rate_hz"]) if "rate_hz" in f else RATE_HZ
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read motion dataset: {exc}", path) from None
    if traj.ndim != 4 or traj.shape[-2:] != (3, 3) or not np.isfinite(traj).all():
        raise InputError(f"'trajectories' must be finite (N, T, 3, 3), got shape {traj.shape}", path)
    if abs(rate - RATE_HZ) > 1e-9:
        traj = np.stack([resample(x, rate) for x in traj])
    labels = [str(k) for k in kinds] if kinds is not None else ["?"] * len(traj)
    return list(traj.astype(float)), labels


def load_moves(path: str | Path) -> list[np.ndarray] | None:
    """The reach labels (each (T,) bool: frames inside a reach) of a 25 Hz motion dataset .npz, or None
    for a dataset without them."""
    try:
        with np.load(Path(path), allow_pickle=False) as f:
            rate = float(f["rate_hz"]) if "rate_hz" in f else RATE_HZ  # as load_dataset reads it
            if "moving" not in f or abs(rate - RATE_HZ) > 1e-9:
                return None
            moving, shape = f["moving"], f["trajectories"].shape
    except (OSError, ValueError, KeyError) as exc:
        raise InputError(f"cannot read motion dataset: {exc}", path) from None
    if moving.shape != shape[:2]:
        raise InputError(f"'moving' must have the shape {shape[:2]} of the trajectories' frames, got {moving.shape}",
                         path, "moving")
    return list(moving.astype(bool))


# ---- captured motion files ---------------------------------------------------------------------

def resample(x: np.ndarray, rate_hz: float, target_hz: float = RATE_HZ) -> np.ndarray:
    """Linear resampling along axis 0 of ``x`` (T, ...) from ``rate_hz`` to ``target_hz``; starts at t = 0."""
    x = np.asarray(x, dtype=float)
    if abs(rate_hz - target_hz) < 1e-9:
        return x.copy()
    t_in = np.arange(len(x)) / rate_hz
    t_out = np.arange(int(np.floor(t_in[-1] * target_hz + 1e-9)) + 1) / target_hz
    flat = x.reshape(len(x), -1)
    out = np.stack([np.interp(t_out, t_in, flat[:, j]) for j in range(flat.shape[1])], axis=-1)
    return out.reshape((len(t_out),) + x.shape[1:])


def _read_text(path: Path) -> np.ndarray:
    """A numeric table from whitespace- or comma-separated text; '#' comments and one header row allowed."""
    try:
        text = sys.stdin.read() if str(path) == "-" else path.read_text()
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read motion file: {exc}", path) from None
    rows, width = [], None
    for lineno, line in enumerate(text.splitlines(), start=1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        cells = [c.strip() for c in line.split(",")] if "," in line else line.split()
        try:
            values = [float(c) if c else np.nan for c in cells]
        except ValueError:
            if not rows and width is None:  # a header row
                width = len(cells)
                continue
            raise InputError("non-numeric value", path, line=lineno) from None
        if width is not None and len(values) != width:
            raise InputError(f"expected {width} columns, got {len(values)}", path, line=lineno)
        width = len(values)
        rows.append(values)
    if not rows:
        raise InputError("no data rows in motion file", path)
    return np.array(rows, dtype=float)


def _read_table(path: Path) -> np.ndarray:
    if path.suffix.lower() == ".npy":
        try:
            table = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise InputError(f"cannot read .npy motion file: {exc}", path) from None
        if table.ndim == 3 and table.shape[1:] == (3, 3):
            table = table.reshape(len(table), 9)
        real = np.issubdtype(table.dtype, np.integer) or np.issubdtype(table.dtype, np.floating)
        if table.ndim != 2 or not real:
            raise InputError(f"expected a real-valued T x 9 (or wider) array, got {table.dtype} of shape "
                             f"{table.shape}", path)
        return table.astype(float)
    return _read_text(path)


def load_motion(path: str | Path, rate_hz: float | None = None, columns: list[int] | None = None,
                min_frames: int = OBSERVED_STEPS) -> np.ndarray:
    """A captured arm motion -> joints (T, 3, 3), m, world frame, resampled to 25 Hz.

    ``path``: .npy, or whitespace/CSV text ("-": text on standard input), one row per frame, T x 9 (shoulder, elbow, wrist xyz)
    or wider with ``columns`` naming the 9 columns (0-based). ``rate_hz``: the file's rate, Hz
    (default 25). Raises :class:`InputError` for unreadable files, a wrong width, NaN/inf, a
    motion shorter than ``min_frames`` at 25 Hz (2 s by default) or lengths that are not metres.
    """
    path = Path(path)
    if str(path) != "-" and not path.is_file():  # "-": text from standard input
        raise InputError("motion file not found", path)
    if rate_hz is not None and not (np.isfinite(rate_hz) and rate_hz > 0):
        raise InputError(f"rate must be a positive number of Hz, got {rate_hz}", path, "rate_hz")
    table = _read_table(path)
    if columns is None:
        if table.shape[1] != 9:
            raise InputError(f"expected 9 columns (shoulder, elbow, wrist xyz), got {table.shape[1]}; "
                             "give a columns map for wider tables", path)
    else:
        if len(columns) != 9:
            raise InputError(f"columns must list 9 indices, got {len(columns)}", path, "columns")
        bad = [c for c in columns if not 0 <= c < table.shape[1]]
        if bad:
            raise InputError(f"column index {bad[0]} out of range for a table with {table.shape[1]} "
                             "columns", path, "columns")
        table = table[:, columns]
    finite = np.isfinite(table)
    if not finite.all():
        row, col = np.argwhere(~finite)[0]
        raise InputError(f"NaN or infinite value at frame {row} (joint column {col}); fill marker gaps "
                         "before loading", path)
    joints = resample(table.reshape(len(table), 3, 3), rate_hz or RATE_HZ)
    if len(joints) < min_frames:
        raise InputError(f"motion is {len(joints) / RATE_HZ:.2f} s long at 25 Hz; at least "
                         f"{min_frames / RATE_HZ:.2f} s are needed", path)
    upper, fore = np.median(bone_lengths(joints), axis=0)
    if not (0.05 < upper < 1.0 and 0.05 < fore < 1.0):
        raise InputError(f"median bone lengths {upper:.3g} and {fore:.3g} are not those of an arm in "
                         "metres (millimetres? wrong columns?)", path)
    return joints


# ---- the motion a workspace names --------------------------------------------------------------

def motion_from_spec(human: HumanSpec) -> np.ndarray:
    """The motion named by ``human.motion`` -> joints (T, 3, 3), m, world frame, 25 Hz."""
    m = human.motion
    if m.synthetic is not None:
        return synthetic_motion(m.synthetic, human, m.seed)
    return load_motion(m.file, m.rate_hz, m.columns)


def _frame_at(human: HumanSpec, motion: np.ndarray) -> int:
    index = int(round(human.motion.at_s * RATE_HZ))
    if index >= len(motion):
        raise InputError(f"at_s = {human.motion.at_s:g} s is past the end of the motion "
                         f"({(len(motion) - 1) * DT_S:.2f} s)", human.motion.file, "human.motion.at_s")
    return index


def current_pose(human: HumanSpec) -> np.ndarray:
    """The person's arm at ``human.motion.at_s`` -> joints (3, 3), m, world frame: the last frame of the
    cleaned observation (:func:`hrcplan.human.filtering.clean_observation`), so a capture spike in
    that frame does not put the arm the robot avoids where no arm is."""
    from hrcplan.human.filtering import clean_observation

    return clean_observation(observation(human))[-1]


def observation(human: HumanSpec) -> np.ndarray:
    """The observed 2 s of arm motion ending at ``human.motion.at_s`` -> joints (50, 3, 3), m."""
    motion = motion_from_spec(human)
    end = _frame_at(human, motion) + 1
    return motion[end - OBSERVED_STEPS:end]
