"""Imitation training of the graph planner (paper Eq. 7) on expert paths.

Every waypoint c_i of an expert path, and of the same path reversed (the planner grows branches
from both ends), is a sample: the graph with the robot at c_i and the goal at the path's end, and
the target c_{i+1}. The loss is the squared error of the predicted next configuration, averaged
over samples. Validation holds out whole workspaces (by name), so it measures how the planner
does on workspaces it never saw.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from hrcplan_gnn.datasets import ExpertData, scene_from_record
from hrcplan_gnn.graph import NUM_FEATURES, SceneGraph, graph_arm, scene_graph, state_features
from hrcplan.io import atomic_save, atomic_write_text, console
from hrcplan.robot import Robot
from hrcplan_gnn.model import GNNConfig, GraphPlannerNet

CHECKPOINT = "model.pt"
CHECKPOINT_SCHEMA = "hrcplan.gnn/1"


@dataclass(frozen=True)
class TrainSettings:
    epochs: int = 60
    batch_size: int = 128
    lr: float = 1e-3
    weight_decay: float = 1e-5
    patience: int = 10
    val_fraction: float = 0.15
    seed: int = 0
    hidden: int = 64
    samples_per_epoch: int = 20000  # a fresh random subset each epoch (all samples if fewer)


def normalised_coo(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """D^-1/2 (A + I) D^-1/2 of one graph as COO: indices (2, nnz) and values (nnz,)."""
    at = a + np.eye(len(a), dtype=a.dtype)
    d = 1.0 / np.sqrt(at.sum(1))
    rows, cols = np.nonzero(at)
    return np.stack([rows, cols]), (d[rows] * at[rows, cols] * d[cols]).astype(np.float32)


@dataclass
class Samples:
    """Training samples over ``scenes``: scene index (S,), current q, goal, next q (S, dof), and the
    robot/goal node features (S, 2 dof, 6)."""

    scenes: list[SceneGraph]
    scene: np.ndarray
    q: np.ndarray
    goal: np.ndarray
    target: np.ndarray
    state_h: np.ndarray

    def __post_init__(self) -> None:
        self._coo = [normalised_coo(sg.a) for sg in self.scenes]

    def __len__(self) -> int:
        return len(self.scene)

    def batch(self, idx: np.ndarray) -> tuple[torch.Tensor, ...]:
        """A packed batch: stacked node features H (T, 6), the sparse block-diagonal normalised
        adjacency (T, T), each node's sample (T,), and q, goal, target (B, dof)."""
        hs, rows, cols, vals, graph = [], [], [], [], []
        offset = 0
        for b, i in enumerate(idx):
            s = self.scene[i]
            hs += [self.state_h[i], self.scenes[s].h_scene]
            (r, c), v = self._coo[s]
            rows.append(r + offset)
            cols.append(c + offset)
            vals.append(v)
            n = len(self.scenes[s].a)
            graph.append(np.full(n, b))
            offset += n
        a_norm = torch.sparse_coo_tensor(np.stack([np.concatenate(rows), np.concatenate(cols)]),
                                         np.concatenate(vals), (offset, offset),
                                         check_invariants=False).coalesce()
        t = lambda x: torch.as_tensor(x, dtype=torch.float32)  # noqa: E731
        return (t(np.vstack(hs)), a_norm, torch.as_tensor(np.concatenate(graph)), t(self.q[idx]),
                t(self.goal[idx]), t(self.target[idx]))


