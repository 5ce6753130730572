"""Set-coverage labels and loss: hypotheses that spread over the steps that work, not one step.

Winner-takes-all imitation of one expert step per state lets the network's hypotheses collapse
onto it (measured: 6 hypotheses within about 40 degrees, top-ranked step valid 92.2 % against the
straight step's 91.6 %). Here each training state gets a *set* of steps that work, and the
hypotheses are trained to cover that set:

* :func:`sample_candidates`: ``n`` candidate steps of the expert's step size, the expert step first,
  then random steps around it, around the straight step to the goal, and in random directions;
* :func:`label_states`: each candidate's ``valid`` (its state and straight motion from the current
  state free and inside the limits, the core's batched checker at the planner's resolution) and
  ``progress`` (:func:`progress`: how much it shortens the cost-to-go to the goal measured along
  the expert path, in expert steps: the expert step has 1); ``useful`` = valid and progress >=
  :data:`PROGRESS_MIN`;
* :func:`coverage_loss`: every useful candidate pulls its nearest hypothesis (the expert step
  weighted :data:`EXPERT_SHARE` of the state, the others sharing the rest), and every hypothesis is
  pulled to its nearest useful candidate (so none is left where nothing works); the score head
  learns, listwise, the outcome of the candidate nearest to each hypothesis (useful, and by how
  much progress), so the planner tries first the hypothesis most likely to be a valid step forward.

:func:`outcome_metrics` then measures the trained network with the core's checker, beside the
straight step: any-of-K valid / useful and top-1 valid / useful on held-out states.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import torch

from hrcplan.collision import CollisionChecker
from hrcplan_gnn.ranking import listwise_loss, motions_valid

PROGRESS_MIN = 0.3  # expert steps of cost-to-go a candidate must save to count as useful
WINDOW = 2  # a candidate rejoins the expert path within this many waypoints ahead
EXPERT_SHARE = 0.5  # the expert step's share of a state's coverage weight
REVERSE_WEIGHT = 0.5  # weight of "each hypothesis near some useful candidate"
SPREAD_WEIGHT = 0.5  # weight of the repulsion between hypotheses, exp(-d^2 / SPREAD_SCALE): keeps them apart
SPREAD_SCALE = 0.05  # rad^2
SCORE_WEIGHT = 0.1  # weight of the listwise score loss (the score head reads detached features)
PROGRESS_TAU = 0.25  # expert steps: how fast a candidate's score target falls with less progress
USEFUL_EPS = 0.05  # score target of a useful candidate with little progress, beside one with the expert's
LABEL_STATES = 512  # states per batched labelling pass


def cost_to_go(path: np.ndarray, i: np.ndarray, j: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Cost-to-go (rad, Euclidean in joint space) of configurations ``ends`` (B, M, dof) toward
    waypoint ``j`` of ``path`` (L, dof), for states at waypoints ``i`` (B,) (i < j): the shortest
    |end - p_m| + (length of the path from p_m to p_j) over waypoints m in (i, min(i + WINDOW, j)]."""
    seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
    tail = np.concatenate([np.cumsum(seg[::-1])[::-1], [0.0]])  # tail[m]: length from p_m to the end
    best = np.full(ends.shape[:2], np.inf)
    for w in range(1, WINDOW + 1):
        m = np.minimum(i + w, j)
        rest = tail[m] - tail[j]
        best = np.minimum(best, np.linalg.norm(ends - path[m][:, None], axis=-1) + rest[:, None])
    return best


