"""The LSTM arm-motion predictor with Monte Carlo dropout and a heteroscedastic head (paper Sec. III).

From 50 observed frames (2 s at 25 Hz) it predicts 50 frames (2 s). What the network sees and
says is tied to the motion, not to where the person stands:

* **A frame from the observation itself** (:func:`hrcplan.human.arm.body_frame`): the origin at
  the mean shoulder, the x axis along the mean horizontal arm direction. The observation is
  moved into that frame, cleaned (:func:`hrcplan.human.filtering.clean_observation`), predicted
  and mapped back, so translating or rotating the motion about the vertical moves the prediction
  the same way, exactly.
* **Inputs** (N, 15) per frame: the bone unit vectors (the paper's x = (phi1, phi2)), their
  per-frame increments and the shoulder's per-frame displacement (m), in that frame.
* **Residual outputs**: per-step increments of the bone vectors and of the shoulder position,
  summed from the last observed frame, so a zero output is the zero-velocity prediction. The
  increments are scaled by a motion gate g = s^2 / (s^2 + s0^2), s the fastest joint's net speed
  over the last 0.48 s of the cleaned observation (m/s) and s0 = ``still_speed_m_s``: a still arm
  (s = 0) stays exactly still, whatever the weights.
* **Uncertainty**: three stacked LSTMs each followed by dropout (p = 0.1, also after the last),
  sampled with explicit Bernoulli masks at prediction time (K Monte Carlo passes in one batched
  pass: epistemic spread), and a second dense head giving, per step and joint, the standard
  deviation per axis of an isotropic Gaussian position error (aleatoric, trained with a Gaussian
  negative log-likelihood). With ``cues`` > 0 that head is a small MLP fed by the LSTM state and
  :func:`motion_cues` (joint speeds, the wrist's lift, the time since the wrist last moved, where
  the hand is): trained after the mean (:func:`hrcplan.human.training.train_uncertainty_head`) so
  that the combined variance fits the MC mean's error. The combined uncertainty of a joint at a step is
  u = sqrt(trace of the sample covariance + 3 * mean over samples of sigma^2), in m.
* **Calibrated radius**: per step and joint, radius = q * u, with q the finite-sample
  split-conformal quantile of |error| / u on a calibration split (stored with the weights, see
  :mod:`hrcplan.human.calibration`): a ball of that radius about the MC mean holds the true joint
  with probability >= ``level`` on data like the calibration split. The calibration also holds a
  group-conditional (Mondrian) quantile per motion state of the observation (:func:`motion_state`:
  still, slow or moving by the fastest joint's speed over the last 0.12 s); with the variant
  "combined_by_state" q is that of the observation's state, so the guarantee holds within each
  state, not only on average over them; with "combined_state_and_pooled" the larger of that and
  the pooled q, so it holds both ways.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from hrcplan.errors import InputError
from hrcplan.human.arm import bone_vectors, body_frame, from_frame, measure_lengths, to_frame
from hrcplan.human.filtering import clean_observation
from hrcplan.human.motions import DT_S, OBSERVED_STEPS
from hrcplan.learning import load_checkpoint, save_checkpoint

SHIPPED_DIR = Path(__file__).resolve().parent.parent / "assets" / "predictor"
CHECKPOINT = "model.pt"
CHECKPOINT_SCHEMA = "hrcplan.predictor/2"
INPUTS = 15  # bone vectors (6), their increments (6), shoulder displacement (3)
OUTPUTS = 9  # increments of the bone vectors (6) and of the shoulder position (3)
JOINTS = 3  # shoulder, elbow, wrist: one aleatoric sigma each
GATE_FRAMES = 12  # the motion gate looks at the net displacement over the last 12 frames (0.48 s)
SIGMA_FLOOR_M = 1e-3
STATE_FRAMES = 3  # the motion state looks at the last 3 frame steps (0.12 s)
STATE_EDGES_M_S = (0.05, 0.3)  # fastest-joint speed edges between the motion states, m/s
STATES = ("still", "slow", "moving")
MOVING = STATES[-1]
CUES = 38 + 6 * 12  # motion cues the sigma head (and an MLP mean head) sees (see motion_cues)
CUE_HIDDEN = 64
CUE_SPEEDS_M_S = (0.1, 0.3)  # the wrist speeds whose last crossing the cues time
BY_STATE = "combined_by_state"  # the calibration variant whose radius uses the motion state's quantile
STATE_AND_POOLED = "combined_state_and_pooled"  # ... the larger of the state's and the pooled quantile
RADIUS_VARIANTS = ("combined", BY_STATE, STATE_AND_POOLED)
PATH_HIDDEN = 128  # width of the recent-path encoder's two layers


@dataclass(frozen=True)
class PredictorConfig:
    """Network shape and the motion gate's speed scale ``still_speed_m_s`` (m/s)."""

    hidden: int = 48
    layers: int = 3
    dropout: float = 0.1
    observed: int = OBSERVED_STEPS
    predicted: int = 50
    still_speed_m_s: float = 0.02
    cues: int = 0  # 0: a linear sigma head on the LSTM state; CUES: an MLP on the state and motion_cues
    mean_hidden: int = 0  # > 0 (needs cues): the linear mean head plus an MLP of this width on the state and cues
    path_frames: int = 0  # > 0: a path encoder (an MLP) of the last this many frames joins the LSTM state

    @property
    def path_inputs(self) -> int:
        """The path encoder's inputs (:func:`recent_path`), 0 without one."""
        return 9 * self.path_frames + 6 if self.path_frames else 0

    @property
    def state_size(self) -> int:
        """The width of :meth:`ArmLSTM.state`: the last LSTM's output and the path encoder's."""
        return self.hidden + (PATH_HIDDEN if self.path_frames else 0)

    @classmethod
    def from_dict(cls, d: dict) -> "PredictorConfig":
        unknown = set(d) - set(cls.__dataclass_fields__)
        if unknown:
            raise KeyError(f"unknown config keys {sorted(unknown)}")
        config = cls(**d)
        sizes = {"hidden": config.hidden, "layers": config.layers, "observed": config.observed,
                 "predicted": config.predicted}
        for name, value in sizes.items():
            if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= 4096:
                raise ValueError(f"{name} must be an integer in [1, 4096], got {value!r}")
        if isinstance(config.dropout, bool) or not isinstance(config.dropout, (int, float)) \
                or not 0.0 <= config.dropout < 1.0:
            raise ValueError(f"dropout must be a probability in [0, 1), got {config.dropout!r}")
        if config.cues not in (0, CUES):
            raise ValueError(f"cues must be 0 or {CUES}, got {config.cues!r}")
        if isinstance(config.mean_hidden, bool) or not isinstance(config.mean_hidden, int) \
                or not 0 <= config.mean_hidden <= 4096 or (config.mean_hidden and not config.cues):
            raise ValueError(f"mean_hidden must be an integer in [0, 4096], > 0 only with cues, got {config.mean_hidden!r}")
        if isinstance(config.path_frames, bool) or not isinstance(config.path_frames, int) \
                or not 0 <= config.path_frames < config.observed:
            raise ValueError(f"path_frames must be an integer in [0, {config.observed - 1}], got {config.path_frames!r}")
        if isinstance(config.still_speed_m_s, bool) or not isinstance(config.still_speed_m_s, (int, float)) \
                or not 0.0 < config.still_speed_m_s < 10.0:
            raise ValueError(f"still_speed_m_s must be in (0, 10) m/s, got {config.still_speed_m_s!r}")
        return config


