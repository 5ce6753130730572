"""Imitation training of the graph planner (paper Eq. 7) on expert paths, winner-takes-all.

Every waypoint c_i of an expert path, and of the same path reversed (the planner grows branches
from both ends), gives samples: the graph with the robot at c_i, the target c_{i+1}, and as the
goal the path's end and also ``later_goals`` random later waypoints c_j (j > i + 1). At run time a
branch heads for the other branch's tip, which is rarely the path's end; a later point of an
(optimised) expert path is such a moving target, and the path from c_i to it is still the expert's.
The loss is :func:`hrcplan_gnn.model.wta_loss`, or (``coverage`` > 0) the set-coverage loss of
:mod:`hrcplan_gnn.coverage` over checked candidate steps. Validation holds out whole workspaces (by name),
so it measures how the planner does on workspaces it never saw; its metric is the error of the
hypothesis the network ranks first (what the planner tries first), beside the straight step's.
"""

from __future__ import annotations

import copy
import functools
import json
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from hrcplan_gnn.datasets import ExpertData, scene_from_record
from hrcplan_gnn.graph import graph_arm, scene_graph, state_features
from hrcplan.errors import InputError
from hrcplan.io import progress_bar
from hrcplan.learning import FitSettings, fit, load_checkpoint, save_checkpoint, write_model_card
from hrcplan.robot import Robot
from hrcplan_gnn import coverage
from hrcplan_gnn.model import GNNConfig, GraphPlannerNet, wta_loss
from hrcplan_gnn.ranking import scene_checker

CHECKPOINT = "model.pt"
CHECKPOINT_SCHEMA = "hrcplan.gnn/2"
DEFAULT_HYPOTHESES = 6  # steps a new network proposes per state
VAL_BATCH = 512


@dataclass(frozen=True)
class TrainSettings:
    epochs: int = 40
    batch_size: int = 128
    lr: float = 1e-3
    weight_decay: float = 1e-5
    patience: int = 8
    lr_patience: int = 8  # epochs without a gain before the learning rate halves (8: not before the stop)
    val_fraction: float = 0.1
    seed: int = 0
    hidden: int = 64
    hypotheses: int | None = None  # None: the init network's, else DEFAULT_HYPOTHESES
    later_goals: int = 1  # random later waypoints per waypoint used as goals, beside the path's end
    samples_per_epoch: int = 20000  # a fresh random subset each epoch (all samples if fewer)
    balance_files: bool = False  # each epoch's subset draws alike from every data file (e.g. DAgger rounds)
    time_budget_s: float | None = None  # stop after the epoch that passes this
    threads: int = 2  # torch CPU threads
    coverage: int = 0  # candidate steps per state for the set-coverage loss (hrcplan_gnn.coverage); 0: imitation (WTA)
    coverage_states: int = 40000  # training states labelled for the coverage loss (validation: a tenth)


