"""The GCN layer against a direct reference computation, and training on tiny data."""

from __future__ import annotations

import numpy as np
import torch

from hrcplan_gnn.model import GNNConfig, GraphConv, GraphPlannerNet, wta_loss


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
    assert out1[0].shape == (1, net.config.hypotheses, 6) and out1[1].shape == (1, net.config.hypotheses)
    torch.testing.assert_close(out1, out2)


def test_the_network_is_not_wired_to_six_joints():
    """Each joint's step is read from its own robot node: the same weights run a 3- and a 7-joint chain."""
    torch.manual_seed(0)
    net = GraphPlannerNet(GNNConfig(hidden=16))
    for dof in (3, 7):
        n = 2 * dof + 9
        h, a, mask = torch.randn(2, n, 6), torch.zeros(2, n, n), torch.ones(2, n, dtype=torch.bool)
        steps, logits = net(h, a, mask, torch.zeros(2, dof), torch.ones(2, dof))
        assert steps.shape == (2, net.config.hypotheses, dof) and logits.shape == (2, net.config.hypotheses)


def test_wta_loss_trains_the_best_hypothesis_and_scores_it():
    q, target = torch.zeros(1, 2), torch.tensor([[0.3, 0.0]])
    steps = torch.tensor([[[0.0, 0.3], [0.25, 0.0], [-0.3, 0.0]]], requires_grad=True)  # the 2nd is nearest
    logits = torch.zeros(1, 3, requires_grad=True)
    loss, best = wta_loss(steps, logits, q, target, relax=0.0)
    torch.testing.assert_close(best, torch.tensor([0.05 ** 2]))
    loss.backward()
    assert steps.grad[0, 1].abs().sum() > 0 and not steps.grad[0, [0, 2]].any()  # only the winner moves
    assert logits.grad[0, 1] < 0 < logits.grad[0, 0]  # its score goes up, the others' down


def test_packed_sparse_batch_equals_dense_padded_batch():
    """Training packs graphs of different sizes with a sparse adjacency; it must equal the dense path."""
    torch.manual_seed(0)
    net = GraphPlannerNet(GNNConfig(hidden=16)).double()
    torch.nn.init.normal_(net.step.weight)  # make the learned part large
    rng = np.random.default_rng(2)
    sizes = [13, 16]  # at least the 2 x 6 robot and goal nodes
    h = torch.zeros(2, 16, 6, dtype=torch.float64)
    a = torch.zeros(2, 16, 16, dtype=torch.float64)
    mask = torch.zeros(2, 16, dtype=torch.bool)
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
    first = torch.tensor([0, sizes[0]])
    torch.testing.assert_close(net.forward_packed(packed_h, a_norm, graph, first, q, goal), dense)