class ArmLSTM(nn.Module):
    """Stacked LSTMs with dropout after every layer, a mean head and a sigma head.

    Shapes: features (B, N, 15) and side inputs ``cues`` (B, config.cues + config.path_inputs): the
    motion cues (with ``config.cues``) followed by the recent path (:func:`recent_path`, with
    ``config.path_frames``) -> increments (B, M, 9) (bone-vector units and m) and sigma (B, M, 3) m.
    With ``config.mean_hidden`` the mean head is the linear one plus an MLP on the state and the cues
    whose last layer starts at zero (so an init's predictions are kept at the start of a fine-tune).
    With ``config.path_frames`` a non-recurrent encoder of the recent path (two ReLU layers, each
    followed by dropout, so MC dropout spreads it too) joins the LSTM state: :meth:`state` is both,
    a linear layer on both that starts at zero adds to the increments, and a cue-fed sigma head reads
    both. The input normalisation (``in_mean``, ``in_std``, ``cue_mean``, ``cue_std``, ``path_mean``,
    ``path_std``) and the output scale (``out_std``) are buffers, so they travel in the state_dict.
    """

    def __init__(self, config: PredictorConfig):
        super().__init__()
        self.config = config
        sizes = [INPUTS] + [config.hidden] * config.layers
        self.lstms = nn.ModuleList(nn.LSTM(i, o, batch_first=True) for i, o in zip(sizes, sizes[1:]))
        self.head = nn.Linear(config.hidden, config.predicted * OUTPUTS)
        if config.cues:
            self.sigma_head = nn.Sequential(nn.Linear(config.state_size + config.cues, CUE_HIDDEN), nn.ReLU(),
                                            nn.Linear(CUE_HIDDEN, CUE_HIDDEN), nn.ReLU(),
                                            nn.Linear(CUE_HIDDEN, config.predicted * JOINTS))
            self.register_buffer("cue_mean", torch.zeros(config.cues))
            self.register_buffer("cue_std", torch.ones(config.cues))
        else:
            self.sigma_head = nn.Linear(config.hidden, config.predicted * JOINTS)
        nn.init.zeros_(self.head.weight)  # start at the zero-velocity prediction
        nn.init.zeros_(self.head.bias)
        if config.mean_hidden:
            self.mean_mlp = nn.Sequential(nn.Linear(config.hidden + config.cues, config.mean_hidden), nn.ReLU(),
                                          nn.Linear(config.mean_hidden, config.mean_hidden), nn.ReLU(),
                                          nn.Linear(config.mean_hidden, config.predicted * OUTPUTS))
            nn.init.zeros_(self.mean_mlp[-1].weight)
            nn.init.zeros_(self.mean_mlp[-1].bias)
        if config.path_frames:
            self.path_encoder = nn.Sequential(nn.Linear(config.path_inputs, PATH_HIDDEN), nn.ReLU(),
                                              nn.Linear(PATH_HIDDEN, PATH_HIDDEN), nn.ReLU())
            self.path_head = nn.Linear(config.state_size, config.predicted * OUTPUTS)
            nn.init.zeros_(self.path_head.weight)  # a new encoder starts at the init's prediction
            nn.init.zeros_(self.path_head.bias)
            self.register_buffer("path_mean", torch.zeros(config.path_inputs))
            self.register_buffer("path_std", torch.ones(config.path_inputs))
        self.register_buffer("in_mean", torch.zeros(INPUTS))
        self.register_buffer("in_std", torch.ones(INPUTS))
        self.register_buffer("out_std", torch.ones(OUTPUTS))

    def _set_buffers(self, **values) -> None:
        """Copy each array into the buffer of its name (the normalisation travels in the state_dict)."""
        for name, value in values.items():
            getattr(self, name).copy_(torch.as_tensor(np.asarray(value), dtype=torch.float32))

    def set_normalisation(self, in_mean, in_std, out_std) -> None:
        self._set_buffers(in_mean=in_mean, in_std=in_std, out_std=out_std)

    def set_cue_normalisation(self, cue_mean, cue_std) -> None:
        self._set_buffers(cue_mean=cue_mean, cue_std=cue_std)

    def set_path_normalisation(self, path_mean, path_std) -> None:
        self._set_buffers(path_mean=path_mean, path_std=path_std)

    def sample_masks(self, batch: int, generator: torch.Generator | None = None) -> list[torch.Tensor]:
        """Inverted-dropout masks, one per layer: (B, N, H) after the inner LSTMs, (B, H) after the last,
        then (B, PATH_HIDDEN) after each of the path encoder's two layers (drawn last, so an init's
        LSTM masks are the same for the same generator)."""
        keep = 1.0 - self.config.dropout
        h, n = self.config.hidden, self.config.observed
        shapes = [(batch, n, h)] * (self.config.layers - 1) + [(batch, h)]
        shapes += [(batch, PATH_HIDDEN)] * 2 if self.config.path_frames else []
        return [torch.bernoulli(torch.full(s, keep), generator=generator) / keep for s in shapes]

    def state(self, x: torch.Tensor, masks: list[torch.Tensor] | None = None, cues: torch.Tensor | None = None
              ) -> torch.Tensor:
        """The last LSTM's (dropped-out) output at the last step (B, H) of features ``x`` (B, N, 15),
        with ``config.path_frames`` followed by the path encoder's (dropped-out) output (B, PATH_HIDDEN)
        of the recent path in the side inputs ``cues``; ``masks`` (from :meth:`sample_masks`) apply
        dropout, ``None`` is the deterministic network."""
        h = (x - self.in_mean) / self.in_std
        for i, lstm in enumerate(self.lstms):
            h, _ = lstm(h)
            if i == len(self.lstms) - 1:
                h = h[:, -1]
            if masks is not None:
                h = h * masks[i]
        if not self.config.path_frames:
            return h
        if cues is None:
            raise ValueError("the path encoder needs the recent path")
        z = (cues[:, self.config.cues:] - self.path_mean) / self.path_std
        for j, layer in enumerate((self.path_encoder[:2], self.path_encoder[2:])):
            z = layer(z)
            if masks is not None:
                z = z * masks[self.config.layers + j]
        return torch.cat([h, z], dim=-1)

    def _with_cues(self, h: torch.Tensor, cues: torch.Tensor | None) -> torch.Tensor:
        if cues is None:
            raise ValueError("this head needs the motion cues")
        return torch.cat([h, (cues[:, :self.config.cues] - self.cue_mean) / self.cue_std], dim=-1)

    def increments(self, h: torch.Tensor, cues: torch.Tensor | None = None) -> torch.Tensor:
        """The mean head: increments (B, M, 9) of states ``h`` (B, config.state_size) (and the side
        inputs ``cues`` with ``config.mean_hidden``)."""
        lstm = h[:, :self.config.hidden]
        out = self.head(lstm)
        if self.config.mean_hidden:
            out = out + self.mean_mlp(self._with_cues(lstm, cues))
        if self.config.path_frames:
            out = out + self.path_head(h)
        return out.view(len(h), self.config.predicted, OUTPUTS) * self.out_std

    def sigma(self, h: torch.Tensor, cues: torch.Tensor | None = None) -> torch.Tensor:
        """The sigma head: per-axis std (B, M, 3) m of states ``h`` (B, config.state_size) and the side
        inputs ``cues``: a cue-fed head reads the whole state, a linear one the LSTM's part."""
        h = self._with_cues(h, cues) if self.config.cues else h[:, :self.config.hidden]
        raw = self.sigma_head(h).view(len(h), self.config.predicted, JOINTS)
        return SIGMA_FLOOR_M + 0.05 * nn.functional.softplus(raw)

    def forward(self, x: torch.Tensor, masks: list[torch.Tensor] | None = None, cues: torch.Tensor | None = None
                ) -> tuple[torch.Tensor, torch.Tensor]:
        """``x`` (B, N, 15) features and the side inputs ``cues`` (see the class) -> (increments
        (B, M, 9), sigma (B, M, 3) m); ``masks`` as in :meth:`state`."""
        h = self.state(x, masks, cues)
        return self.increments(h, cues), self.sigma(h, cues)


