"""Training the arm predictor: data, the paper's 70/15/15 split, windows, augmentation, early stopping.

Windows are 2 s observed + 2 s predicted (100 frames at 25 Hz) cut from each trajectory with a
stride. For robustness to real captures, the observed part of every training window is, each
epoch: rotated about z by up to +-10 deg (with its target), played back at a random capture rate
(8-25 Hz, linearly interpolated back to 25 Hz), jittered (Gaussian, sigma up to 1.5 cm) and given
marker-dropout spikes (1-3 frames off by 5-30 cm, or at the origin), then cleaned by
:func:`hrcplan.human.filtering.clean_observation` exactly as at inference. Training trajectories
are also used at playback speeds 0.8x and 1.25x. Targets stay clean.
"""

from __future__ import annotations

import copy
import hashlib
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from hrcplan.errors import InputError
from hrcplan.human.arm import bone_vectors
from hrcplan.human.motions import RATE_HZ, load_dataset, load_motion, resample
from hrcplan.human.predictor import ArmLSTM, Predictor, PredictorConfig
from hrcplan.io import console

WINDOW = 100  # observed + predicted frames
PIECE = 300  # long captures are cut into 12 s pieces before the split
SPEEDS = (0.8, 1.25)  # extra playback speeds of the training trajectories


@dataclass(frozen=True)
class TrainSettings:
    epochs: int = 60
    batch: int = 128
    lr: float = 2e-3
    patience: int = 8  # epochs without validation improvement before stopping
    stride: int = 4  # frames between the starts of training windows
    windows_per_epoch: int = 4000  # a fresh random subset of the training windows each epoch
    seed: int = 0
    hidden: int = 64
    augment: bool = True
    threads: int = 1


@dataclass
class TrainResult:
    predictor: Predictor
    history: list[dict] = field(default_factory=list)
    best_epoch: int = 0


# ---- data -------------------------------------------------------------------------------------

def load_training_data(paths: list[Path], rate_hz: float | None = None,
                       columns: list[int] | None = None) -> tuple[list[np.ndarray], list[dict]]:
    """Trajectories (each (T, 3, 3), m, 25 Hz) from motion datasets (.npz) and capture files.

    Captures longer than 12 s are cut into 12 s pieces. Returns the trajectories and a record of
    each file (path, sha256, trajectories).
    """
    trajs, sources = [], []
    for path in map(Path, paths):
        if path.suffix.lower() == ".npz":
            found, _ = load_dataset(path)
        else:
            motion = load_motion(path, rate_hz, columns, min_frames=WINDOW)
            found = [motion[i:i + PIECE] for i in range(0, len(motion), PIECE) if len(motion) - i >= WINDOW]
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        sources.append({"file": path.name, "sha256": digest, "trajectories": len(found)})
        trajs.extend(found)
    if len(trajs) < 2:
        raise InputError("need at least 2 trajectories of >= 4 s to train and validate", paths[0] if paths else None)
    return trajs, sources


def split(n: int, seed: int) -> dict[str, np.ndarray]:
    """The paper's 70/15/15 split of ``n`` trajectories, seeded; validation always gets one."""
    order = np.random.default_rng(seed).permutation(n)
    n_train = max(1, min(n - 1, round(0.70 * n)))
    n_val = max(1, min(n - n_train, round(0.15 * n)))
    return {"train": np.sort(order[:n_train]), "val": np.sort(order[n_train:n_train + n_val]),
            "test": np.sort(order[n_train + n_val:])}


def cut_windows(trajs: list[np.ndarray], stride: int, length: int = WINDOW) -> np.ndarray:
    """All windows of ``length`` frames, every ``stride`` frames -> (W, length, 3, 3)."""
    out = [x[i:i + length] for x in trajs for i in range(0, len(x) - length + 1, stride)]
    return np.stack(out) if out else np.empty((0, length, 3, 3))


# ---- augmentation -----------------------------------------------------------------------------

def _rotate_z(windows: np.ndarray, angles: np.ndarray) -> np.ndarray:
    c, s = np.cos(angles), np.sin(angles)
    rot = np.zeros((len(angles), 3, 3))
    rot[:, 0, 0], rot[:, 0, 1], rot[:, 1, 0], rot[:, 1, 1], rot[:, 2, 2] = c, -s, s, c, 1.0
    return np.einsum("bij,btkj->btki", rot, windows)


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