def build_samples(data: ExpertData, robot: Robot, scene_ids: np.ndarray | None = None) -> Samples:
    """One sample per waypoint step of every path (both directions) in the chosen scenes."""
    graphs = []
    for doc in data.scenes:
        obstacles, arm = scene_from_record(doc)
        graphs.append(scene_graph(robot.dof, obstacles, graph_arm(arm)))
    wanted = set(range(len(data.scenes))) if scene_ids is None else set(int(s) for s in scene_ids)
    rows = {"scene": [], "q": [], "goal": [], "target": []}
    for s, path in zip(data.path_scene, data.paths):
        if int(s) not in wanted or len(path) < 2:
            continue
        for p in (path, path[::-1]):
            for i in range(len(p) - 1):
                rows["scene"].append(int(s))
                rows["q"].append(p[i])
                rows["goal"].append(p[-1])
                rows["target"].append(p[i + 1])
    arr = {k: np.asarray(v) for k, v in rows.items()}
    state_h = np.stack([state_features(robot, q, g) for q, g in zip(arr["q"], arr["goal"])]) \
        if len(arr["q"]) else np.zeros((0, 2 * robot.dof, NUM_FEATURES), np.float32)
    return Samples(graphs, arr["scene"].astype(int), arr["q"], arr["goal"], arr["target"], state_h)