def normalised_coo(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """D^-1/2 (A + I) D^-1/2 of one graph as COO: indices (2, nnz) and values (nnz,)."""
    at = a + np.eye(len(a), dtype=a.dtype)
    d = 1.0 / np.sqrt(at.sum(1))
    rows, cols = np.nonzero(at)
    return np.stack([rows, cols]), (d[rows] * at[rows, cols] * d[cols]).astype(np.float32)


@dataclass
class Samples:
    """Training samples over scenes: each scene's node features ``h_scene`` (S_k, 6) and normalised
    adjacency as COO (of the whole graph, robot and goal nodes first); per sample its scene index
    (S,), current q, goal and next q (S, dof) rad, and where it lies on which expert path: the
    path's index ``path`` (S,) into ``paths`` (each (L, dof), as walked), the state's waypoint ``at``
    and the goal's ``to`` (S,)."""

    robot: Robot
    h_scene: list[np.ndarray]
    coo: list[tuple[np.ndarray, np.ndarray]]
    scene: np.ndarray
    q: np.ndarray
    goal: np.ndarray
    target: np.ndarray
    paths: list[np.ndarray]
    path: np.ndarray
    at: np.ndarray
    to: np.ndarray

    def __len__(self) -> int:
        return len(self.scene)

    def subset(self, pick: np.ndarray) -> "Samples":
        """The samples ``pick`` (indices), sharing the scenes and paths."""
        return Samples(self.robot, self.h_scene, self.coo, self.scene[pick], self.q[pick], self.goal[pick],
                       self.target[pick], self.paths, self.path[pick], self.at[pick], self.to[pick])

    def batch(self, idx: np.ndarray) -> tuple[torch.Tensor, ...]:
        """A packed batch: stacked node features H (T, 6), the sparse block-diagonal normalised
        adjacency (T, T), each node's sample (T,), each sample's first node (B,), and q, goal,
        target (B, dof)."""
        hs, rows, cols, vals, graph, first = [], [], [], [], [], []
        offset = 0
        for b, i in enumerate(idx):
            s = self.scene[i]
            hs += [state_features(self.robot, self.q[i], self.goal[i]), self.h_scene[s]]
            (r, c), v = self.coo[s]
            rows.append(r + offset)
            cols.append(c + offset)
            vals.append(v)
            n = 2 * self.robot.dof + len(self.h_scene[s])
            graph.append(np.full(n, b))
            first.append(offset)
            offset += n
        a_norm = torch.sparse_coo_tensor(np.stack([np.concatenate(rows), np.concatenate(cols)]),
                                         np.concatenate(vals), (offset, offset),
                                         check_invariants=False).coalesce()
        t = lambda x: torch.as_tensor(np.asarray(x), dtype=torch.float32)  # noqa: E731
        return (t(np.vstack(hs)), a_norm, torch.as_tensor(np.concatenate(graph)), torch.as_tensor(first),
                t(self.q[idx]), t(self.goal[idx]), t(self.target[idx]))


def build_samples(data: ExpertData, robot: Robot, scene_ids: np.ndarray | None = None, later_goals: int = 1,
                  seed: int = 0) -> Samples:
    """Samples from every waypoint step of every path (both directions) in the chosen scenes: one
    aimed at the path's end and ``later_goals`` at random later waypoints."""
    rng = np.random.default_rng(seed)
    wanted = set(range(len(data.scenes))) if scene_ids is None else set(int(s) for s in scene_ids)
    h_scene, coo = [], []
    for k, doc in enumerate(data.scenes):
        if k not in wanted:
            h_scene.append(np.zeros((0, 6), np.float32))
            coo.append((np.zeros((2, 0), int), np.zeros(0, np.float32)))
            continue
        obstacles, arm = scene_from_record(doc)
        sg = scene_graph(robot.dof, obstacles, graph_arm(arm))
        h_scene.append(sg.h_scene)
        coo.append(normalised_coo(sg.a))
    scene, q, goal, target, walked, on, at, to = [], [], [], [], [], [], [], []
    for s, path in zip(data.path_scene, data.paths):
        if int(s) not in wanted or len(path) < 2:
            continue
        for p in (path, path[::-1]):
            n = len(p)
            walked.append(np.asarray(p, dtype=float))
            for i in range(n - 1):
                goals = [n - 1] + ([int(j) for j in rng.integers(i + 2, n - 1, later_goals)] if i + 2 < n - 1 else [])
                for j in goals:
                    scene.append(int(s))
                    q.append(p[i])
                    goal.append(p[j])
                    target.append(p[i + 1])
                    on.append(len(walked) - 1)
                    at.append(i)
                    to.append(j)
    dof = robot.dof
    arr = lambda x: np.asarray(x, dtype=float).reshape(-1, dof)  # noqa: E731
    ints = lambda x: np.asarray(x, dtype=int)  # noqa: E731
    return Samples(robot, h_scene, coo, ints(scene), arr(q), arr(goal), arr(target), walked, ints(on), ints(at),
                   ints(to))


def split_by_workspace(data: ExpertData, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Scene indices (train, validation), whole workspaces held out for validation."""
    names = sorted({s["workspace"] for s in data.scenes})
    rng = np.random.default_rng(seed)
    n_val = max(1, int(round(fraction * len(names)))) if len(names) > 1 and fraction > 0 else 0
    held = set(rng.permutation(names)[:n_val].tolist())
    ids = np.arange(len(data.scenes))
    is_val = np.array([s["workspace"] in held for s in data.scenes], bool)
    return ids[~is_val], ids[is_val]


def _forward(net: GraphPlannerNet, samples: Samples, idx: np.ndarray):
    return _forward_batch(net, samples.batch(idx))


def _forward_batch(net: GraphPlannerNet, batch: tuple):
    h, a_norm, graph, first, q, goal, target = batch
    steps, logits = net.forward_packed(h, a_norm, graph, first, q, goal)
    return steps, logits, q, target


def _loss(net: GraphPlannerNet, batch: tuple, training: bool) -> torch.Tensor:
    """The :func:`wta_loss` of a packed batch (the fit loop's ``loss_fn``)."""
    steps, logits, q, target = _forward_batch(net, batch)
    return wta_loss(steps, logits, q, target)[0]


@torch.no_grad()
def evaluate(net: GraphPlannerNet, samples: Samples, batch_size: int = 512) -> dict:
    """One-step errors (rad^2) over ``samples``: of the hypothesis ranked first (``top1``), of the best
    hypothesis (``best_of``), and the training loss (``loss``)."""
    if len(samples) == 0:
        return {"top1": float("nan"), "best_of": float("nan"), "loss": float("nan")}
    net.eval()
    top1 = best_of = loss = 0.0
    for start in range(0, len(samples), batch_size):
        idx = np.arange(start, min(start + batch_size, len(samples)))
        steps, logits, q, target = _forward(net, samples, idx)
        l, best = wta_loss(steps, logits, q, target)
        first = steps[torch.arange(len(idx)), logits.argmax(1)]
        top1 += float(((q + first - target) ** 2).sum(-1).sum())
        best_of += float(best.sum())
        loss += float(l) * len(idx)
    return {"top1": top1 / len(samples), "best_of": best_of / len(samples), "loss": loss / len(samples)}


def straight_line_loss(samples: Samples, max_step: float) -> float:
    """The error (rad^2) of the baseline that steps straight at the goal by at most ``max_step`` rad."""
    d = samples.goal - samples.q
    scale = np.minimum(1.0, max_step / np.maximum(np.abs(d).max(1, keepdims=True), 1e-12))
    return float((((samples.q + d * scale) - samples.target) ** 2).sum(-1).mean()) if len(samples) else float("nan")


@dataclass
class TrainResult:
    net: GraphPlannerNet
    history: list[dict]
    metrics: dict


def _coverage_batch(samples: Samples, labels: coverage.CoverageLabels, rows: np.ndarray) -> tuple:
    """A packed batch (:meth:`Samples.batch`) of labelled states ``rows`` with their candidates
    (B, N, dof), usefulness (B, N) and progress (B, N)."""
    t = lambda x: torch.as_tensor(np.asarray(x))  # noqa: E731
    return (*samples.batch(labels.index[rows]), t(labels.cands[rows]).float(), t(labels.useful[rows]),
            t(labels.progress[rows]).float())


def _coverage_loss(net: GraphPlannerNet, batch: tuple, training: bool) -> torch.Tensor:
    """The :func:`hrcplan_gnn.coverage.coverage_loss` of a :func:`_coverage_batch` (the fit loop's ``loss_fn``)."""
    steps, logits, q, _ = _forward_batch(net, batch[:7])
    return coverage.coverage_loss(steps, logits, q, *batch[7:])


def _labelled(samples: Samples, pick: np.ndarray, checker_of, settings: TrainSettings, resolution_rad: float,
              rng: np.random.Generator, label: str) -> coverage.CoverageLabels:
    """:func:`hrcplan_gnn.coverage.label_states` of ``pick`` with a progress bar."""
    with progress_bar(label) as progress:
        task = progress.add_task("", total=len(pick))
        return coverage.label_states(samples, pick, checker_of, settings.coverage, resolution_rad, rng,
                                     lambda n: progress.update(task, advance=n))


@torch.no_grad()
def outcomes(net: GraphPlannerNet, samples: Samples, idx: np.ndarray, checker_of, resolution_rad: float) -> dict:
    """:func:`hrcplan_gnn.coverage.outcome_metrics` of ``net``'s hypotheses (limited to its step, as
    the planner limits them) on the states ``idx`` of ``samples`` (``checker_of`` is asked once per
    scene, so it may build each checker and let it go)."""
    from hrcplan_gnn.planner import limit_step

    net.eval()
    ends, logits = [], []
    for b in range(0, len(idx), VAL_BATCH):
        steps, lg, q, _ = _forward(net, samples, idx[b:b + VAL_BATCH])
        ends.append(q.double().numpy()[:, None] + limit_step(steps.double().numpy(), net.config.max_step_rad))
        logits.append(lg.numpy())
    return coverage.outcome_metrics(samples, idx, np.concatenate(ends), np.concatenate(logits), checker_of,
                                    resolution_rad, net.config.max_step_rad)


def train(data: ExpertData, robot: Robot, settings: TrainSettings, step_rad: float,
          init: GraphPlannerNet | None = None, resolution_rad: float = 0.02) -> TrainResult:
    """Train (or fine-tune ``init``) with :func:`hrcplan.learning.fit`: Adam, early stopping on the
    held-out workspaces' loss, the best validation epoch's weights kept.

    With ``settings.coverage`` > 0 the loss is the set-coverage loss (:mod:`hrcplan_gnn.coverage`)
    on ``settings.coverage_states`` training states (and a tenth as many validation states), each
    with ``settings.coverage`` candidate steps checked at ``resolution_rad``; the metrics then
    include the checked outcomes of the hypotheses on the validation states (and of ``init``'s)."""
    torch.manual_seed(settings.seed)
    rng = np.random.default_rng(settings.seed)
    train_ids, val_ids = split_by_workspace(data, settings.val_fraction, settings.seed)
    tr = build_samples(data, robot, train_ids, settings.later_goals, settings.seed)
    va = build_samples(data, robot, val_ids, settings.later_goals, settings.seed + 1)
    if len(tr) == 0:
        raise InputError("the expert-path file holds no training samples")
    hypotheses = settings.hypotheses or (init.config.hypotheses if init is not None else DEFAULT_HYPOTHESES)
    net = init or GraphPlannerNet(GNNConfig(dof=robot.dof, hidden=settings.hidden, hypotheses=hypotheses,
                                            max_step_rad=step_rad))
    before = copy.deepcopy(net) if init is not None else None
    if net.config.hypotheses != hypotheses:  # asked for another number: new step and score heads
        net = net.with_hypotheses(hypotheses)
    held = va if len(va) else tr

    draw = None  # each training sample's chance to be drawn: uniform, or alike per data file
    if settings.balance_files and data.scene_file is not None:
        file_of = data.scene_file[tr.scene]
        draw = 1.0 / np.bincount(file_of)[file_of]
        draw /= draw.sum()

    if settings.coverage:
        n_tr, n_va = min(settings.coverage_states, len(tr)), min(max(1, settings.coverage_states // 10), len(held))
        pick_tr = rng.choice(len(tr), n_tr, replace=False, p=draw)
        pick_va = np.sort(rng.permutation(len(held))[:n_va])
        checker_of = functools.partial(scene_checker, robot, data.scenes)  # one at a time: each holds meshes
        lab_tr = _labelled(tr, pick_tr, checker_of, settings, resolution_rad, rng, "coverage labels (train)")
        lab_va = _labelled(held, pick_va, checker_of, settings, resolution_rad, rng, "coverage labels (val)")
        loss_fn = _coverage_loss

        def train_batches(epoch: int):
            order = rng.permutation(len(lab_tr))[:settings.samples_per_epoch]
            return (_coverage_batch(tr, lab_tr, order[b: b + settings.batch_size])
                    for b in range(0, len(order), settings.batch_size))

        val_batches = [_coverage_batch(held, lab_va, np.arange(b, min(b + VAL_BATCH, len(lab_va))))
                       for b in range(0, len(lab_va), VAL_BATCH)]
    else:
        loss_fn = _loss

        def train_batches(epoch: int):
            n = min(settings.samples_per_epoch, len(tr))
            order = rng.permutation(len(tr))[:n] if draw is None else rng.choice(len(tr), n, replace=False, p=draw)
            return (tr.batch(order[b: b + settings.batch_size]) for b in range(0, len(order), settings.batch_size))

        val_batches = [held.batch(np.arange(b, min(b + VAL_BATCH, len(held))))
                       for b in range(0, len(held), VAL_BATCH)]
    fit_settings = FitSettings(epochs=settings.epochs, lr=settings.lr, weight_decay=settings.weight_decay,
                               patience=settings.patience, lr_patience=settings.lr_patience, clip_norm=5.0,
                               seed=settings.seed, threads=settings.threads,
                               max_seconds=settings.time_budget_s if settings.time_budget_s is not None else math.inf)
    with progress_bar("train planner", "val {task.fields[val]:.4f}", elapsed=True, remaining=False) as progress:
        task = progress.add_task("", total=settings.epochs, val=float("nan"))

        def on_step(epoch: int, row: dict | None) -> None:
            if row is not None:
                progress.update(task, advance=1, val=row["val_loss"])

        fitted = fit(net, loss_fn, train_batches, val_batches, fit_settings, on_step)
    final = evaluate(net, held)
    metrics = {"train_samples": len(tr), "val_samples": len(va), "train_scenes": len(train_ids),
               "val_scenes": len(val_ids), "epochs_run": len(fitted.history), "best_epoch": fitted.best_epoch,
               "best_val_loss": fitted.best_val, "val_top1_error": final["top1"],
               "val_best_of_error": final["best_of"], "val_straight_line_loss": straight_line_loss(held, step_rad),
               "train_time_s": fitted.seconds}
    if settings.coverage:
        metrics["coverage"] = {"train_states": len(lab_tr), "val_states": len(lab_va),
                               "candidates": settings.coverage, "resolution_rad": resolution_rad,
                               "train_useful_per_state": float(lab_tr.useful.sum(1).mean())}
        metrics["outcomes"] = {"network": outcomes(net, held, lab_va.index, checker_of, resolution_rad)}
        if before is not None:
            metrics["outcomes"]["initial network"] = outcomes(before, held, lab_va.index, checker_of, resolution_rad)
    return TrainResult(net.eval(), fitted.history, metrics)


def save(net: GraphPlannerNet, folder: str | Path, meta: dict) -> Path:
    """Write ``folder``/model.pt (:func:`hrcplan.learning.save_checkpoint`: weights, config, meta) and,
    when ``meta`` has the training record, ``folder``/model_card.md; atomically."""
    path = save_checkpoint(Path(folder) / CHECKPOINT, CHECKPOINT_SCHEMA, net, asdict(net.config), meta)
    if "metrics" in meta and "command" in meta:
        write_model_card(Path(folder) / "model_card.md", card(net, meta))
    return path


SUMMARY = ("A five-layer GCN on the workspace graph (paper Eq. 6) with masked sum pooling and a per-joint "
           "head that proposes several corrections of the straight step to the goal (winner-takes-all) and "
           "ranks them; used by the `graph` planner plugin.")


def card(net: GraphPlannerNet, meta: dict) -> dict:
    """The :func:`hrcplan.learning.model_card` dict of a trained planner: how it was made and what it measured."""
    m = meta["metrics"]
    params = sum(p.numel() for p in net.parameters())
    data = [{"file": d["file"], "sha256": d["sha256"], "expert paths": d["paths"], "scenes": d["scenes"],
             **({"made by": f"`{d['command']}`"} if d.get("command") else {})} for d in meta["data"]]
    facts = [f"torch {torch.__version__}; {m['train_time_s']:.0f} s of training",
             f"network: {json.dumps(asdict(net.config))}, {params} parameters",
             f"training: {json.dumps(meta['settings'])}; {m['epochs_run']} epochs run, best epoch "
             f"{m.get('best_epoch', 'n/a')}",
             f"validation holds out whole workspaces: {m['train_scenes']} training scenes ({m['train_samples']} "
             f"samples), {m['val_scenes']} validation scenes ({m['val_samples']} samples)"]
    if meta.get("init"):
        i = meta["init"]
        facts.append(f"fine-tuned from `{i['init']}` (model.pt sha256 {i['sha256'][:16]}), made by `{i['made by']}`")
    table = {"title": "Metrics (one-step error, rad^2, on the validation workspaces: held out of training, they pick the epoch)",
             "columns": ["model", "validation error"],
             "rows": [["this network, the hypothesis it ranks first", m["val_top1_error"]],
                      [f"this network, the best of its {net.config.hypotheses} hypotheses", m["val_best_of_error"]],
                      ["straight step toward the goal (baseline)", m["val_straight_line_loss"]]]}
    out = {"title": "hrcplan graph planner", "summary": SUMMARY, "command": meta["command"], "seed": meta["seed"],
           "data": data, "facts": facts, "tables": [table]}
    if "outcomes" in m:
        _coverage_card(out, m)
    if "ranking" in meta:
        _ranking_card(out, meta["ranking"], net.config.hypotheses)
    return out


def _coverage_card(out: dict, m: dict) -> None:
    """Add the set-coverage training (:mod:`hrcplan_gnn.coverage`) and its checked outcomes to a card dict."""
    c = m["coverage"]
    out["summary"] = SUMMARY.replace("(winner-takes-all)", "(trained to cover the set of valid steps that make "
                                     "progress, set-coverage loss)")
    out["facts"].append(f"set-coverage labels: {c['train_states']} training and {c['val_states']} validation states, "
                        f"{c['candidates']} candidate steps each checked at {c['resolution_rad']} rad; "
                        f"{c['train_useful_per_state']:.1f} useful candidates per training state (valid, saving "
                        f">= {coverage.PROGRESS_MIN} expert steps of cost-to-go along the expert path)")
    rows = []
    for name, o in m["outcomes"].items():
        rows.append([f"{'this' if name == 'network' else 'the initial'} network ({o['hypotheses']} hypotheses)",
                     o["any_valid"],
                     o["top1_valid"], o["any_useful"], o["top1_useful"], o["mean_pair_angle_deg"]])
    o = m["outcomes"]["network"]
    rows.append(["straight step toward the goal (baseline)", "", o["straight_valid"], "", o["straight_useful"], ""])
    out["tables"].append({
        "title": f"Checked outcomes ({o['states']} validation states; their workspaces are held out of training and pick the epoch)",
        "columns": ["proposer", "any hypothesis valid", "first-ranked valid", "any hypothesis useful",
                    "first-ranked useful", "mean angle between hypotheses (deg)"],
        "rows": rows,
        "note": "Valid: the step's state and its straight motion from the current state are free and inside the "
                "limits (the core's checker). Useful: valid and saving at least "
                f"{coverage.PROGRESS_MIN} expert steps of cost-to-go along the expert path."})


def _ranking_card(out: dict, r: dict, hypotheses: int) -> None:
    """Add the outcome-ranking stage (:func:`hrcplan_gnn.pipeline.rank_planner`) to a card dict."""
    m = r["metrics"]
    out["command"] += "\n" + r["command"]
    out["facts"] += [f"ranking (second command): init {r['init']}, seed {r['seed']}, settings "
                     f"{json.dumps(r['settings'])}; {m['epochs_run']} epochs run, best epoch {m['best_epoch']}, "
                     f"{m['train_time_s']:.0f} s of fitting; {m['train_states']} training states of "
                     f"{m['train_scenes']} scenes, {m['val_states']} validation states of {m['val_scenes']} held-out "
                     f"scenes, checked at {m['resolution_rad']} rad"]
    seen = {d["sha256"] for d in out["data"]}
    out["data"] += [{"file": d["file"], "sha256": d["sha256"], "expert paths": d["paths"], "scenes": d["scenes"]}
                    for d in r["data"] if d["sha256"] not in seen]
    b, a = m["before"], m["after"]
    out["tables"].append({
        "title": "Ranking (validation states; their workspaces are held out of training and pick the epoch)",
        "columns": ["ranking", "first-ranked step valid", "its one-step error (rad^2)"],
        "rows": [["imitation scores (before)", b["top1_valid"], b["top1_error"]],
                 ["outcome-trained scores (these weights)", a["top1_valid"], a["top1_error"]],
                 ["straight step toward the goal (baseline)", a["straight_valid"], a["straight_error"]],
                 [f"any of the {hypotheses} hypotheses valid (a perfect ranking)", a["any_valid"], ""]],
        "note": "Valid: the step's state and its straight motion from the current state are free and inside "
                "the limits (the core's checker)."})


def load(folder: str | Path) -> tuple[GraphPlannerNet, dict]:
    """The network of a checkpoint folder (or its model.pt) and its meta; a bad file is an InputError."""
    path = Path(folder)
    path = path / CHECKPOINT if path.is_dir() else path
    if not path.is_file():
        raise InputError("graph-planner checkpoint not found", path)
    try:
        net, _, meta = load_checkpoint(path, CHECKPOINT_SCHEMA, lambda c: GraphPlannerNet(GNNConfig(**c)))
    except InputError as exc:
        raise InputError(f"not a graph-planner checkpoint: {exc.problem}", exc.file, exc.key) from None
    return net, meta
