"""The graph convolutional planner network (paper Eq. 6, Sec. V "Networks"), with a head that
chooses a side.

Five graph convolutions H' = ReLU(D^-1/2 (A + I) D^-1/2 H Theta) over the workspace graph and a
global sum pooling over the real (masked) nodes, as in the paper. Beyond the paper, the output:

* it is read per joint: joint i's step comes from its robot node's and goal node's embeddings,
  the pooled graph, and the joint's angle, its difference to the goal and its straight step, so
  the network is not wired to six joints (the same weights run any chain);
* it proposes ``hypotheses`` steps, each a correction of the straight step toward the goal
  (winner-takes-all training, :func:`wta_loss`, or the set-coverage loss of
  :mod:`hrcplan_gnn.coverage`, which spreads them over the checked steps that work): one hypothesis
  can pass an obstacle on the left while another passes it on the right, instead of one averaged
  step that goes neither way;
* a score per hypothesis (logits) says which one the expert would take: the planner tries the
  hypotheses in that order. The score head reads the features without moving them (detached), so
  learning to rank does not disturb learning the steps.
"""

from __future__ import annotations

from dataclasses import asdict

import torch
from torch import nn

from hrcplan_gnn.graph import NUM_FEATURES
from hrcplan_gnn.numpy_net import GNNConfig  # torch-free, so that planning needs no torch