def split_by_workspace(data: ExpertData, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Scene indices (train, validation), whole workspaces held out for validation."""
    names = sorted({s["workspace"] for s in data.scenes})
    rng = np.random.default_rng(seed)
    n_val = max(1, int(round(fraction * len(names)))) if len(names) > 1 else 0
    held = set(rng.permutation(names)[:n_val].tolist())
    ids = np.arange(len(data.scenes))
    is_val = np.array([s["workspace"] in held for s in data.scenes], bool)
    return ids[~is_val], ids[is_val]


def _loss(net: GraphPlannerNet, samples: Samples, idx: np.ndarray) -> torch.Tensor:
    h, a_norm, graph, q, goal, target = samples.batch(idx)
    step = net.forward_packed(h, a_norm, graph, q, goal)
    return ((q + step - target) ** 2).sum(-1).mean()


@torch.no_grad()
def evaluate(net: GraphPlannerNet, samples: Samples, batch_size: int = 512) -> float:
    """Mean one-step loss (rad^2) over ``samples``."""
    if len(samples) == 0:
        return float("nan")
    net.eval()
    total = 0.0
    for start in range(0, len(samples), batch_size):
        idx = np.arange(start, min(start + batch_size, len(samples)))
        total += float(_loss(net, samples, idx)) * len(idx)
    return total / len(samples)


def straight_line_loss(samples: Samples, max_step: float) -> float:
    """The loss of the baseline that steps straight at the goal by at most ``max_step`` rad."""
    d = samples.goal - samples.q
    scale = np.minimum(1.0, max_step / np.maximum(np.abs(d).max(1, keepdims=True), 1e-12))
    return float((((samples.q + d * scale) - samples.target) ** 2).sum(-1).mean()) if len(samples) else float("nan")


@dataclass
class TrainResult:
    net: GraphPlannerNet
    history: list[dict]
    metrics: dict


def train(data: ExpertData, robot: Robot, settings: TrainSettings, step_rad: float,
          init: GraphPlannerNet | None = None) -> TrainResult:
    """Train (or fine-tune ``init``) with Adam and early stopping on the held-out workspaces."""
    torch.manual_seed(settings.seed)
    rng = np.random.default_rng(settings.seed)
    train_ids, val_ids = split_by_workspace(data, settings.val_fraction, settings.seed)
    tr, va = build_samples(data, robot, train_ids), build_samples(data, robot, val_ids)
    if len(tr) == 0:
        from hrcplan.errors import InputError

        raise InputError("the expert-path file holds no training samples")
    net = init or GraphPlannerNet(GNNConfig(dof=robot.dof, hidden=settings.hidden, max_step_rad=step_rad))
    opt = torch.optim.Adam(net.parameters(), lr=settings.lr, weight_decay=settings.weight_decay)
    best, best_state, bad, history = float("inf"), None, 0, []
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    columns = [TextColumn("train planner"), BarColumn(), MofNCompleteColumn(),
               TextColumn("val {task.fields[val]:.4f}"), TimeElapsedColumn()]
    start = time.perf_counter()
    with Progress(*columns, console=console) as progress:
        task = progress.add_task("", total=settings.epochs, val=float("nan"))
        for epoch in range(settings.epochs):
            net.train()
            order = rng.permutation(len(tr))[: settings.samples_per_epoch]
            total = 0.0
            for b in range(0, len(order), settings.batch_size):
                idx = order[b: b + settings.batch_size]
                loss = _loss(net, tr, idx)
                opt.zero_grad()
                loss.backward()
                torch.nn.utils.clip_grad_norm_(net.parameters(), 5.0)
                opt.step()
                total += float(loss.detach()) * len(idx)
            val = evaluate(net, va) if len(va) else evaluate(net, tr)
            history.append({"epoch": epoch + 1, "train_loss": total / len(order), "val_loss": val})
            progress.update(task, advance=1, val=val)
            if val < best - 1e-6:
                best, bad = val, 0
                best_state = {k: v.detach().clone() for k, v in net.state_dict().items()}
            else:
                bad += 1
                if bad >= settings.patience:
                    break
    net.load_state_dict(best_state)
    metrics = {"train_samples": len(tr), "val_samples": len(va), "train_scenes": len(train_ids),
               "val_scenes": len(val_ids), "epochs_run": len(history), "best_val_loss": best,
               "val_straight_line_loss": straight_line_loss(va if len(va) else tr, step_rad),
               "train_time_s": time.perf_counter() - start}
    return TrainResult(net.eval(), history, metrics)


def save(net: GraphPlannerNet, folder: str | Path, meta: dict) -> Path:
    """Write ``folder``/model.pt (weights, config, meta) and, when ``meta`` has the training record,
    ``folder``/model_card.md; atomically."""
    path = Path(folder) / CHECKPOINT
    blob = {"schema": CHECKPOINT_SCHEMA, "config": asdict(net.config), "state_dict": net.state_dict(), "meta": meta}
    atomic_save(path, lambda tmp: torch.save(blob, tmp))
    if "metrics" in meta and "command" in meta:
        atomic_write_text(Path(folder) / "model_card.md", model_card(net, meta))
    return path


def model_card(net: GraphPlannerNet, meta: dict) -> str:
    """The model card (Markdown) of a trained planner: how it was made and what it measured."""
    m = meta["metrics"]
    params = sum(p.numel() for p in net.parameters())
    data = "\n".join(f"- `{d['file']}`: {d['paths']} expert paths in {d['scenes']} scenes, sha256 {d['sha256'][:12]}"
                     + (f"; made by `{d['command']}`" if d.get("command") else "") for d in meta["data"])
    return f"""# hrcplan graph planner

A five-layer GCN on the workspace graph (paper Eq. 6) with masked sum pooling and a dense head
that corrects the straight step to the goal; used by the `graph` planner plugin.

## Made by

```
{meta['command']}
```

- seed: {meta['seed']}; torch {torch.__version__}; {m['train_time_s']:.0f} s
- network: {json.dumps(asdict(net.config))}, {params} parameters
- training: {json.dumps(meta['settings'])}; {m['epochs_run']} epochs run

## Data

{data}

Validation holds out whole workspaces: {m['train_scenes']} training scenes ({m['train_samples']} samples),
{m['val_scenes']} validation scenes ({m['val_samples']} samples).

## Metrics (one-step imitation loss, rad^2, on the held-out workspaces)

| model | validation loss |
|---|---|
| this network | {m['best_val_loss']:.4f} |
| straight step toward the goal (baseline) | {m['val_straight_line_loss']:.4f} |
"""


def load(folder: str | Path) -> tuple[GraphPlannerNet, dict]:
    from hrcplan.errors import InputError

    path = Path(folder)
    path = path / CHECKPOINT if path.is_dir() else path
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
        net = GraphPlannerNet(GNNConfig(**blob["config"]))
        net.load_state_dict(blob["state_dict"])
    except FileNotFoundError:
        raise InputError("graph-planner checkpoint not found", path) from None
    except Exception as exc:  # torch raises many types for a bad file
        raise InputError(f"not a graph-planner checkpoint: {exc}".splitlines()[0], path) from None
    return net.eval(), blob.get("meta", {})
