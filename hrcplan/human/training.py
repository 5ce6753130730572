"""Training the arm predictor: data, the split, windows, augmentation, the loss; the loop is
:func:`hrcplan.learning.fit`.

Trajectories are split by trajectory, seeded, 70/15/15 as in the paper: train, validation,
test, with the validation 15 % halved into an early-stopping half (``val``) and a conformal
calibration half (``calib``). Windows are 2 s observed + 2 s predicted (100 frames at 25 Hz).

Each epoch the training windows are drawn afresh (capture files a fixed share, 20 % by default,
so a few real captures are neither drowned by a large synthetic set nor drown it) and augmented: played back at 0.8x and 1.25x
speed (at the trajectory level), scaled by 0.85-1.15 (body size: lengths and speeds), mirrored
(x -> -x: a left arm) with probability 1/2; then the observed part alone is corrupted like a real
capture (:func:`corrupt`: capture rate 8-25 Hz, jitter up to 1.5 cm on half of them, marker dropouts) and cleaned
exactly as at inference. Targets stay clean. Rotations and translations need no augmentation:
the predictor works in the observation's own frame.

The loss, in that frame: per window, the mean shoulder, elbow and wrist position error (m, the
window's ADE) of the dropout-masked prediction over the zero-velocity prediction's ADE plus
``REFERENCE_M`` (0.1 m), so that fast whole-body captures do not drown bench work while a reach
(zero-velocity ADE ~0.17 m) still weighs about twice an idle window — the ADE the predictor is
scored by, not its square, is what it minimises; plus ``NLL_WEIGHT``
times the Gaussian negative log-likelihood of the sigma head, 3 log sigma + |e|^2 / (2 sigma^2),
on the detached error (so the sigma head learns the error's scale without pulling the mean).
Validation, the early-stopping criterion, is the relative error alone, averaged over equal
numbers of windows of each split group, up to 512 (``val_weights``: each group's mean weighted instead). The learning
rate halves on a validation plateau (``lr_patience`` epochs) or follows a cosine decay to zero over
``epochs`` (``schedule``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import torch

from hrcplan.errors import InputError
from hrcplan.human.arm import bone_vectors, to_frame
from hrcplan.human.filtering import clean_observation
from hrcplan.human.motions import OBSERVED_STEPS, RATE_HZ, load_dataset, load_motion, resample
from hrcplan.human.predictor import CUES, MOVING, ArmLSTM, Predictor, PredictorConfig, decode, motion_state
from hrcplan.learning import FitResult, FitSettings, file_record, fit

WINDOW = 100  # observed + predicted frames
PIECE = 300  # long captures are cut into 12 s pieces before the split
SPEEDS = (0.8, 1.25)  # extra playback speeds of the training trajectories
NLL_WEIGHT = 1e-2
REFERENCE_M = 0.10  # m: added to a window's zero-velocity ADE before dividing its ADE by it
DIST_EPS_M2 = 1e-8  # m^2: keeps the distance's gradient finite at zero error
CLEAN_SHARE = 0.5  # of the observations given no jitter (a marker-based capture)
VAL_WINDOWS = 512  # per split group
VAL_BATCH = 128
HEAD_SAMPLES = 5  # MC samples per window the sigma head learns the spread and mean error of
HEAD_BATCH = 256
HEAD_LR = 1e-3
HEAD_PATIENCE = 20


@dataclass(frozen=True)
class TrainSettings:
    epochs: int = 60
    batch: int = 128
    lr: float = 2e-3
    patience: int = 8
    stride: int = 4  # frames between the starts of training windows
    windows_per_epoch: int = 4000  # a fresh random subset of the training windows each epoch
    seed: int = 0
    hidden: int = 48
    augment: bool = True
    threads: int = 1
    cue_head: bool = False  # the sigma head is fed by the motion cues (trained after the mean); not shipped
    mean_hidden: int = 0  # > 0 (with cue_head): an MLP of this width on the LSTM state and cues joins the mean head
    path_frames: int = 0  # > 0: an encoder of the last this many frames' path joins the LSTM state (kept from an init)
    head_only: bool = False  # with an init: train the sigma head alone
    head_windows: int = 16000  # augmented training windows the sigma head learns from
    head_epochs: int = 200
    max_minutes: float = math.inf
    capture_share: float = 0.2  # of each epoch's windows drawn from capture files, when there are both kinds
    motion_share: float | None = None  # of each epoch's windows whose observed arm is "moving"; None: as drawn
    schedule: str = "plateau"  # the learning rate: "plateau" (halved after lr_patience stale epochs) or "cosine"
    lr_patience: int = 3
    val_weights: tuple[float, ...] | None = None  # per split group (.npz files in order, then captures); None: equal


@dataclass
class TrainResult:
    predictor: Predictor
    fit: FitResult
    parts: dict[str, np.ndarray] = field(default_factory=dict)
    head: dict | None = None  # the record of train_uncertainty_head, if it ran


# ---- data -------------------------------------------------------------------------------------

def load_file(path: Path, rate_hz: float | None = None, columns: list[int] | None = None) -> list[np.ndarray]:
    """Trajectories (each (T, 3, 3), m, 25 Hz) of a motion dataset (.npz) or a capture file (cut
    into 12 s pieces; none from a capture shorter than 4 s)."""
    if path.suffix.lower() == ".npz":
        return load_dataset(path)[0]
    motion = load_motion(path, rate_hz, columns)
    return [motion[i:i + PIECE] for i in range(0, len(motion), PIECE) if len(motion) - i >= WINDOW]


def load_training_data(paths: list[Path], rate_hz: float | None = None, columns: list[int] | None = None
                       ) -> tuple[list[np.ndarray], list[dict], np.ndarray]:
    """Trajectories (each (T, 3, 3), m, 25 Hz) from motion datasets (.npz) and capture files.

    Returns the trajectories, a record of each file (name, sha256, trajectories, split group) and
    the split group of each trajectory: every .npz file is a group of its own, all capture files
    together one more, and each group is split on its own (so a dataset's test split can be rebuilt
    from that dataset alone).
    """
    trajs, sources, groups = [], [], []
    npz = [p for p in map(Path, paths) if p.suffix.lower() == ".npz"]
    for path in map(Path, paths):
        found = load_file(path, rate_hz, columns)
        group = npz.index(path) if path in npz else len(npz)
        sources.append(file_record(path, trajectories=len(found), group=group))
        trajs.extend(found)
        groups += [group] * len(found)
    if len(trajs) < 4:
        raise InputError("need at least 4 trajectories of >= 4 s to train, validate, calibrate and test",
                         paths[0] if paths else None)
    return trajs, sources, np.array(groups, dtype=int)


def split(n: int, seed: int) -> dict[str, np.ndarray]:
    """70/15/15 of ``n`` trajectories, seeded, with the 15 % validation halved into val and calib."""
    order = np.random.default_rng(seed).permutation(n)
    n_train = max(1, min(n - 3, round(0.70 * n)))
    n_held = max(2, min(n - n_train - 1, round(0.15 * n)))
    n_val = max(1, n_held // 2)
    cuts = np.cumsum([n_train, n_val, n_held - n_val])
    parts = np.split(order, cuts)
    return {name: np.sort(p) for name, p in zip(("train", "val", "calib", "test"), parts)}


def grouped_split(groups: np.ndarray, seed: int) -> dict[str, np.ndarray]:
    """:func:`split` applied to each group of trajectories on its own; indices into the whole list.
    A group of fewer than 4 trajectories goes to training whole."""
    groups = np.asarray(groups)
    out = {name: [] for name in ("train", "val", "calib", "test")}
    for g in np.unique(groups):
        members = np.flatnonzero(groups == g)
        if len(members) < 4:
            out["train"].append(members)
            continue
        for name, idx in split(len(members), seed).items():
            out[name].append(members[idx])
    return {name: np.sort(np.concatenate(v)) if v else np.empty(0, int) for name, v in out.items()}


def cut_windows(trajs: list[np.ndarray], stride: int, length: int = WINDOW) -> np.ndarray:
    """All windows of ``length`` frames, every ``stride`` frames -> (W, length, 3, 3)."""
    out = [x[i:i + length] for x in trajs for i in range(0, len(x) - length + 1, stride)]
    return np.stack(out) if out else np.empty((0, length, 3, 3))


def window_sources(trajs: list[np.ndarray], stride: int, length: int = WINDOW) -> np.ndarray:
    """The index (W,) of the trajectory each of :func:`cut_windows`' windows is cut from."""
    return np.array([k for k, x in enumerate(trajs) for _ in range(0, len(x) - length + 1, stride)], dtype=int)