@dataclass
class Encoded:
    """An observation batch in its own frame: network ``x`` (B, N, 15), the side inputs ``cues``
    (B, config.cues + config.path_inputs: the motion cues, then the recent path; None for a model
    that takes neither), the motion ``gate`` (B,), the last cleaned frame-joints ``last`` (B, 3, 3) m, and
    the frame (``origin`` (B, 3), ``heading`` (B,))."""

    x: torch.Tensor
    cues: torch.Tensor | None
    gate: torch.Tensor
    last: np.ndarray
    origin: np.ndarray
    heading: np.ndarray


def features(frame_joints: np.ndarray) -> np.ndarray:
    """Network inputs (B, N, 15) of cleaned joints (B, N, 3, 3) in the observation's frame."""
    bones = bone_vectors(frame_joints)
    d_bones = np.diff(bones, axis=1, prepend=bones[:, :1])
    d_shoulder = np.diff(frame_joints[:, :, 0], axis=1, prepend=frame_joints[:, :1, 0])
    return np.concatenate([bones, d_bones, d_shoulder], axis=-1)


def motion_cues(frame_joints: np.ndarray) -> np.ndarray:
    """What tells how far the arm is about to go, (B, CUES), of cleaned joints (B, N, 3, 3) in the
    observation's frame: each joint's speed (m/s) over the last step, the last 3 and 12 steps and its
    fastest step; the wrist's vertical speed and its change over 3 steps (the lift that leads into a
    reach); the time (s) since the wrist last moved faster than each of :data:`CUE_SPEEDS_M_S` (the
    observation's length plus one step if it never did: a dwell's age); elbow and wrist relative to
    the shoulder (m); the wrist's distance from its mean position and its range over the window (m);
    the wrist's velocity (m/s) and acceleration (m/s^2) and the elbow's velocity over the last 3 steps;
    the time (s) the wrist has now moved faster than each of :data:`CUE_SPEEDS_M_S` without a break
    (the age of the motion under way, 0 at rest) and the wrist's displacement (m) since that motion
    at the higher speed began (a minimum-jerk reach's way so far and speed now pin its remainder);
    the elbow's and the wrist's path over the 12 frames before the last, relative to the last (m)."""
    b = len(frame_joints)
    velocity = np.diff(frame_joints, axis=1) / DT_S  # (B, N - 1, 3, 3)
    speed = np.linalg.norm(velocity, axis=-1)  # (B, N - 1, 3)
    wrist = frame_joints[:, :, 2]
    steps = speed.shape[1]
    since = []
    for edge in CUE_SPEEDS_M_S:
        above = speed[:, :, 2] > edge
        last = steps - 1 - np.argmax(above[:, ::-1], axis=1)  # the last fast step
        since.append(np.where(above.any(axis=1), (steps - 1 - last) * DT_S, (steps + 1) * DT_S))
    lift = velocity[:, :, 2, 2]
    span = min(3, steps - 1)
    under_way = []
    for edge in CUE_SPEEDS_M_S:
        slow = speed[:, ::-1, 2] <= edge
        under_way.append(np.where(slow.any(axis=1), np.argmax(slow, axis=1), steps))  # fast steps up to now
    begun = np.clip(steps - under_way[-1], 0, steps)  # the frame the motion at the higher speed began
    recent = velocity[:, -span:].mean(axis=1)  # (B, 3, 3)
    earlier = velocity[:, -2 * span:-span].mean(axis=1) if steps >= 2 * span else velocity[:, :1].mean(axis=1)
    return np.concatenate([
        speed[:, -1], speed[:, -3:].mean(axis=1), speed[:, -12:].mean(axis=1), speed.max(axis=1),
        lift[:, -1:], (lift[:, -1:] - lift[:, -1 - span:-span]) / (span * DT_S), np.stack(since, axis=1),
        (frame_joints[:, -1, 1:] - frame_joints[:, -1, :1]).reshape(b, 6),
        np.linalg.norm(wrist[:, -1] - wrist.mean(axis=1), axis=-1)[:, None],
        np.linalg.norm(wrist.max(axis=1) - wrist.min(axis=1), axis=-1)[:, None],
        recent[:, 2], (recent[:, 2] - earlier[:, 2]) / (span * DT_S), recent[:, 1],
        np.stack(under_way, axis=1) * DT_S, wrist[:, -1] - wrist[np.arange(b), begun],
        _recent_path(frame_joints)], axis=1)


