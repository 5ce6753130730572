"""The GCN layer against a direct reference computation, and training on tiny data."""

from __future__ import annotations

import numpy as np
import torch

from hrcplan_gnn.model import GNNConfig, GraphConv, GraphPlannerNet


def _reference(h: np.ndarray, a: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """ReLU(D^-1/2 (A + I) D^-1/2 H Theta) with explicit loops over nodes."""
    n = len(a)
    at = a + np.eye(n)
    deg = at.sum(1)
    norm = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            norm[i, j] = at[i, j] / np.sqrt(deg[i] * deg[j])
    return np.maximum(norm @ h @ theta, 0.0)


def test_graph_conv_matches_reference():
    rng = np.random.default_rng(0)
    n, f_in, f_out = 7, 6, 5
    a = (rng.random((n, n)) < 0.4).astype(float)
    a = np.triu(a, 1)
    a = a + a.T
    h = rng.normal(size=(n, f_in))
    conv = GraphConv(f_in, f_out).double()
    theta = conv.theta.weight.detach().numpy().T
    a_norm = GraphConv.normalised_adjacency(torch.tensor(a)[None], torch.ones(1, n, dtype=torch.bool))
    out = conv(torch.tensor(h)[None], a_norm)[0]
    np.testing.assert_allclose(out.detach().numpy(), _reference(h, a, theta), atol=1e-12)


def test_padding_does_not_change_real_nodes():
    rng = np.random.default_rng(1)
    n = 5
    a = np.triu((rng.random((n, n)) < 0.5).astype(float), 1)
    a = a + a.T
    h = rng.normal(size=(n, 6))
    conv = GraphConv(6, 4).double()
    norm = GraphConv.normalised_adjacency
    alone = conv(torch.tensor(h)[None], norm(torch.tensor(a)[None], torch.ones(1, n, dtype=torch.bool)))[0]
    hp, ap = np.zeros((n + 3, 6)), np.zeros((n + 3, n + 3))
    hp[:n], ap[:n, :n] = h, a
    hp[n:] = 9.0  # garbage in padded rows must not leak
    mask = torch.tensor([True] * n + [False] * 3)[None]
    padded = conv(torch.tensor(hp)[None], norm(torch.tensor(ap)[None], mask))[0]
    np.testing.assert_allclose(padded[:n].detach().numpy(), alone.detach().numpy(), atol=1e-12)
    assert not padded[n:].any()


def test_network_pools_only_real_nodes():
    torch.manual_seed(0)
    net = GraphPlannerNet(GNNConfig(hidden=16)).double()
    h = torch.randn(1, 20, 6, dtype=torch.float64)
    a = torch.zeros(1, 20, 20, dtype=torch.float64)
    q = torch.zeros(1, 6, dtype=torch.float64)
    mask = torch.tensor([[True] * 15 + [False] * 5])
    out1 = net(h, a, mask, q, q)
    h2 = h.clone()
    h2[:, 15:] = 100.0
    out2 = net(h2, a, mask, q, q)
    assert out1.shape == (1, 6)
    torch.testing.assert_close(out1, out2)


def test_packed_sparse_batch_equals_dense_padded_batch():
    """Training packs graphs of different sizes with a sparse adjacency; it must equal the dense path."""
    torch.manual_seed(0)
    net = GraphPlannerNet(GNNConfig(hidden=16)).double()
    torch.nn.init.normal_(net.head[-1].weight)  # make the learned part non-zero
    rng = np.random.default_rng(2)
    sizes = [6, 9]
    h = torch.zeros(2, 9, 6, dtype=torch.float64)
    a = torch.zeros(2, 9, 9, dtype=torch.float64)
    mask = torch.zeros(2, 9, dtype=torch.bool)
    blocks = []
    for b, n in enumerate(sizes):
        adj = np.triu((rng.random((n, n)) < 0.4).astype(float), 1)
        adj = adj + adj.T
        h[b, :n] = torch.tensor(rng.normal(size=(n, 6)))
        a[b, :n, :n] = torch.tensor(adj)
        mask[b, :n] = True
        blocks.append(GraphConv.normalised_adjacency(torch.tensor(adj)[None], torch.ones(1, n, dtype=torch.bool))[0])
    q, goal = torch.randn(2, 6, dtype=torch.float64), torch.randn(2, 6, dtype=torch.float64)
    dense = net(h, a, mask, q, goal)
    packed_h = torch.cat([h[b, :n] for b, n in enumerate(sizes)])
    a_norm = torch.block_diag(*blocks).to_sparse()
    graph = torch.tensor([0] * sizes[0] + [1] * sizes[1])
    torch.testing.assert_close(net.forward_packed(packed_h, a_norm, graph, q, goal), dense)