def distinct_sources(labels: list[np.ndarray]) -> np.ndarray:
    """Several files' :func:`window_sources` (each (W_i,)) concatenated, each file's labels offset past
    the previous file's, so that no two files share a trajectory label."""
    out, base = [], 0
    for lab in labels:
        out.append(np.asarray(lab, dtype=int) + base)
        base += int(np.max(lab)) + 1 if len(lab) else 0
    return np.concatenate(out) if out else np.zeros(0, dtype=int)


# ---- augmentation -----------------------------------------------------------------------------

def _capture_rate(obs: np.ndarray, rate_hz: float, phase: float) -> np.ndarray:
    """``obs`` (B, N, 3, 3) as if captured at ``rate_hz`` and linearly interpolated back to 25 Hz."""
    n = obs.shape[1]
    t = np.arange(n) / RATE_HZ
    t_cap = np.arange(phase, t[-1] + 1.0 / rate_hz, 1.0 / rate_hz)
    t_cap = t_cap[t_cap <= t[-1]]
    flat = obs.reshape(len(obs), n, 9)
    idx = np.clip(np.searchsorted(t, t_cap) - 1, 0, n - 2)
    w = (t_cap - t[idx]) / (t[idx + 1] - t[idx])
    captured = flat[:, idx] * (1 - w)[None, :, None] + flat[:, idx + 1] * w[None, :, None]
    back = np.stack([np.stack([np.interp(t, t_cap, captured[b, :, j]) for j in range(9)], -1)
                     for b in range(len(obs))])
    return back.reshape(obs.shape)


