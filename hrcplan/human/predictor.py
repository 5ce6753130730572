"""The LSTM arm-motion predictor with Monte Carlo dropout (paper Sec. III).

Input: 50 observed bone-vector frames (N, 6) (2 s at 25 Hz); output: 50 predicted frames (M, 6).
Three stacked single-layer LSTMs, each followed by dropout (p = 0.1, also after the last one),
then a dense layer from the last hidden state to M x 6 per-step increments of the bone vectors,
summed from the last observed frame, so a perturbation early in the horizon carries on and the MC
spread grows with the horizon (measured: direct offsets from the last frame gave a flat ~5 mm
spread from the first step at a similar ADE). Dropout uses explicit Bernoulli masks: random in training, drawn from a
seeded generator at sampling time, so the K Monte Carlo passes are one batched pass with a
different mask per sample, deliberately stochastic whatever the module's train/eval mode.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from hrcplan.errors import InputError
from hrcplan.human.arm import bone_vectors, measure_lengths, reconstruct
from hrcplan.human.filtering import clean_observation
from hrcplan.human.motions import DT_S, OBSERVED_STEPS
from hrcplan.io import atomic_save

SHIPPED_DIR = Path(__file__).resolve().parent.parent / "assets" / "predictor"
CHECKPOINT = "model.pt"
CHECKPOINT_SCHEMA = "hrcplan.predictor/1"


@dataclass(frozen=True)
class PredictorConfig:
    """Network shape. ``lengths_m``: the nominal (upper arm, forearm) lengths the loss weighs with."""

    hidden: int = 64
    layers: int = 3
    dropout: float = 0.1
    observed: int = OBSERVED_STEPS
    predicted: int = 50
    features: int = 6
    lengths_m: tuple[float, float] = (0.30, 0.27)


class ArmLSTM(nn.Module):
    """Stacked LSTMs with dropout after every layer and a dense head. Shapes: (B, N, 6) -> (B, M, 6)."""

    def __init__(self, config: PredictorConfig):
        super().__init__()
        self.config = config
        sizes = [config.features] + [config.hidden] * config.layers
        self.lstms = nn.ModuleList(nn.LSTM(i, o, batch_first=True) for i, o in zip(sizes, sizes[1:]))
        self.head = nn.Linear(config.hidden, config.predicted * config.features)

    def sample_masks(self, batch: int, generator: torch.Generator | None = None) -> list[torch.Tensor]:
        """Inverted-dropout masks, one per layer: (B, N, H) after the inner layers, (B, H) after the last."""
        keep = 1.0 - self.config.dropout
        h, n = self.config.hidden, self.config.observed
        shapes = [(batch, n, h)] * (self.config.layers - 1) + [(batch, h)]
        return [torch.bernoulli(torch.full(s, keep), generator=generator) / keep for s in shapes]

    def forward(self, x: torch.Tensor, masks: list[torch.Tensor] | None = None) -> torch.Tensor:
        """``x`` (B, N, 6) normalised bone vectors -> (B, M, 6) normalised per-step increments.

        ``masks`` (from :meth:`sample_masks`) apply dropout; ``None`` is the deterministic network.
        """
        h = x
        for i, lstm in enumerate(self.lstms):
            h, _ = lstm(h)
            if i == len(self.lstms) - 1:
                h = h[:, -1]
            if masks is not None:
                h = h * masks[i]
        return self.head(h).view(len(x), self.config.predicted, self.config.features)


@dataclass(frozen=True)
class ArmPrediction:
    """K Monte Carlo predictions of the arm over M steps of ``dt_s`` seconds.

    ``samples`` (K, M, 6) bone vectors; ``mean`` and ``variance`` (M, 6) per paper Eq. 4
    (unbiased, K - 1); ``joints`` (K, M, 3, 3) m, reconstructed from the samples with the
    shoulder held at its last observed position and the given bone lengths.
    """

    samples: np.ndarray
    mean: np.ndarray
    variance: np.ndarray
    joints: np.ndarray
    dt_s: float
    inference_time_s: float

    @property
    def mean_joints(self) -> np.ndarray:
        """(M, 3, 3) m: the mean of the sampled joint positions."""
        return self.joints.mean(axis=0)

    @property
    def std_m(self) -> np.ndarray:
        """(M, 3) m: per step and joint, the spread of the sampled positions about their mean,
        sqrt(sum over xyz of the unbiased variance)."""
        k = len(self.joints)
        if k < 2:
            return np.zeros(self.joints.shape[1:3])
        return np.sqrt(self.joints.var(axis=0, ddof=1).sum(axis=-1))


def mc_statistics(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Predictive mean and variance (paper Eq. 4) of ``samples`` (K, ...) over axis 0."""
    k = len(samples)
    mean = samples.mean(axis=0)
    variance = (np.square(samples).sum(axis=0) - k * np.square(mean)) / max(k - 1, 1)
    return mean, np.maximum(variance, 0.0)


