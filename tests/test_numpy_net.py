"""The NumPy forward pass that plans (hrcplan_gnn.numpy_net) against the torch network that trains
(hrcplan_gnn.model), and its torch-free reading of the training checkpoint."""

from __future__ import annotations

import pickle
import zipfile

import numpy as np
import pytest
import torch

from hrcplan.errors import InputError
from hrcplan_gnn import numpy_net, training
from hrcplan_gnn.graph import NUM_FEATURES
from hrcplan_gnn.model import GNNConfig, GraphPlannerNet
from hrcplan_gnn.planner import shipped_dir


def random_batch(rng: np.random.Generator, b: int, n: int, dof: int):
    """Random padded graphs: features (B, N, 6), symmetric 0/1 adjacency, masks with 2 dof + some real nodes."""
    h = rng.normal(0.0, 1.0, (b, n, NUM_FEATURES)).astype(np.float32)
    a = np.triu(rng.random((b, n, n)) < 0.3, 1)
    a = (a | a.transpose(0, 2, 1)).astype(np.float32)
    real = rng.integers(2 * dof + 1, n + 1, b)
    mask = np.arange(n)[None] < real[:, None]
    q = rng.uniform(-3, 3, (b, dof)).astype(np.float32)
    goal = (q + rng.uniform(-1, 1, (b, dof))).astype(np.float32)
    return h, a, mask, q, goal


def torch_forward(net: GraphPlannerNet, h, a, mask, q, goal):
    t = torch.as_tensor
    with torch.no_grad():
        steps, logits = net(t(h), t(a), t(mask), t(q), t(goal))
    return steps.numpy(), logits.numpy()


@pytest.mark.parametrize("config", [GNNConfig(), GNNConfig(hidden=16, layers=3, hypotheses=4, max_step_rad=0.2)])
def test_numpy_forward_matches_torch_on_random_graphs(config, tmp_path):
    torch.manual_seed(0)
    net = GraphPlannerNet(config).eval()
    torch.nn.init.normal_(net.step.weight, std=0.3)  # it starts near zero: make the steps differ from straight
    torch.nn.init.normal_(net.step.bias, std=0.3)
    training.save(net, tmp_path, {"test": True})
    loaded, meta = numpy_net.load(tmp_path)
    assert meta == {"test": True} and loaded.config == config
    rng = np.random.default_rng(1)
    for dof in (6, 7):  # the layers fit any chain
        h, a, mask, q, goal = random_batch(rng, 5, 40, dof)
        steps, logits = torch_forward(net, h, a, mask, q, goal)
        a_norm = loaded.normalised_adjacency(a, mask)
        got_steps, got_logits = loaded.forward_normalised(h, a_norm, mask, q, goal)
        assert got_steps.shape == steps.shape == (5, config.hypotheses, dof)
        np.testing.assert_allclose(got_steps, steps, rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(got_logits, logits, rtol=1e-5, atol=1e-5)
        assert np.abs(steps).max() > 0.1 and np.abs(logits).max() > 0.1  # not a vacuous comparison


def test_shipped_weights_read_without_torch_plan_as_torchs():
    torch_net, _ = training.load(shipped_dir())
    net, _ = numpy_net.load(shipped_dir())
    state = torch_net.state_dict()
    assert set(net.w) == set(state)
    for name, tensor in state.items():
        np.testing.assert_array_equal(net.w[name], tensor.numpy())
    h, a, mask, q, goal = random_batch(np.random.default_rng(2), 4, 60, net.config.dof)
    steps, logits = torch_forward(torch_net, h, a, mask, q, goal)
    got_steps, got_logits = net.forward_normalised(h, net.normalised_adjacency(a, mask), mask, q, goal)
    np.testing.assert_allclose(got_steps, steps, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(got_logits, logits, rtol=1e-5, atol=1e-5)


def _checkpoint_with(tmp_path, blob) -> object:
    path = tmp_path / "model.pt"
    torch.save(blob, path)
    return path


def test_code_in_a_checkpoint_is_refused_not_run(tmp_path):
    class Evil:
        def __reduce__(self):
            return (print, ("ran",))

    path = tmp_path / "model.pt"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("archive/data.pkl", pickle.dumps({"config": {}, "state_dict": Evil()}))
    with pytest.raises(InputError, match="not a graph-planner checkpoint: builtins.print is not allowed"):
        numpy_net.load(path)


@pytest.mark.parametrize("change, problem", [
    (lambda s: s.pop("step.bias"), "missing step.bias"),
    (lambda s: s.update({"extra.weight": torch.zeros(2)}), "unexpected extra.weight"),
    (lambda s: s.update({"step.bias": torch.zeros(3)}), "step.bias has shape (3,)"),
    (lambda s: s["joint.0.bias"].fill_(float("nan")), "joint.0.bias holds NaN"),
])
def test_weights_that_do_not_fit_are_one_input_error(tmp_path, change, problem):
    net = GraphPlannerNet(GNNConfig(hidden=8, layers=2, hypotheses=2))
    state = {k: v.clone() for k, v in net.state_dict().items()}
    change(state)
    path = _checkpoint_with(tmp_path, {"schema": "x", "config": net.config_dict(), "state_dict": state, "meta": {}})
    with pytest.raises(InputError, match="not a graph-planner checkpoint") as info:
        numpy_net.load(path)
    assert problem in str(info.value)


def test_a_file_that_is_no_checkpoint_is_one_input_error(tmp_path):
    (tmp_path / "model.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="not a graph-planner checkpoint"):
        numpy_net.load(tmp_path)
    with pytest.raises(InputError, match="checkpoint not found"):
        numpy_net.load(tmp_path / "elsewhere")
