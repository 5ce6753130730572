"""The graph convolutional planner network (paper Eq. 6, Sec. V "Networks").

Five graph convolutions H' = ReLU(D^-1/2 (A + I) D^-1/2 H Theta) over the workspace graph, a
global sum pooling over the real (masked) nodes and a dense output: the step from the current
configuration to the next one. Beyond the paper: the output head (two dense layers) also sees the
current configuration and the difference to the goal (``state_skip``), since the sum pooling
blurs which angle belongs to which joint; and it predicts a correction to the straight step toward
the goal (zero at initialisation), so the network learns the detours, not the straight line.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import torch
from torch import nn

from hrcplan_gnn.graph import NUM_FEATURES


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


@dataclass(frozen=True)
class GNNConfig:
    dof: int = 6
    hidden: int = 64
    layers: int = 5
    state_skip: bool = True
    max_step_rad: float = 0.3


class GraphPlannerNet(nn.Module):
    """Workspace graph -> step to the next configuration (rad): the straight step plus a learned
    correction. Shapes: (B, N, 6), (B, N, N), (B, N), current ``q`` (B, dof), ``goal`` (B, dof) -> (B, dof)."""

    def __init__(self, config: GNNConfig):
        super().__init__()
        self.config = config
        sizes = [NUM_FEATURES] + [config.hidden] * config.layers
        self.convs = nn.ModuleList(GraphConv(i, o) for i, o in zip(sizes, sizes[1:]))
        head_in = config.hidden + (2 * config.dof if config.state_skip else 0)
        self.head = nn.Sequential(nn.Linear(head_in, config.hidden), nn.ReLU(), nn.Linear(config.hidden, config.dof))
        nn.init.zeros_(self.head[-1].weight)  # start from the straight step, learn the detour
        nn.init.zeros_(self.head[-1].bias)

    def straight_step(self, q: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """The step toward the goal, at most ``max_step_rad`` in any joint, (B, dof)."""
        d = goal - q
        scale = (self.config.max_step_rad / d.abs().amax(-1, keepdim=True).clamp_min(1e-9)).clamp(max=1.0)
        return d * scale

    def _head(self, pooled: torch.Tensor, q: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        if self.config.state_skip:
            pooled = torch.cat([pooled, q, goal - q], dim=-1)
        return self.straight_step(q, goal) + self.head(pooled)

    def forward(self, h: torch.Tensor, a: torch.Tensor, mask: torch.Tensor, q: torch.Tensor,
                goal: torch.Tensor) -> torch.Tensor:
        """Dense, padded batch: ``h`` (B, N, 6), ``a`` (B, N, N), ``mask`` (B, N) -> (B, dof)."""
        return self.forward_normalised(h, GraphConv.normalised_adjacency(a, mask), mask, q, goal)

    def forward_normalised(self, h: torch.Tensor, a_norm: torch.Tensor, mask: torch.Tensor, q: torch.Tensor,
                           goal: torch.Tensor) -> torch.Tensor:
        """As :meth:`forward` with the normalised adjacency given (B, N, N): a planner reuses it every step."""
        for conv in self.convs:
            h = conv(h, a_norm)
        pooled = (h * mask[..., None].to(h.dtype)).sum(1)
        return self._head(pooled, q, goal)

    def forward_packed(self, h: torch.Tensor, a_norm: torch.Tensor, graph: torch.Tensor, q: torch.Tensor,
                       goal: torch.Tensor) -> torch.Tensor:
        """Packed batch (no padding, sparse adjacency; what training uses): ``h`` (T, 6) stacked nodes,
        ``a_norm`` sparse (T, T) block-diagonal normalised adjacency, ``graph`` (T,) the batch index of
        each node -> (B, dof)."""
        for conv in self.convs:
            h = conv(h, a_norm)
        pooled = torch.zeros(len(q), h.shape[1], dtype=h.dtype).index_add_(0, graph, h)
        return self._head(pooled, q, goal)

    def config_dict(self) -> dict:
        return asdict(self.config)
