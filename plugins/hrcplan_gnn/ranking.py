"""Ranking the network's hypotheses by their outcomes, not by imitation alone.

The imitation loss (:func:`hrcplan_gnn.model.wta_loss`) teaches the score head which hypothesis is
nearest to the expert's next waypoint, whether or not that step is even possible. The planner needs
the first hypothesis it tries to be a valid step that makes progress. So, for training states (the
expert paths' waypoints and goals of :func:`hrcplan_gnn.training.build_samples`), every hypothesis
is labelled by its outcome (:func:`label_outcomes`):

* ``valid``: its state and its straight motion from the current state are free of collision and
  inside the limits, checked by the core's checker in batch at the expert's resolution;
* ``error``: its one-step error (rad^2) to the expert's next waypoint, the oracle's progress.

The score head is then trained alone on those labels (:func:`train_ranking`) with a listwise loss:
the cross-entropy of the scores' softmax against the target distribution ``valid * (EPS +
exp(-error / TAU))`` normalised per state, so valid hypotheses near the expert come first and
invalid ones last. The score head reads detached features (:meth:`GraphPlannerNet.encode_packed`),
so these are computed once, and the steps the network proposes do not change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

from hrcplan.collision import CollisionChecker
from hrcplan.learning import FitSettings, fit
from hrcplan.robot import Robot
from hrcplan_gnn.planner import limit_step  # the planner's own clipping of a step

TAU = 0.01  # rad^2: how fast the target weight falls with the one-step error
EPS = 0.05  # the target weight of a valid hypothesis far from the expert, relative to one on it
LABEL_BATCH = 256  # states per network call while labelling


@dataclass
class OutcomeLabels:
    """Per state (N) of a labelled sample set: the score head's input ``rank_input`` (N, 2C); per
    hypothesis (N, H) ``valid`` and ``error`` (rad^2), and the shipped ranking's ``logits``; the
    straight step's ``straight_valid`` (N,) and ``straight_error`` (N,) rad^2; ``scene`` (N,)."""

    rank_input: np.ndarray
    logits: np.ndarray
    valid: np.ndarray
    error: np.ndarray
    straight_valid: np.ndarray
    straight_error: np.ndarray
    scene: np.ndarray

    def __len__(self) -> int:
        return len(self.scene)

    def target(self) -> np.ndarray:
        """The listwise target (N, H), rows summing to 1 where any hypothesis is valid, else 0."""
        w = self.valid * (EPS + np.exp(-self.error / TAU))
        total = w.sum(1, keepdims=True)
        return np.divide(w, total, out=np.zeros_like(w), where=total > 0)


def motions_valid(checker: CollisionChecker, q: np.ndarray, ends: np.ndarray, resolution_rad: float) -> np.ndarray:
    """Whether each straight motion ``q[i] -> ends[i, j]`` is valid: ``q`` (N, dof), ``ends`` (N, M, dof)
    -> (N, M) bool. Every motion is sampled at ``resolution_rad`` (both ends included) and all samples
    go to the checker in one batched call."""
    n, m, dof = ends.shape
    steps = int(max(1, np.ceil(np.abs(ends - q[:, None]).max() / resolution_rad)))
    t = np.linspace(0.0, 1.0, steps + 1)
    qs = q[:, None, None] + t[None, None, :, None] * (ends - q[:, None])[:, :, None]  # (N, M, T, dof)
    return checker.valid_batch(qs.reshape(-1, dof)).reshape(n, m, steps + 1).all(-1)


@torch.no_grad()
def label_outcomes(net, samples, checkers: dict[int, CollisionChecker], resolution_rad: float,
                   on_batch=None) -> OutcomeLabels:
    """The :class:`OutcomeLabels` of every sample of ``samples`` (:class:`hrcplan_gnn.training.Samples`),
    each checked with the checker of its scene (``checkers[scene index]``) at ``resolution_rad``."""
    net.eval()
    max_step = net.config.max_step_rad
    parts: dict[str, list] = {k: [] for k in ("rank_input", "logits", "valid", "error", "straight_valid",
                                              "straight_error")}
    for start in range(0, len(samples), LABEL_BATCH):
        idx = np.arange(start, min(start + LABEL_BATCH, len(samples)))
        h, a_norm, graph, first, q, goal, _ = samples.batch(idx)
        steps, rank_input = net.encode_packed(h, a_norm, graph, first, q, goal)
        q_np, goal_np, target = samples.q[idx], samples.goal[idx], samples.target[idx]
        ends = q_np[:, None] + limit_step(steps.double().numpy(), max_step)  # (B, H, dof)
        straight = q_np + limit_step(goal_np - q_np, max_step)  # (B, dof)
        cands = np.concatenate([ends, straight[:, None]], axis=1)
        valid = np.zeros(cands.shape[:2], dtype=bool)
        for s in np.unique(samples.scene[idx]):
            rows = samples.scene[idx] == s
            valid[rows] = motions_valid(checkers[int(s)], q_np[rows], cands[rows], resolution_rad)
        error = ((cands - target[:, None]) ** 2).sum(-1)
        parts["rank_input"].append(rank_input.numpy())
        parts["logits"].append(net.score(rank_input).numpy())
        parts["valid"].append(valid[:, :-1])
        parts["error"].append(error[:, :-1])
        parts["straight_valid"].append(valid[:, -1])
        parts["straight_error"].append(error[:, -1])
        if on_batch is not None:
            on_batch(len(idx))
    return OutcomeLabels(scene=samples.scene.copy(), **{k: np.concatenate(v) for k, v in parts.items()})