class Predictor:
    """A trained :class:`ArmLSTM` with its input/output normalisation.

    ``norm``: ``in_mean``, ``in_std`` (6,) of the observed bone vectors and ``out_std`` (6,) of the
    per-step increments. ``meta``: training record (command, data, split seed, metrics, calibration).
    """

    def __init__(self, model: ArmLSTM, norm: dict[str, np.ndarray], meta: dict | None = None):
        self.model = model.eval()
        self.config = model.config
        self.norm = {k: np.asarray(v, dtype=np.float32) for k, v in norm.items()}
        self.meta = meta or {}

    # -- tensors in and out ------------------------------------------------------------------
    def encode(self, observed_joints: np.ndarray, clean: bool = True) -> tuple[torch.Tensor, np.ndarray]:
        """Observed joints (B, N, 3, 3) -> network input (B, N, 6) and the last bone vectors (B, 6)."""
        joints = clean_observation(observed_joints) if clean else np.asarray(observed_joints, dtype=float)
        bones = bone_vectors(joints)
        x = (bones - self.norm["in_mean"]) / self.norm["in_std"]
        return torch.as_tensor(x, dtype=torch.float32), bones[:, -1]

    def decode(self, out: torch.Tensor, last: torch.Tensor) -> torch.Tensor:
        """Network output (B, M, 6) and last observed bones (B, 6) -> unit bone vectors (B, M, 6)."""
        bones = last[:, None, :] + torch.cumsum(out * torch.as_tensor(self.norm["out_std"]), dim=1)
        pairs = bones.view(*bones.shape[:-1], 2, 3)
        return (pairs / pairs.norm(dim=-1, keepdim=True).clamp_min(1e-8)).view(bones.shape)

    @torch.no_grad()
    def sample_bones(self, observed_joints: np.ndarray, samples: int, seed: int = 0,
                     clean: bool = True) -> np.ndarray:
        """MC-dropout bone vectors (B, K, M, 6) for observations (B, N, 3, 3), in ONE batched pass."""
        x, last = self.encode(observed_joints, clean)
        b = len(x)
        generator = torch.Generator().manual_seed(seed)
        masks = self.model.sample_masks(b * samples, generator)
        out = self.model(x.repeat_interleave(samples, dim=0), masks)
        bones = self.decode(out, torch.as_tensor(last, dtype=torch.float32).repeat_interleave(samples, dim=0))
        return bones.view(b, samples, *bones.shape[1:]).numpy().astype(float)

    def predict(self, observed_joints: np.ndarray, samples: int = 5, seed: int = 0,
                lengths: tuple[float, float] | None = None, clean: bool = True) -> ArmPrediction:
        """Predict the next M steps from observed joints (N, 3, 3), m, with K = ``samples`` MC passes.

        ``lengths``: (upper arm, forearm) m for the reconstruction; default the observation's medians.
        """
        obs = np.asarray(observed_joints, dtype=float)
        if obs.shape != (self.config.observed, 3, 3):
            raise InputError(f"the observation must be ({self.config.observed}, 3, 3) joints, got {obs.shape}")
        if samples < 1:
            raise InputError(f"the number of samples must be >= 1, got {samples}", key="samples")
        if lengths is None:
            lengths = measure_lengths(obs)
        start = time.perf_counter()
        bones = self.sample_bones(obs[None], samples, seed, clean)[0]
        elapsed = time.perf_counter() - start
        shoulder = clean_observation(obs)[-1, 0] if clean else obs[-1, 0]
        mean, variance = mc_statistics(bones)
        joints = reconstruct(shoulder, bones, *lengths)
        return ArmPrediction(bones, mean, variance, joints, DT_S, elapsed)

    # -- files -------------------------------------------------------------------------------
    def save(self, folder: str | Path) -> Path:
        """Write ``folder``/model.pt (weights, config, normalisation, meta), atomically."""
        path = Path(folder) / CHECKPOINT
        blob = {"schema": CHECKPOINT_SCHEMA, "config": asdict(self.config),
                "state_dict": self.model.state_dict(),
                "norm": {k: torch.as_tensor(v) for k, v in self.norm.items()}, "meta": self.meta}
        atomic_save(path, lambda tmp: torch.save(blob, tmp))
        return path

    @classmethod
    def load(cls, folder: str | Path) -> "Predictor":
        """Read a predictor saved by :meth:`save` (a folder or the model.pt in it)."""
        path = Path(folder)
        path = path / CHECKPOINT if path.is_dir() else path
        try:
            blob = torch.load(path, map_location="cpu", weights_only=True)
            config = PredictorConfig(**{**blob["config"], "lengths_m": tuple(blob["config"]["lengths_m"])})
            model = ArmLSTM(config)
            model.load_state_dict(blob["state_dict"])
        except FileNotFoundError:
            raise InputError("predictor checkpoint not found", path) from None
        except Exception as exc:  # torch raises many types for a bad file
            raise InputError(f"not a predictor checkpoint: {exc}".splitlines()[0], path) from None
        return cls(model, {k: v.numpy() for k, v in blob["norm"].items()}, blob.get("meta", {}))


def load_shipped() -> Predictor:
    """The predictor shipped in hrcplan/assets/predictor/ (trained on the synthetic motions)."""
    return Predictor.load(SHIPPED_DIR)


def load_model(spec: str | Path | None) -> Predictor:
    """``None`` or "shipped" -> the shipped predictor; otherwise a folder or checkpoint path."""
    return load_shipped() if spec in (None, "shipped") else Predictor.load(spec)