def _before_last(frame_joints: np.ndarray, frames: int) -> np.ndarray:
    """(B, frames, 3, 3) the joints over the ``frames`` frames before the last, minus the last (m);
    the first frame repeated in a shorter observation."""
    idx = np.clip(np.arange(-frames - 1, -1) + frame_joints.shape[1], 0, None)
    return frame_joints[:, idx] - frame_joints[:, -1:]


def _recent_path(frame_joints: np.ndarray, frames: int = 12) -> np.ndarray:
    """(B, 6 * frames) elbow and wrist over the ``frames`` frames before the last, minus the last (m)."""
    return _before_last(frame_joints, frames)[:, :, 1:].reshape(len(frame_joints), -1)


def recent_path(frame_joints: np.ndarray, frames: int) -> np.ndarray:
    """What the path encoder reads, (B, 9 * frames + 6), of cleaned joints (B, N, 3, 3) in the
    observation's frame: shoulder, elbow and wrist over the ``frames`` frames before the last, minus
    the last (m), then the last elbow and wrist relative to the shoulder (m)."""
    b, last = len(frame_joints), frame_joints[:, -1]
    return np.concatenate([_before_last(frame_joints, frames).reshape(b, -1),
                           (last[:, 1:] - last[:, :1]).reshape(b, 6)], axis=1)