class GraphConv(nn.Module):
    """One graph convolution with symmetric normalisation (Kipf and Welling; paper Eq. 6):
    H' = ReLU(A_norm H Theta), A_norm = D^-1/2 (A + I) D^-1/2 from :meth:`normalised_adjacency`.

    Shapes: dense ``h`` (B, N, F_in) with ``a_norm`` (B, N, N), or packed ``h`` (T, F_in) (the
    nodes of a batch of graphs stacked) with a sparse block-diagonal ``a_norm`` (T, T).
    """

    def __init__(self, in_features: int, out_features: int, activation: bool = True):
        super().__init__()
        self.theta = nn.Linear(in_features, out_features, bias=False)
        self.activation = activation

    @staticmethod
    def normalised_adjacency(a: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        """D^-1/2 (A + I) D^-1/2 on the real nodes: ``a`` (B, N, N) 0/1 symmetric without self loops,
        ``mask`` (B, N) True for real nodes -> (B, N, N), zero rows and columns for padded nodes."""
        m = mask.to(a.dtype)
        a_tilde = (a + torch.diag_embed(m)) * m[:, :, None] * m[:, None, :]
        deg = a_tilde.sum(-1)
        d = torch.where(deg > 0, deg.clamp_min(1e-12).rsqrt(), torch.zeros_like(deg))
        return d[:, :, None] * a_tilde * d[:, None, :]

    def forward(self, h: torch.Tensor, a_norm: torch.Tensor) -> torch.Tensor:
        out = a_norm @ self.theta(h)
        return torch.relu(out) if self.activation else out


class GraphPlannerNet(nn.Module):
    """Workspace graph -> ``hypotheses`` steps to the next configuration (rad) and their scores.

    The robot's joint nodes are the graph's first ``dof`` nodes and its goal nodes the next ``dof``
    (:func:`hrcplan_gnn.graph.scene_graph`); ``dof`` is read from ``q``.
    """

    def __init__(self, config: GNNConfig):
        super().__init__()
        self.config = config
        c = config.hidden
        sizes = [NUM_FEATURES] + [c] * config.layers
        self.convs = nn.ModuleList(GraphConv(i, o) for i, o in zip(sizes, sizes[1:]))
        self.joint = nn.Sequential(nn.Linear(3 * c + 3, c), nn.ReLU(), nn.Linear(c, c), nn.ReLU())
        self.step = nn.Linear(c, config.hypotheses)
        self.score = nn.Sequential(nn.Linear(2 * c, c), nn.ReLU(), nn.Linear(c, config.hypotheses))
        nn.init.normal_(self.step.weight, std=1e-2)  # near the straight step, but the hypotheses differ
        nn.init.zeros_(self.step.bias)

    def straight_step(self, q: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """The step toward the goal, at most ``max_step_rad`` in any joint, (B, dof)."""
        d = goal - q
        scale = (self.config.max_step_rad / d.abs().amax(-1, keepdim=True).clamp_min(1e-9)).clamp(max=1.0)
        return d * scale

    def _head(self, robot: torch.Tensor, goal_nodes: torch.Tensor, pooled: torch.Tensor, q: torch.Tensor,
              goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Per-joint readout: node embeddings ``robot``, ``goal_nodes`` (B, dof, C), ``pooled`` (B, C)
        -> steps (B, H, dof) and the score head's input (B, 2C), detached."""
        straight = self.straight_step(q, goal)
        dof = q.shape[1]
        x = torch.cat([robot, goal_nodes, pooled[:, None].expand(-1, dof, -1),
                       torch.stack([q, goal - q, straight], dim=-1)], dim=-1)
        z = self.joint(x)  # (B, dof, C)
        steps = straight[:, None, :] + self.step(z).transpose(1, 2)  # (B, H, dof)
        return steps, torch.cat([pooled, z.mean(1)], dim=-1).detach()  # detached: ranking must not bend the steps

    def forward(self, h: torch.Tensor, a: torch.Tensor, mask: torch.Tensor, q: torch.Tensor,
                goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Dense, padded batch: ``h`` (B, N, 6), ``a`` (B, N, N), ``mask`` (B, N), ``q``, ``goal``
        (B, dof) -> steps (B, H, dof) rad and logits (B, H)."""
        return self.forward_normalised(h, GraphConv.normalised_adjacency(a, mask), mask, q, goal)

    def forward_normalised(self, h: torch.Tensor, a_norm: torch.Tensor, mask: torch.Tensor, q: torch.Tensor,
                           goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """As :meth:`forward` with the normalised adjacency given (B, N, N): a planner reuses it every step."""
        for conv in self.convs:
            h = conv(h, a_norm)
        pooled = (h * mask[..., None].to(h.dtype)).sum(1)
        dof = q.shape[1]
        steps, rank_input = self._head(h[:, :dof], h[:, dof:2 * dof], pooled, q, goal)
        return steps, self.score(rank_input)

    def forward_packed(self, h: torch.Tensor, a_norm: torch.Tensor, graph: torch.Tensor, first: torch.Tensor,
                       q: torch.Tensor, goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Packed batch (no padding, sparse adjacency; what training uses): ``h`` (T, 6) stacked nodes,
        ``a_norm`` sparse (T, T) block-diagonal normalised adjacency, ``graph`` (T,) the batch index of
        each node, ``first`` (B,) the index of each graph's first node -> steps (B, H, dof), logits (B, H)."""
        steps, rank_input = self.encode_packed(h, a_norm, graph, first, q, goal)
        return steps, self.score(rank_input)

    def encode_packed(self, h: torch.Tensor, a_norm: torch.Tensor, graph: torch.Tensor, first: torch.Tensor,
                      q: torch.Tensor, goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """As :meth:`forward_packed`, but the steps (B, H, dof) and the score head's input (B, 2C)
        (detached): the ranking can be trained on the latter alone (:mod:`hrcplan_gnn.ranking`)."""
        for conv in self.convs:
            h = conv(h, a_norm)
        pooled = torch.zeros(len(q), h.shape[1], dtype=h.dtype).index_add_(0, graph, h)
        dof = q.shape[1]
        idx = first[:, None] + torch.arange(dof)
        return self._head(h[idx], h[idx + dof], pooled, q, goal)

    def with_hypotheses(self, hypotheses: int) -> "GraphPlannerNet":
        """A copy proposing ``hypotheses`` steps: the graph layers and the joint readout kept, the
        step head and the score head's last layer new (fine-tuning to another number of hypotheses)."""
        from dataclasses import replace

        out = GraphPlannerNet(replace(self.config, hypotheses=hypotheses))
        kept = {k: v for k, v in self.state_dict().items() if not k.startswith(("step.", "score.2."))}
        out.load_state_dict(kept, strict=False)
        return out

    def config_dict(self) -> dict:
        return asdict(self.config)


def wta_loss(steps: torch.Tensor, logits: torch.Tensor, q: torch.Tensor, target: torch.Tensor,
             relax: float = 0.05, score_weight: float = 0.1) -> tuple[torch.Tensor, torch.Tensor]:
    """Winner-takes-all imitation loss: the squared error (rad^2) of the best hypothesis, plus
    ``relax`` times the mean over all (so none is left untrained), plus ``score_weight`` times the
    cross-entropy of the scores against the winner. ``steps`` (B, H, dof), ``logits`` (B, H),
    ``q``, ``target`` (B, dof). Returns (loss, per-sample error of the best hypothesis (B,))."""
    err = ((q[:, None] + steps - target[:, None]) ** 2).sum(-1)  # (B, H)
    best, winner = err.min(1)
    loss = (1 - relax) * best.mean() + relax * err.mean() + score_weight * nn.functional.cross_entropy(logits, winner)
    return loss, best