def scene_checker(robot: Robot, scenes: list[dict], k: int) -> CollisionChecker:
    """A single-threaded checker of scene ``k`` of expert-data scene records."""
    from hrcplan_gnn.datasets import scene_from_record

    obstacles, arm = scene_from_record(scenes[k])
    return CollisionChecker(robot, obstacles, arm, threads=1)


def scene_checkers(robot: Robot, scenes: list[dict], wanted) -> dict[int, CollisionChecker]:
    """One single-threaded checker per wanted scene index of expert-data scene records (each holds
    its meshes, about 10 MB: for many scenes, build them one at a time with :func:`scene_checker`)."""
    return {k: scene_checker(robot, scenes, k) for k in sorted(set(int(s) for s in wanted))}


def listwise_loss(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Cross-entropy of softmax(``logits``) (B, H) against ``target`` (B, H), rows summing to 1."""
    return -(target * torch.log_softmax(logits, dim=1)).sum(1).mean()


def ranking_metrics(logits: np.ndarray, labels: OutcomeLabels) -> dict:
    """How a ranking (``logits`` (N, H)) does on labelled states: the share whose first-ranked
    hypothesis is valid, beside the straight step's and the share with any valid hypothesis (what a
    perfect ranking reaches); and the one-step error (rad^2) of the first-ranked hypothesis beside
    the straight step's."""
    rows = np.arange(len(labels))
    top = logits.argmax(1)
    return {"top1_valid": float(labels.valid[rows, top].mean()),
            "straight_valid": float(labels.straight_valid.mean()),
            "any_valid": float(labels.valid.any(1).mean()),
            "top1_error": float(labels.error[rows, top].mean()),
            "straight_error": float(labels.straight_error.mean())}


@dataclass(frozen=True)
class RankSettings:
    epochs: int = 60
    batch_size: int = 256
    lr: float = 1e-3
    weight_decay: float = 1e-5
    patience: int = 10
    seed: int = 0
    threads: int = 1


def train_ranking(net, train: OutcomeLabels, val: OutcomeLabels, settings: RankSettings) -> dict:
    """Train ``net.score`` in place on the outcome labels (states with no valid hypothesis carry no
    ranking and are left out), keeping the best epoch on ``val``; return the fit's history and the
    ranking metrics on ``val`` before and after."""
    before = ranking_metrics(val.logits, val)

    def tensors(labels: OutcomeLabels):
        keep = labels.valid.any(1)
        return (torch.as_tensor(labels.rank_input[keep], dtype=torch.float32),
                torch.as_tensor(labels.target()[keep], dtype=torch.float32))

    x_tr, y_tr = tensors(train)
    x_va, y_va = tensors(val if len(val) else train)
    rng = np.random.default_rng(settings.seed)

    def batches(epoch: int):
        order = torch.as_tensor(rng.permutation(len(x_tr)))
        return ((x_tr[order[b:b + settings.batch_size]], y_tr[order[b:b + settings.batch_size]])
                for b in range(0, len(order), settings.batch_size))

    val_batches = [(x_va[b:b + 4096], y_va[b:b + 4096]) for b in range(0, len(x_va), 4096)]
    fitted = fit(net.score, lambda model, batch, training: listwise_loss(model(batch[0]), batch[1]), batches,
                 val_batches, FitSettings(epochs=settings.epochs, lr=settings.lr, weight_decay=settings.weight_decay,
                                          patience=settings.patience, lr_patience=max(1, settings.patience // 2),
                                          clip_norm=5.0, seed=settings.seed, threads=settings.threads,
                                          max_seconds=math.inf))
    with torch.no_grad():
        logits = net.score(torch.as_tensor(val.rank_input, dtype=torch.float32)).numpy()
    return {"history": fitted.history, "best_epoch": fitted.best_epoch, "seconds": fitted.seconds,
            "before": before, "after": ranking_metrics(logits, val)}