def corrupt(obs: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A copy of observations (B, N, 3, 3) made to look like a real capture: 30 % re-captured at
    8-25 Hz, Gaussian jitter (sigma 0-1.5 cm per window), 30 % with 1-3 marker dropouts (1-3
    frames of a joint off by 5-30 cm, or at the origin)."""
    b, n_obs = obs.shape[:2]
    obs = obs.copy()
    slow = rng.random(b) < 0.3
    if slow.any():
        obs[slow] = _capture_rate(obs[slow], rng.uniform(8.0, 25.0), rng.uniform(0.0, 0.04))
    jitter = np.where(rng.random((b, 1, 1, 1)) < CLEAN_SHARE, 0.0, rng.uniform(0.0, 0.015, (b, 1, 1, 1)))
    obs += rng.normal(0.0, 1.0, obs.shape) * jitter
    for i in np.flatnonzero(rng.random(b) < 0.3):
        for _ in range(rng.integers(1, 4)):
            start, width, joint = rng.integers(0, n_obs), rng.integers(1, 4), rng.integers(0, 3)
            frames = slice(start, min(start + width, n_obs))
            if rng.random() < 0.2:
                obs[i, frames, joint] = 0.0  # a dropped marker exported as the origin
            else:
                obs[i, frames, joint] += rng.normal(0.0, 1.0, 3) * rng.uniform(0.05, 0.3) / math.sqrt(3)
    return obs


def reshape_body(windows: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Windows (B, T, 3, 3) scaled about their first shoulder by 0.85-1.15 and half of them mirrored."""
    b = len(windows)
    anchor = windows[:, :1, :1]
    scale = rng.uniform(0.85, 1.15, (b, 1, 1, 1))
    mirror = np.where(rng.random(b) < 0.5, -1.0, 1.0)
    out = anchor + (windows - anchor) * scale
    out[..., 0] *= mirror[:, None, None]
    return out


# ---- batches and the loss ---------------------------------------------------------------------

def make_batch(predictor: Predictor, windows: np.ndarray, observed: np.ndarray | None = None) -> tuple:
    """Tensors (x, cues, gate, last, lengths, target) of windows (B, 100, 3, 3), cues None without a
    cue-fed sigma head; ``observed`` (B, N, 3, 3) replaces the clean observed part (a corrupted copy).
    The target is in the observation's frame."""
    n = predictor.config.observed
    enc = predictor.encode(windows[:, :n] if observed is None else observed)
    lengths = np.median(np.linalg.norm(np.diff(windows, axis=-2), axis=-1), axis=1)
    target = to_frame(windows[:, n:], enc.origin, enc.heading)
    as_t = lambda a: torch.as_tensor(np.asarray(a), dtype=torch.float32)  # noqa: E731
    return enc.x, enc.cues, enc.gate, as_t(enc.last), as_t(lengths), as_t(target)


def loss(model: ArmLSTM, batch: tuple, training: bool) -> torch.Tensor:
    """Relative position error + NLL_WEIGHT * Gaussian NLL of the sigma head (see the module docstring).

    Each window's mean joint error (m) is divided by its zero-velocity prediction's plus
    REFERENCE_M (m), so windows of fast whole-body motion do not drown the rest. Validation
    (``training`` False) scores the relative error alone: the early-stopping criterion.
    """
    x, cues, gate, last, lengths, target = batch
    increments, sigma = model(x, model.sample_masks(len(x)) if training else None, cues)
    err = decode(increments, gate, last, lengths) - target  # (B, M, 3, 3)
    sq = err.square().sum(-1)  # (B, M, 3)
    dist = (sq + DIST_EPS_M2).sqrt()  # (B, M, 3) m
    zero = (target - last[:, None]).norm(dim=-1).mean(dim=(1, 2))  # (B,) the zero-velocity ADE, m
    relative = (dist.mean(dim=(1, 2)) / (zero + REFERENCE_M)).mean()
    if not training:
        return relative
    nll = 3.0 * torch.log(sigma) + sq.detach() / (2.0 * sigma.square())
    return relative + NLL_WEIGHT * nll.mean()


def normalisation(predictor: Predictor, windows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Input mean and std (15,) and output-increment std (9,) of clean windows (B, 100, 3, 3)."""
    x, _, _, _, _, target = make_batch(predictor, windows)
    feats = x.numpy().reshape(-1, x.shape[-1])
    target = target.numpy()
    bones = bone_vectors(target)
    inc = np.concatenate([np.diff(bones, axis=1), np.diff(target[:, :, 0], axis=1)], axis=-1).reshape(-1, 9)
    return feats.mean(0), feats.std(0) + 1e-3, inc.std(0) + 1e-4


def oversample_motion(weights: np.ndarray, observed: np.ndarray, share: float | None) -> np.ndarray:
    """Draw probabilities (W,) re-weighted so that windows whose observed arm (W, N, 3, 3) is moving
    at its last frame (:func:`~hrcplan.human.predictor.motion_state` "moving") make up ``share`` of
    the draws (each side keeps its relative weights); unchanged for ``None`` or when one side is
    empty. A reach under way is where extrapolation pays, and about a seventh of the windows."""
    if share is None:
        return weights
    moving = np.concatenate([motion_state(clean_observation(observed[i:i + 4096])) == MOVING
                             for i in range(0, len(observed), 4096)])
    if moving.all() or not moving.any():
        return weights
    out = np.where(moving, share * weights / weights[moving].sum(), (1 - share) * weights / weights[~moving].sum())
    return out / out.sum()


def _upgraded(init: Predictor, cues: bool, mean_hidden: int = 0, path_frames: int = 0) -> Predictor:
    """A copy of ``init``; with ``cues`` and a linear sigma head, its LSTMs and mean head under a new
    (untrained) sigma head fed by the motion cues; with ``mean_hidden`` and no MLP mean head, a new
    one of that width that starts at zero (the init's predictions); with ``path_frames`` and no path
    encoder, a new one whose increments start at zero (a cue-fed sigma head, which reads it, new too).
    InputError if the init's encoder reads another number of frames."""
    config = replace(init.config, cues=CUES) if cues else init.config
    if mean_hidden and not config.mean_hidden:
        config = replace(config, mean_hidden=mean_hidden)
    if path_frames and config.path_frames not in (0, path_frames):
        raise InputError(f"the init's path encoder reads {config.path_frames} frames, not {path_frames}",
                         key="--path-frames")
    if path_frames:
        config = replace(config, path_frames=path_frames)
    model = ArmLSTM(config)
    state = init.model.state_dict()
    fresh = ("sigma_head.", "cue_") if config.cues != init.config.cues else ()
    fresh += ("mean_mlp.",) if config.mean_hidden != init.config.mean_hidden else ()
    if config.path_frames != init.config.path_frames:
        fresh += ("path_",) + (("sigma_head.",) if config.cues else ())
    state = {k: v for k, v in state.items() if not k.startswith(fresh)} if fresh else state
    missing, unexpected = model.load_state_dict(state, strict=False)
    if unexpected or any(not k.startswith(fresh) for k in missing):
        raise InputError(f"the init's weights do not fit: missing {missing}, unexpected {unexpected}", key="--init")
    return Predictor(model, dict(init.meta))


def train(trajs: list[np.ndarray], settings: TrainSettings, init: Predictor | None = None,
          progress: bool = True, groups: np.ndarray | None = None, capture_group: int | None = None
          ) -> TrainResult:
    """Train on the train part of ``trajs`` (each (T, 3, 3)); keeps the best validation epoch; then,
    for a sigma head fed by the motion cues, :func:`train_uncertainty_head`.

    ``groups``: the split group of each trajectory (:func:`load_training_data`; default one group);
    ``capture_group``: the group of capture files, which draws ``settings.capture_share`` of each
    epoch's windows (the other groups share the rest equally). ``init``: fine-tune from this
    predictor (its shape and normalisation are kept; a linear sigma head is replaced by the cue
    head when ``settings.cue_head``); ``settings.head_only``: train the sigma head alone.
    """
    rng = np.random.default_rng(settings.seed)
    groups = np.zeros(len(trajs), int) if groups is None else np.asarray(groups)
    parts = grouped_split(groups, settings.seed)
    speeds = (1.0, *SPEEDS) if settings.augment else (1.0,)
    per_group, names = [], np.unique(groups[parts["train"]])
    for g in names:
        members = [trajs[i] for i in parts["train"] if groups[i] == g]
        per_group.append(cut_windows([x if s == 1.0 else resample(x, RATE_HZ * s) for x in members for s in speeds],
                                     settings.stride))
    windows = np.concatenate(per_group)
    mixed = capture_group in names and len(names) > 1
    share = [(settings.capture_share if g == capture_group else (1 - settings.capture_share) / (len(names) - 1))
             if mixed else 1.0 / len(names) for g in names]
    weights = np.concatenate([np.full(len(w), s / len(w)) for w, s in zip(per_group, share)])
    weights = oversample_motion(weights / weights.sum(), windows[:, :OBSERVED_STEPS], settings.motion_share)
    val_sets = {g: cut_windows([trajs[i] for i in parts["val"] if groups[i] == g], 10) for g in np.unique(groups)}
    val_sets = {g: v[np.sort(rng.permutation(len(v))[:VAL_WINDOWS])] for g, v in val_sets.items() if len(v)}
    if not len(windows) or not val_sets:
        raise InputError("no training or validation windows: trajectories must be >= 4 s")
    group_weight = _group_weights(settings.val_weights, np.unique(groups), val_sets)
    if settings.head_only and (init is None or not settings.cue_head):
        raise InputError("training the sigma head alone needs --init and --cue-head", key="--head-only")
    if init is not None and init.config.cues and not settings.cue_head:
        raise InputError("the --init's sigma head is fed by motion cues; it is not made linear (add --cue-head)",
                         key="--cue-head")
    if settings.mean_hidden and not settings.cue_head:
        raise InputError("an MLP mean head is fed by the motion cues: add --cue-head", key="--mean-hidden")
    if settings.head_only and settings.mean_hidden and not init.config.mean_hidden:
        raise InputError("a new MLP mean head needs training: not with --head-only", key="--mean-hidden")
    if settings.head_only and settings.path_frames and not init.config.path_frames:
        raise InputError("a new path encoder needs training: not with --head-only", key="--path-frames")
    torch.manual_seed(settings.seed)
    if init is not None:
        predictor = _upgraded(init, settings.cue_head, settings.mean_hidden, settings.path_frames)
        fresh_cues = predictor.config.cues and not init.config.cues
        fresh_path = predictor.config.path_frames and not init.config.path_frames
    else:
        predictor = Predictor(ArmLSTM(PredictorConfig(hidden=settings.hidden, cues=CUES if settings.cue_head else 0,
                                                      mean_hidden=settings.mean_hidden,
                                                      path_frames=settings.path_frames)))
        fresh_cues, fresh_path = predictor.config.cues, predictor.config.path_frames
    sample = windows[rng.permutation(len(windows))[:2000]]
    if init is None:
        predictor.model.set_normalisation(*normalisation(predictor, sample))
    if fresh_cues or fresh_path:
        side, n_cues = make_batch(predictor, sample)[1].numpy(), predictor.config.cues
        if fresh_cues:
            predictor.model.set_cue_normalisation(side[:, :n_cues].mean(0), side[:, :n_cues].std(0) + 1e-3)
        if fresh_path:
            predictor.model.set_path_normalisation(side[:, n_cues:].mean(0), side[:, n_cues:].std(0) + 1e-3)
    val_groups = [g for g, v in val_sets.items() for _ in range(0, len(v), VAL_BATCH)]
    val_batches = [make_batch(predictor, v[i:i + VAL_BATCH]) for v in val_sets.values() for i in range(0, len(v), VAL_BATCH)]

    window_group = np.concatenate([np.full(len(w), g) for w, g in zip(per_group, names)])

    def draw(count, group=None):
        p = weights if group is None else np.where(window_group == group, weights, 0.0)
        order = rng.choice(len(windows), size=count, replace=True, p=p / p.sum())
        for start in range(0, count, settings.batch):
            batch = windows[order[start:start + settings.batch]]
            if settings.augment:
                batch = reshape_body(batch, rng)
                yield make_batch(predictor, batch, corrupt(batch[:, :predictor.config.observed], rng))
            else:
                yield make_batch(predictor, batch)

    fit_settings = FitSettings(epochs=settings.epochs, lr=settings.lr, patience=settings.patience,
                               seed=settings.seed, threads=settings.threads, max_seconds=settings.max_minutes * 60,
                               schedule=settings.schedule, lr_patience=settings.lr_patience,
                               val_weights=None if group_weight is None else
                               tuple(group_weight[g] / val_groups.count(g) for g in val_groups),
                               val_labels=tuple(f"group {g}" for g in val_groups))
    if settings.head_only:
        result = FitResult()
    else:
        per_epoch = min(len(windows), settings.windows_per_epoch)
        with _bar("train predictor", settings.epochs, math.ceil(per_epoch / settings.batch), progress) as advance:
            result = fit(predictor.model, loss, lambda epoch: draw(per_epoch), val_batches, fit_settings, advance)
    head = None
    if predictor.config.cues:
        shares = [(g, weights[window_group == g].sum()) for g in names]
        draws = [draw(max(1, round(settings.head_windows * share)), g) for g, share in shares if share > 0]
        head = train_uncertainty_head(predictor, draws, val_batches, settings, progress)
    predictor.model.eval()
    return TrainResult(predictor, result, parts, head)


def _group_weights(given: tuple[float, ...] | None, groups: np.ndarray, val_sets: dict) -> dict:
    """Each split group's weight in the validation loss (which weighs each group's mean loss):
    ``given`` (one per group, in group order), or None (the mean over the validation batches, up to
    VAL_WINDOWS windows a group); InputError for a wrong count, a negative weight or no weight on any
    validation window."""
    if given is None:
        return None
    if len(given) != len(groups):
        raise InputError(f"needs one weight per split group ({len(groups)}: each .npz file in "
                         f"order, then the capture files together), got {len(given)}", key="--val-weights")
    weights = {g: float(w) for g, w in zip(groups, given)}
    if any(w < 0 for w in given) or not any(weights[g] > 0 for g in val_sets):
        raise InputError("the weights must be >= 0 and weigh at least one group with validation windows",
                         key="--val-weights")
    return weights


class _bar:
    """A rich progress bar for :func:`hrcplan.learning.fit`: ``with _bar(title, epochs, batches per epoch, enabled) as on_step``."""

    def __init__(self, title: str, epochs: int, per_epoch: int, enabled: bool):
        from hrcplan.io import progress_bar

        self.epochs, self.per_epoch = epochs, per_epoch
        self.progress = progress_bar(title, "{task.description}", count=False, elapsed=True, remaining=False,
                                     enabled=enabled)

    def __enter__(self):
        self.progress.__enter__()
        task = self.progress.add_task("", total=self.epochs * self.per_epoch)

        def on_step(epoch, row):
            if row is None:
                self.progress.advance(task)
            else:
                self.progress.update(task, completed=epoch * self.per_epoch, description=f"epoch {epoch} train "
                                     f"{row['train_loss']:.2e} val {row['val_loss']:.2e}")
        return on_step

    def __exit__(self, *exc):
        return self.progress.__exit__(*exc)


# ---- the uncertainty head ---------------------------------------------------------------------

@torch.no_grad()
def head_data(model: ArmLSTM, batches, samples: int = HEAD_SAMPLES) -> tuple[torch.Tensor, ...]:
    """What the sigma head learns from, for batches of :func:`make_batch`: K dropout-masked LSTM
    states (B, K, state size), the side inputs (B, cues + path), the trace of the K samples' position covariance (B, M, 3)
    m^2 and the squared error of their mean (B, M, 3) m^2 — the MC mean and spread of prediction."""
    out = []
    for x, cues, gate, last, lengths, target in batches:
        b = len(x)
        rep = lambda a: a.repeat_interleave(samples, dim=0)  # noqa: E731
        h = model.state(rep(x), model.sample_masks(b * samples), rep(cues) if cues is not None else None)
        joints = decode(model.increments(h, rep(cues) if cues is not None else None), rep(gate), rep(last), rep(lengths))
        joints = joints.view(b, samples, *joints.shape[1:])
        spread = joints.var(dim=1, unbiased=True).sum(-1)
        out.append((h.view(b, samples, -1), cues, spread, (joints.mean(dim=1) - target).square().sum(-1)))
    return tuple(torch.cat(parts) for parts in zip(*out))


def head_loss(model: ArmLSTM, batch: tuple, training: bool) -> torch.Tensor:
    """Weighted squared error between the combined uncertainty u = sqrt(trace of the samples'
    covariance + 3 * mean over samples of sigma^2) (what the radius scales) and the MC mean's error
    distance: u learns the expected error given the observation, which is what ranks the errors
    best (a Gaussian NLL learns their root mean square, which the tails pull: r 0.53 / 0.49 against
    0.57 / 0.55 for elbow / wrist on validation windows of the synthetic data). Each window weighs
    one over its split group's mean squared error, so that fast whole-body captures (errors ~6x a
    bench reach's) do not drown bench work, while within a group the large errors lead (dividing
    each window's error by its own zero-velocity ADE + 0.1 m, as :func:`loss` does, lowered r)."""
    h, cues, spread, sq, weight = batch
    b, k = h.shape[:2]
    sigma = model.sigma(h.reshape(b * k, -1), cues.repeat_interleave(k, dim=0)).view(b, k, *sq.shape[1:])
    u = (spread + 3.0 * sigma.square().mean(dim=1)).sqrt()
    return ((u - sq.sqrt()).square() * weight[:, None, None]).mean()


def _weighted(data: tuple[torch.Tensor, ...]) -> tuple[torch.Tensor, ...]:
    """:func:`head_data` of one split group with each window's weight (B,): one over the group's
    mean squared error."""
    return (*data, torch.full((len(data[0]),), 1.0 / max(float(data[3].mean()), 1e-12)))


def train_uncertainty_head(predictor: Predictor, draws: list, val_batches: list, settings: TrainSettings,
                           progress: bool = True) -> dict:
    """Train the cue-fed sigma head alone (the LSTMs and the mean head fixed) by :func:`head_loss` on
    the MC statistics (:func:`head_data`) of training windows, ``draws`` an iterable of batches per
    split group (augmented, drawn once), and keep its best epoch on the validation batches (each of
    one group, its windows weighted by one over that batch's own mean squared error, not its
    group's). Returns its record (windows, epochs, best epoch and validation loss, seconds)."""
    model = predictor.model.eval()
    torch.manual_seed(settings.seed)
    pool = tuple(torch.cat(parts) for parts in zip(*(_weighted(head_data(model, d)) for d in draws)))
    order = torch.Generator().manual_seed(settings.seed)

    def epoch_batches(epoch):
        perm = torch.randperm(len(pool[0]), generator=order)
        for start in range(0, len(perm), HEAD_BATCH):
            yield tuple(a[perm[start:start + HEAD_BATCH]] for a in pool)

    val_split = [_weighted(head_data(model, [tuple(b)])) for b in val_batches]
    fit_settings = FitSettings(epochs=settings.head_epochs, lr=HEAD_LR, patience=HEAD_PATIENCE, seed=settings.seed,
                               threads=settings.threads)
    with _bar("train uncertainty head", settings.head_epochs, math.ceil(len(pool[0]) / HEAD_BATCH), progress) as advance:
        result = fit(model.sigma_head, lambda _, batch, training: head_loss(model, batch, training),
                     epoch_batches, val_split, fit_settings, advance)
    model.eval()
    return {"windows": len(pool[0]), "samples_k": HEAD_SAMPLES, "epochs_run": len(result.history),
            "best_epoch": result.best_epoch, "best_val_loss": result.best_val, "seconds": result.seconds}