def progress(samples, idx: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Progress (B, M) of configurations ``ends`` (B, M, dof) from the states ``idx`` (B,) of
    ``samples`` (:class:`hrcplan_gnn.training.Samples`): the cost-to-go saved (:func:`cost_to_go`)
    over the expert step's length; the expert's own next waypoint has 1."""
    out = np.empty(ends.shape[:2])
    for p in np.unique(samples.path[idx]):
        rows = np.flatnonzero(samples.path[idx] == p)
        path = samples.paths[p]
        i, j = samples.at[idx[rows]], samples.to[idx[rows]]
        seg = np.linalg.norm(np.diff(path, axis=0), axis=1)
        here = np.array([seg[a:b].sum() for a, b in zip(i, j)])  # the state's own cost-to-go
        out[rows] = (here[:, None] - cost_to_go(path, i, j, ends[rows])) / np.maximum(seg[i], 1e-9)[:, None]
    return out


def sample_candidates(q: np.ndarray, goal: np.ndarray, target: np.ndarray, n: int,
                      rng: np.random.Generator) -> np.ndarray:
    """``n`` candidate next configurations (B, n, dof) for states ``q`` heading to ``goal`` whose
    expert next waypoint is ``target`` (all (B, dof) rad): the expert's first, then (in equal parts)
    the expert step and the straight step each turned by Gaussian noise, and random directions;
    each step scaled to the expert step's largest joint move."""
    b, dof = q.shape
    expert = target - q
    size = np.abs(expert).max(1, keepdims=True)  # (B, 1)
    straight = (goal - q) / np.maximum(np.abs(goal - q).max(1, keepdims=True), 1e-12)
    base = expert / np.maximum(size, 1e-12)
    k = n - 1
    kinds = np.arange(k) % 3  # 0: around the expert, 1: around the straight step, 2: any direction
    centre = np.where((kinds == 0)[None, :, None], base[:, None], straight[:, None])
    noise = rng.normal(0.0, 0.6, (b, k, dof))
    d = np.where((kinds == 2)[None, :, None], rng.normal(0.0, 1.0, (b, k, dof)), centre + noise)
    d = d / np.maximum(np.abs(d).max(-1, keepdims=True), 1e-12) * size[:, None]
    return np.concatenate([target[:, None], q[:, None] + d], axis=1)


@dataclass
class CoverageLabels:
    """Per labelled state (S): the sample's index in its :class:`~hrcplan_gnn.training.Samples`
    ``index`` (S,); candidate next configurations ``cands`` (S, N, dof) rad, the expert's first;
    their ``valid`` and ``useful`` (S, N) bool and ``progress`` (S, N) in expert steps."""

    index: np.ndarray
    cands: np.ndarray
    valid: np.ndarray
    useful: np.ndarray
    progress: np.ndarray

    def __len__(self) -> int:
        return len(self.index)

    def rows(self, pick: np.ndarray) -> "CoverageLabels":
        return CoverageLabels(self.index[pick], self.cands[pick], self.valid[pick], self.useful[pick],
                              self.progress[pick])


CheckerOf = Callable[[int], CollisionChecker]  # scene index -> its checker


def check_steps(samples, idx: np.ndarray, ends: np.ndarray, checker_of: CheckerOf,
                resolution_rad: float) -> tuple[np.ndarray, np.ndarray]:
    """Validity and progress (B, M) of next configurations ``ends`` (B, M, dof) from the states
    ``idx`` (B,) of ``samples``, each motion checked by its scene's checker (``checker_of(scene)``,
    asked once per scene) in one batched call per scene."""
    valid = np.zeros(ends.shape[:2], dtype=bool)
    scenes = samples.scene[idx]
    for s in np.unique(scenes):
        rows = scenes == s
        valid[rows] = motions_valid(checker_of(int(s)), samples.q[idx[rows]], ends[rows], resolution_rad)
    return valid, progress(samples, idx, ends)


def label_states(samples, idx: np.ndarray, checker_of: CheckerOf, n: int, resolution_rad: float,
                 rng: np.random.Generator, on_batch=None) -> CoverageLabels:
    """The :class:`CoverageLabels` of the states ``idx`` of ``samples`` with ``n`` candidates each
    (:func:`sample_candidates`), checked at ``resolution_rad``. States are labelled scene by scene:
    ``checker_of(scene)`` is asked once per scene, so it may build each checker and let it go."""
    idx = idx[np.argsort(samples.scene[idx], kind="stable")]
    parts = []
    for s in np.unique(samples.scene[idx]):
        here = idx[samples.scene[idx] == s]
        checker = checker_of(int(s))
        for start in range(0, len(here), LABEL_STATES):
            b = here[start:start + LABEL_STATES]
            cands = sample_candidates(samples.q[b], samples.goal[b], samples.target[b], n, rng)
            valid, prog = check_steps(samples, b, cands, lambda _: checker, resolution_rad)
            valid[:, 0] = True  # the expert's waypoint: the oracle's validated path
            parts.append((b, cands, valid, prog))
            if on_batch is not None:
                on_batch(len(b))
    index, cands, valid, prog = (np.concatenate(x) for x in zip(*parts))
    return CoverageLabels(index, cands.astype(np.float32), valid, valid & (prog >= PROGRESS_MIN),
                          prog.astype(np.float32))


def coverage_loss(steps: torch.Tensor, logits: torch.Tensor, q: torch.Tensor, cands: torch.Tensor,
                  useful: torch.Tensor, prog: torch.Tensor) -> torch.Tensor:
    """The set-coverage loss of hypotheses ``steps`` (B, K, dof) and scores ``logits`` (B, K) from
    states ``q`` (B, dof) against candidates ``cands`` (B, N, dof) (the expert's first), their
    ``useful`` (B, N) bool and ``progress`` (B, N): coverage of the useful candidates (rad^2), the
    reverse pull, and the listwise score loss (see the module)."""
    ends = q[:, None] + steps  # (B, K, dof)
    d = ((cands[:, :, None] - ends[:, None]) ** 2).sum(-1)  # (B, N, K)
    use = useful.clone()
    use[:, 0] = True  # the expert's step is always to be covered
    others = use[:, 1:].sum(1, keepdim=True).clamp_min(1)
    w = torch.where(use[:, 1:], (1 - EXPERT_SHARE) / others, torch.zeros_like(prog[:, 1:]))
    w = torch.cat([1 - w.sum(1, keepdim=True), w], dim=1)  # the expert keeps the rest
    forward = (w * d.min(2).values).sum(1)
    reverse = torch.where(use[:, :, None], d, torch.full_like(d, float("inf"))).min(1).values.mean(1)
    nearest = d.detach().argmin(1)  # (B, K): each hypothesis's nearest candidate
    quality = torch.where(useful, USEFUL_EPS + torch.exp((prog.clamp(max=1.0) - 1.0) / PROGRESS_TAU),
                          torch.zeros_like(prog))
    target = torch.gather(quality, 1, nearest)
    total = target.sum(1, keepdim=True)
    has = total[:, 0] > 0
    score = listwise_loss(logits[has], target[has] / total[has]) if bool(has.any()) else logits.sum() * 0
    k = ends.shape[1]
    pair = ((ends[:, :, None] - ends[:, None]) ** 2).sum(-1)  # (B, K, K)
    spread = (torch.exp(-pair / SPREAD_SCALE).sum((1, 2)) - k) / max(k * (k - 1), 1)
    return (forward + REVERSE_WEIGHT * reverse + SPREAD_WEIGHT * spread).mean() + SCORE_WEIGHT * score


def outcome_metrics(samples, idx: np.ndarray, ends: np.ndarray, logits: np.ndarray, checker_of: CheckerOf,
                    resolution_rad: float, max_step: float) -> dict:
    """How the hypotheses ``ends`` (B, K, dof) (next configurations, already limited to the
    planner's step) with scores ``logits`` (B, K) do on the states ``idx`` of ``samples``, beside
    the straight step of at most ``max_step`` rad to the goal, by the core's checker: the share of
    states with any hypothesis valid / useful, with the first-ranked one valid / useful, and the
    straight step's; the mean angle (deg) between two hypotheses' steps."""
    from hrcplan_gnn.planner import limit_step

    q, goal = samples.q[idx], samples.goal[idx]
    straight = q + limit_step(goal - q, max_step)
    valid, prog = check_steps(samples, idx, np.concatenate([ends, straight[:, None]], axis=1), checker_of,
                              resolution_rad)
    useful = valid & (prog >= PROGRESS_MIN)
    top = logits.argmax(1)
    rows = np.arange(len(idx))
    d = ends - q[:, None]
    u = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-12)
    cos = np.einsum("bkd,bld->bkl", u, u)
    k = ends.shape[1]
    pairs = ~np.eye(k, dtype=bool)
    angle = np.degrees(np.arccos(np.clip(cos[:, pairs], -1, 1))).mean() if k > 1 else 0.0
    return {"states": int(len(idx)), "hypotheses": int(k), "any_valid": float(valid[:, :-1].any(1).mean()),
            "top1_valid": float(valid[rows, top].mean()), "straight_valid": float(valid[:, -1].mean()),
            "any_useful": float(useful[:, :-1].any(1).mean()), "top1_useful": float(useful[rows, top].mean()),
            "straight_useful": float(useful[:, -1].mean()), "mean_pair_angle_deg": float(angle)}