def motion_gate(frame_joints: np.ndarray, still_speed_m_s: float) -> np.ndarray:
    """g = s^2 / (s^2 + s0^2) (B,), s the fastest joint's net speed (m/s) over the last 0.48 s."""
    span = min(GATE_FRAMES, frame_joints.shape[1] - 1)
    speed = np.linalg.norm(frame_joints[:, -1] - frame_joints[:, -1 - span], axis=-1).max(axis=-1) / (span * DT_S)
    return speed**2 / (speed**2 + still_speed_m_s**2)


def recent_speed(frame_joints: np.ndarray) -> np.ndarray:
    """The fastest joint's speed (B,), m/s, over the last 0.12 s of cleaned joints (B, N, 3, 3)."""
    span = min(STATE_FRAMES, frame_joints.shape[1] - 1)
    return np.linalg.norm(frame_joints[:, -1] - frame_joints[:, -1 - span], axis=-1).max(axis=-1) / (span * DT_S)


def motion_state(frame_joints: np.ndarray, edges_m_s=STATE_EDGES_M_S) -> np.ndarray:
    """The motion state (B,) of cleaned observations (B, N, 3, 3): one of :data:`STATES` by
    :func:`recent_speed` against ``edges_m_s`` (ascending, one fewer than the states)."""
    return np.asarray(STATES)[np.digitize(recent_speed(frame_joints), np.asarray(edges_m_s, float))]