def augment(windows: np.ndarray, n_obs: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Corrupt a batch of windows (B, 100, 3, 3) like a real capture -> (observed (B, N, 3, 3), whole window)."""
    b = len(windows)
    windows = _rotate_z(windows, rng.uniform(-np.pi / 18, np.pi / 18, b))
    obs = windows[:, :n_obs].copy()
    slow = rng.random(b) < 0.3
    if slow.any():
        obs[slow] = _capture_rate(obs[slow], rng.uniform(8.0, 25.0), rng.uniform(0.0, 0.04))
    obs += rng.normal(0.0, 1.0, obs.shape) * rng.uniform(0.0, 0.015, (b, 1, 1, 1))
    for i in np.flatnonzero(rng.random(b) < 0.3):
        for _ in range(rng.integers(1, 4)):
            start, width, joint = rng.integers(0, n_obs), rng.integers(1, 4), rng.integers(0, 3)
            frames = slice(start, min(start + width, n_obs))
            if rng.random() < 0.2:
                obs[i, frames, joint] = 0.0  # a dropped marker exported as the origin
            else:
                obs[i, frames, joint] += rng.normal(0.0, 1.0, 3) * rng.uniform(0.05, 0.3) / math.sqrt(3)
    return obs, windows


# ---- training ---------------------------------------------------------------------------------

def _loss(predictor: Predictor, out: torch.Tensor, last: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean squared elbow + wrist position error (m^2) of predicted bone vectors with nominal lengths."""
    l1, l2 = predictor.config.lengths_m
    err = (predictor.decode(out, last) - target).view(*target.shape[:-1], 2, 3)
    elbow = l1 * err[..., 0, :]
    wrist = elbow + l2 * err[..., 1, :]
    return (elbow.square().sum(-1) + wrist.square().sum(-1)).mean()


def _normalisation(windows: np.ndarray, n_obs: int) -> dict[str, np.ndarray]:
    bones = bone_vectors(windows)
    increments = np.diff(bones[:, n_obs - 1:], axis=1)
    observed = bones[:, :n_obs].reshape(-1, 6)
    return {"in_mean": observed.mean(0), "in_std": observed.std(0) + 1e-3,
            "out_std": increments.reshape(-1, 6).std(0) + 1e-4}


def _tensors(predictor: Predictor, obs: np.ndarray, windows: np.ndarray):
    x, last = predictor.encode(obs)
    target = torch.as_tensor(bone_vectors(windows[:, predictor.config.observed:]), dtype=torch.float32)
    return x, torch.as_tensor(last, dtype=torch.float32), target


def train(trajs: list[np.ndarray], settings: TrainSettings, init: Predictor | None = None,
          progress: bool = True) -> TrainResult:
    """Train on ``trajs`` (each (T, 3, 3)) with the seeded 70/15/15 split; keeps the best validation epoch.

    ``init``: fine-tune from this predictor (its shape and normalisation are kept).
    """
    torch.set_num_threads(settings.threads)
    torch.manual_seed(settings.seed)
    rng = np.random.default_rng(settings.seed)
    parts = split(len(trajs), settings.seed)
    train_trajs = [trajs[i] for i in parts["train"]]
    if settings.augment:
        train_trajs += [resample(x, RATE_HZ * s) for x in train_trajs for s in SPEEDS]
    windows = cut_windows(train_trajs, settings.stride)
    val_windows = cut_windows([trajs[i] for i in parts["val"]], 10)
    if not len(windows) or not len(val_windows):
        raise InputError("no training or validation windows: trajectories must be >= 4 s")
    if init is not None:
        predictor = Predictor(copy.deepcopy(init.model), init.norm, dict(init.meta))
    else:
        config = PredictorConfig(hidden=settings.hidden)
        predictor = Predictor(ArmLSTM(config), _normalisation(windows, config.observed))
    model, n_obs = predictor.model, predictor.config.observed
    val = _tensors(predictor, val_windows[:, :n_obs], val_windows)
    optimiser = torch.optim.Adam(model.parameters(), lr=settings.lr)
    scheduler = torch.optim.lr_scheduler.ReduceLROnPlateau(optimiser, factor=0.5, patience=3)
    result = TrainResult(predictor)
    best, best_state, stale = math.inf, copy.deepcopy(model.state_dict()), 0
    batches = math.ceil(min(len(windows), settings.windows_per_epoch) / settings.batch)
    with Progress(TextColumn("[bold]train predictor"), BarColumn(), TextColumn("{task.description}"),
                  TimeElapsedColumn(), console=console, disable=not progress) as bar:
        task = bar.add_task("", total=settings.epochs * batches)
        for epoch in range(1, settings.epochs + 1):
            model.train()
            order = rng.permutation(len(windows))[:settings.windows_per_epoch]
            total = 0.0
            for start in range(0, len(order), settings.batch):
                batch = windows[order[start:start + settings.batch]]
                obs, batch = augment(batch, n_obs, rng) if settings.augment else (batch[:, :n_obs], batch)
                x, last, target = _tensors(predictor, obs, batch)
                loss = _loss(predictor, model(x, model.sample_masks(len(x))), last, target)
                optimiser.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
                optimiser.step()
                total += loss.item() * len(x)
                bar.advance(task)
            model.eval()
            with torch.no_grad():
                val_loss = _loss(predictor, model(val[0]), val[1], val[2]).item()
            scheduler.step(val_loss)
            train_loss = total / len(order)
            result.history.append({"epoch": epoch, "train_loss_m2": train_loss, "val_loss_m2": val_loss})
            bar.update(task, description=f"epoch {epoch} train {train_loss:.2e} val {val_loss:.2e} m^2")
            if val_loss < best - 1e-9:
                best, best_state, stale, result.best_epoch = val_loss, copy.deepcopy(model.state_dict()), 0, epoch
            else:
                stale += 1
                if stale >= settings.patience:
                    break
    model.load_state_dict(best_state)
    model.eval()
    return result