def decode(increments: torch.Tensor, gate: torch.Tensor, last: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
    """Frame joints (B, M, 3, 3) from gated increments (B, M, 9), the last frame joints (B, 3, 3)
    and bone lengths (B, 2) m: bone vectors and shoulder summed from the last frame, renormalised."""
    inc = increments * gate[:, None, None]
    last_bones = last[:, 1:] - last[:, :-1]
    last_bones = last_bones / last_bones.norm(dim=-1, keepdim=True).clamp_min(1e-9)  # (B, 2, 3)
    bones = last_bones[:, None] + torch.cumsum(inc[..., :6], dim=1).view(*inc.shape[:2], 2, 3)
    bones = bones / bones.norm(dim=-1, keepdim=True).clamp_min(1e-8)
    shoulder = last[:, None, 0] + torch.cumsum(inc[..., 6:], dim=1)
    elbow = shoulder + lengths[:, None, 0:1] * bones[:, :, 0]
    wrist = elbow + lengths[:, None, 1:2] * bones[:, :, 1]
    return torch.stack([shoulder, elbow, wrist], dim=-2)


@dataclass(frozen=True)
class ArmPrediction:
    """K Monte Carlo predictions of the arm over M steps of ``dt_s`` seconds.

    ``joints`` (K, M, 3, 3) m, world frame (shoulder, elbow, wrist), each sample's bone lengths
    exactly the given ones; ``samples`` (K, M, 6) their bone unit vectors and ``mean``,
    ``variance`` (M, 6) per paper Eq. 4 (unbiased, K - 1); ``sigma_m`` (K, M, 3) the aleatoric
    per-axis std of each joint's position; ``radius_m`` (M, 3) the calibrated interval radius of
    each joint (shoulder, elbow, wrist) about :attr:`mean_joints` at probability ``level``, or
    None for an uncalibrated model; ``state`` the observation's :func:`motion_state` (None for a
    calibration without per-state quantiles), whose quantile scales the radius when the
    calibration's variant is "combined_by_state" (with the pooled one: "combined_state_and_pooled").
    """

    samples: np.ndarray
    mean: np.ndarray
    variance: np.ndarray
    joints: np.ndarray
    sigma_m: np.ndarray
    radius_m: np.ndarray | None
    level: float | None
    dt_s: float
    inference_time_s: float
    state: str | None = None

    @property
    def mean_joints(self) -> np.ndarray:
        """(M, 3, 3) m: the mean of the sampled joint positions."""
        return self.joints.mean(axis=0)

    @property
    def std_m(self) -> np.ndarray:
        """(M, 3) m: the MC-dropout (epistemic) spread per step and joint, sqrt(sum over xyz of the
        unbiased variance of the sampled positions)."""
        if len(self.joints) < 2:
            return np.zeros(self.joints.shape[1:3])
        return np.sqrt(self.joints.var(axis=0, ddof=1).sum(axis=-1))

    @property
    def uncertainty_m(self) -> np.ndarray:
        """(M, 3) m: the combined uncertainty sqrt(std_m^2 + 3 mean sigma^2) the radius scales."""
        return combined_uncertainty(self.joints, self.sigma_m)

    @property
    def capsule_radius_m(self) -> np.ndarray:
        """(M, 2) m: how much the collision checker widens the upper-arm and forearm capsules about
        the mean pose at each step — the larger of the calibrated radius of the capsule's ends and
        the samples' largest distance from the mean there (the checker's sample envelope). Zeros
        for an uncalibrated model's calibrated part."""
        dev = np.linalg.norm(self.joints - self.mean_joints, axis=-1).max(axis=0)  # (M, 3)
        spread = np.stack([dev[:, :2].max(1), dev[:, 1:].max(1)], axis=1)
        if self.radius_m is None:
            return spread
        r = self.radius_m
        return np.maximum(np.stack([r[:, :2].max(1), r[:, 1:].max(1)], axis=1), spread)

    def arm(self, spec, now: np.ndarray, steps: np.ndarray | None = None):
        """The :class:`~hrcplan.collision.HumanArm` the checker uses: step 0 ``now`` (3, 3), then the
        K samples at ``steps`` (default all), each capsule widened so that the checker's envelope
        about the mean is exactly :attr:`capsule_radius_m` at those steps."""
        from hrcplan.collision import HumanArm

        steps = np.arange(self.joints.shape[1]) if steps is None else np.asarray(steps)
        dev = np.linalg.norm(self.joints - self.mean_joints, axis=-1).max(axis=0)
        spread = np.stack([dev[:, :2].max(1), dev[:, 1:].max(1)], axis=1)
        extra = np.concatenate([np.zeros((1, 2)), (self.capsule_radius_m - spread)[steps]])
        arm = HumanArm.now_and_ahead(spec, now, self.joints[:, steps], (steps + 1) * self.dt_s)
        return HumanArm(arm.joints, arm.radii, arm.margin, arm.times_s, extra)


def combined_uncertainty(joints: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """sqrt(trace of the sample covariance + 3 * mean sigma^2) over the sample axis -3 of
    ``joints`` (..., K, M, 3, 3) and ``sigma`` (..., K, M, 3) -> (..., M, 3) m."""
    k = joints.shape[-4]
    epistemic = joints.var(axis=-4, ddof=1).sum(axis=-1) if k > 1 else np.zeros(joints.shape[:-4] + joints.shape[-3:-1])
    return np.sqrt(epistemic + 3.0 * np.square(sigma).mean(axis=-3))


def mc_statistics(samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Predictive mean and variance (paper Eq. 4) of ``samples`` (K, ...) over axis 0."""
    k = len(samples)
    mean = samples.mean(axis=0)
    variance = (np.square(samples).sum(axis=0) - k * np.square(mean)) / max(k - 1, 1)
    return mean, np.maximum(variance, 0.0)


class Predictor:
    """A trained :class:`ArmLSTM` with its record ``meta`` (command, data, metrics) and its
    ``calibration`` (``level``, ``quantile`` (M, 3) per step and joint, ``samples_k``, ``n``)."""

    def __init__(self, model: ArmLSTM, meta: dict | None = None, calibration: dict | None = None):
        self.model = model.eval()
        self.config = model.config
        self.meta = meta or {}
        self.calibration = calibration

    # -- tensors in and out ------------------------------------------------------------------
    def encode(self, observed_joints: np.ndarray, clean: bool = True) -> Encoded:
        """Observed joints (B, N, 3, 3), m, world -> network input in the observation's own frame."""
        obs = np.asarray(observed_joints, dtype=float)
        origin, heading = body_frame(obs)
        local = to_frame(obs, origin, heading)
        if clean:
            local = clean_observation(local)
        side = ([motion_cues(local)] if self.config.cues else []) \
            + ([recent_path(local, self.config.path_frames)] if self.config.path_frames else [])
        return Encoded(torch.as_tensor(features(local), dtype=torch.float32),
                       torch.as_tensor(np.concatenate(side, axis=1), dtype=torch.float32) if side else None,
                       torch.as_tensor(motion_gate(local, self.config.still_speed_m_s), dtype=torch.float32),
                       local[:, -1], origin, heading)

    @torch.no_grad()
    def sample(self, observed_joints: np.ndarray, samples: int, seed: int = 0, lengths: np.ndarray | None = None,
               clean: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """MC-dropout joints (B, K, M, 3, 3), m, world, and sigma (B, K, M, 3), m, in ONE batched pass.

        ``lengths`` (B, 2) or (2,) m: (upper arm, forearm); default each observation's medians.
        """
        obs = np.asarray(observed_joints, dtype=float)
        b = len(obs)
        lengths = np.median(np.linalg.norm(np.diff(obs, axis=-2), axis=-1), axis=1) if lengths is None \
            else np.broadcast_to(np.asarray(lengths, dtype=float), (b, 2))
        enc = self.encode(obs, clean)
        generator = torch.Generator().manual_seed(int(seed))
        masks = self.model.sample_masks(b * samples, generator)
        cues = None if enc.cues is None else enc.cues.repeat_interleave(samples, dim=0)
        increments, sigma = self.model(enc.x.repeat_interleave(samples, dim=0), masks, cues)
        rep = lambda a: torch.as_tensor(np.array(a) if isinstance(a, np.ndarray) else a,  # noqa: E731
                                      dtype=torch.float32).repeat_interleave(samples, dim=0)
        local = decode(increments, rep(enc.gate), rep(enc.last), rep(lengths)).numpy().astype(float)
        local = local.reshape(b, samples, *local.shape[1:])
        return from_frame(local, enc.origin, enc.heading), sigma.numpy().astype(float).reshape(b, samples, -1, JOINTS)

    def predict(self, observed_joints: np.ndarray, samples: int = 5, seed: int = 0,
                lengths: tuple[float, float] | None = None, clean: bool = True) -> ArmPrediction:
        """Predict the next M steps from observed joints (N, 3, 3), m, with K = ``samples`` MC passes.

        ``lengths``: (upper arm, forearm) m of the predicted arm; default the observation's medians.
        """
        obs = np.asarray(observed_joints, dtype=float)
        if obs.shape != (self.config.observed, 3, 3):
            raise InputError(f"the observation must be ({self.config.observed}, 3, 3) joints, got {obs.shape}")
        if not np.isfinite(obs).all():
            raise InputError("the observation holds NaN or infinite values")
        if samples < 1:
            raise InputError(f"the number of samples must be >= 1, got {samples}", key="samples")
        if lengths is None:
            lengths = measure_lengths(obs)
        start = time.perf_counter()
        joints, sigma = self.sample(obs[None], samples, seed, np.asarray(lengths, dtype=float), clean)
        elapsed = time.perf_counter() - start
        joints, sigma = joints[0], sigma[0]
        if not (np.isfinite(joints).all() and np.isfinite(sigma).all()):
            where = self.meta.get("path", "the model") if isinstance(self.meta, dict) else "the model"
            raise InputError(f"the predictor's output is not finite (NaN or infinite weights or normalisation in "
                             f"{where})", key="model")
        bones = bone_vectors(joints)
        mean, variance = mc_statistics(bones)
        radius, level, state = None, None, None
        if self.calibration is not None:
            state = str(self.states(obs[None])[0]) if self.calibration.get("states") else None
            radius = self.quantile(state if self.by_state else None) * combined_uncertainty(joints, sigma)
            level = float(self.calibration["level"])
        return ArmPrediction(bones, mean, variance, joints, sigma, radius, level, DT_S, elapsed, state)

    def states(self, observed_joints: np.ndarray, edges_m_s: tuple[float, ...] | None = None) -> np.ndarray:
        """The :func:`motion_state` (B,) of observations (B, N, 3, 3), m, world, cleaned in their own
        frame as the network sees them; ``edges_m_s`` default :attr:`state_edges`."""
        obs = np.asarray(observed_joints, dtype=float)
        origin, heading = body_frame(obs)
        local = clean_observation(to_frame(obs, origin, heading))
        return motion_state(local, self.state_edges if edges_m_s is None else edges_m_s)

    @property
    def state_edges(self) -> tuple[float, ...]:
        """The speed edges (m/s) of the motion states of the calibration (default :data:`STATE_EDGES_M_S`)."""
        states = (self.calibration or {}).get("states")
        return tuple(states["edges_m_s"]) if states else STATE_EDGES_M_S

    @property
    def variant(self) -> str | None:
        """The calibration variant the radius uses (one of :data:`RADIUS_VARIANTS`), None uncalibrated."""
        return None if self.calibration is None else self.calibration.get("variant", "combined")

    @property
    def by_state(self) -> bool:
        """Whether the radius depends on the observation's motion state (variant "combined_by_state":
        the state's quantile; "combined_state_and_pooled": the larger of it and the pooled one)
        rather than only on the quantile pooled over all windows ("combined")."""
        cal = self.calibration
        return cal is not None and self.variant in (BY_STATE, STATE_AND_POOLED) and bool(cal.get("states"))

    def quantile(self, state: str | None = None, variant: str | None = None) -> np.ndarray:
        """The calibrated quantile (M, 3) that scales the combined uncertainty of an observation in
        motion ``state`` under ``variant`` (default the calibration's): the pooled one for
        "combined" or without a state, the state's own for "combined_by_state", the larger of the
        two per step and joint for "combined_state_and_pooled" (so the radius is valid both within
        the state and over all windows: each of the two alone holds the truth with probability >=
        level, the larger ball at least as often)."""
        cal = self.calibration
        pooled = np.asarray(cal["quantile"], dtype=float)
        variant = self.variant if variant is None else variant
        if state is None or not cal.get("states") or variant == "combined":
            return pooled
        own = np.asarray(cal["states"]["quantile"][state], dtype=float)
        return np.maximum(own, pooled) if variant == STATE_AND_POOLED else own

    # -- files -------------------------------------------------------------------------------
    def save(self, folder: str | Path) -> Path:
        """Write ``folder``/model.pt (weights with normalisation, config, calibration, meta), atomically."""
        meta = {"record": self.meta, "calibration": self.calibration}
        return save_checkpoint(Path(folder) / CHECKPOINT, CHECKPOINT_SCHEMA, self.model, asdict(self.config), meta)

    @classmethod
    def load(cls, folder: str | Path) -> "Predictor":
        """Read a predictor saved by :meth:`save` (a folder or the model.pt in it); InputError if bad."""
        path = Path(folder)
        path = path / CHECKPOINT if path.is_dir() else path
        model, _, meta = load_checkpoint(path, CHECKPOINT_SCHEMA, lambda c: ArmLSTM(PredictorConfig.from_dict(c)))
        calibration = meta.get("calibration")
        if calibration is not None:
            try:
                q = np.asarray(calibration.get("quantile"), dtype=float)
                level = float(calibration.get("level"))
            except (TypeError, ValueError, AttributeError):
                raise InputError("calibration quantile and level must be numbers", path, "meta.calibration") from None
            if not 0.0 < level < 1.0:
                raise InputError(f"calibration level must be in (0, 1), got {level:g}", path, "meta.calibration.level")
            if q.shape != (model.config.predicted, JOINTS) or not np.isfinite(q).all() or not (q > 0).all():
                raise InputError(f"calibration quantile must be positive ({model.config.predicted}, {JOINTS}), "
                                 f"got shape {q.shape}", path, "meta.calibration")
            _check_states(calibration.get("states"), model.config.predicted, path)
            variant = calibration.get("variant", "combined")
            if variant not in RADIUS_VARIANTS or (variant != "combined" and not calibration.get("states")):
                raise InputError(f"calibration variant must be 'combined', '{BY_STATE}' or '{STATE_AND_POOLED}' (these "
                                 f"two with states), got {variant!r}", path, "meta.calibration.variant")
        return cls(model, meta.get("record", {}), calibration)


def _check_states(states, steps: int, path: Path) -> None:
    """InputError unless ``states`` is None or {edges_m_s: ascending speeds, quantile: {state:
    positive (steps, 3)}} over exactly the :data:`STATES`."""
    if states is None:
        return
    key = "meta.calibration.states"
    try:
        edges = np.asarray(states["edges_m_s"], dtype=float)
        quantiles = {name: np.asarray(states["quantile"][name], dtype=float) for name in STATES}
        extra = set(states["quantile"]) - set(STATES)
    except (TypeError, ValueError, KeyError, IndexError):
        raise InputError(f"must hold edges_m_s and a quantile for each of {list(STATES)}", path, key) from None
    if extra or edges.shape != (len(STATES) - 1,) or not (np.diff(edges) > 0).all() or not (edges > 0).all():
        raise InputError(f"edges_m_s must be {len(STATES) - 1} ascending positive speeds and the states "
                         f"{list(STATES)}", path, key)
    for name, q in quantiles.items():
        if q.shape != (steps, JOINTS) or not np.isfinite(q).all() or not (q > 0).all():
            raise InputError(f"quantile of state {name!r} must be positive ({steps}, {JOINTS}), got shape {q.shape}",
                             path, key)


def load_shipped() -> Predictor:
    """The predictor shipped in hrcplan/assets/predictor/ (see its model_card.md)."""
    return Predictor.load(SHIPPED_DIR)


def load_model(spec: str | Path | None) -> Predictor:
    """``None`` or "shipped" -> the shipped predictor; otherwise a folder or checkpoint path."""
    return load_shipped() if spec in (None, "shipped") else Predictor.load(spec)
