"""The NumPy forward pass that plans (hrcplan_gnn.numpy_net) against the torch network that trains
(hrcplan_gnn.model), and its torch-free reading of the training checkpoint."""

from __future__ import annotations

import collections
import io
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


class _Storage:
    """A storage entry ``data/KEY`` of NUMEL floats, as a crafted pickle names it."""

    def __init__(self, key: str, numel: int):
        self.key, self.numel = key, numel


class _Tensor:
    """Unpickles as ``torch._utils._rebuild_tensor_v2(storage, offset, size, stride, ...)``, any values."""

    def __init__(self, storage: _Storage, offset: int, size: tuple, stride: tuple):
        self.args = (storage, offset, size, stride, False, collections.OrderedDict())

    def __reduce__(self):
        return torch._utils._rebuild_tensor_v2, self.args


class _CraftingPickler(pickle.Pickler):
    def persistent_id(self, obj):
        return ("storage", torch.FloatStorage, obj.key, "cpu", obj.numel) if isinstance(obj, _Storage) else None


def _crafted_checkpoint(tmp_path, blob, entries: dict[str, bytes]):
    """A torch-style zip archive of ``blob`` and raw storage ``entries``, with tensor fields torch would never write."""
    pkl = io.BytesIO()
    _CraftingPickler(pkl, protocol=2).dump(blob)
    path = tmp_path / "model.pt"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("archive/data.pkl", pkl.getvalue())
        for key, raw in entries.items():
            z.writestr(f"archive/data/{key}", raw)
    return path


def test_a_crafted_tensor_inside_its_storage_reads_as_torch_does(tmp_path):
    values = np.arange(12, dtype=np.float32)
    cases = [(1, (3, 2), (1, 4)), (11, (), ()), (2, (2, 0, 5), (1, 99, 1)), (3, (3, 3), (3, 0))]
    blob = {f"t{i}": _Tensor(_Storage("0", 12), *case) for i, case in enumerate(cases)}
    got = numpy_net.read_checkpoint(_crafted_checkpoint(tmp_path, blob, {"0": values.tobytes()}))
    for i, (offset, size, stride) in enumerate(cases):
        expected = torch.as_strided(torch.from_numpy(values), size, stride, offset).numpy()
        assert got[f"t{i}"].shape == size
        np.testing.assert_array_equal(got[f"t{i}"], expected)


@pytest.mark.parametrize("offset, size, stride, problem", [
    (-1, (4,), (1,), "malformed"),  # storage[-1:] holds one element: the view would read 3 past the buffer
    (4, (), (), "reaches past its storage"),  # a scalar one element past the end
    (0, (2, 2), (1, -1), "malformed"),
    (0, (-1, 2), (1, 1), "malformed"),
    (0, (2,), (1, 1), "mismatched"),  # size and stride of different lengths
    (1, (2, 2), (2, 1), "reaches past its storage"),  # last element at index 4 of 4
])
def test_a_tensor_reaching_outside_its_storage_is_one_input_error(tmp_path, offset, size, stride, problem):
    blob = {"config": {}, "state_dict": {"step.bias": _Tensor(_Storage("0", 4), offset, size, stride)}}
    path = _crafted_checkpoint(tmp_path, blob, {"0": np.zeros(4, np.float32).tobytes()})
    with pytest.raises(InputError, match="not a graph-planner checkpoint: a tensor") as info:
        numpy_net.load(path)
    assert problem in str(info.value) and "\n" not in str(info.value)


def test_a_state_dict_that_is_not_a_dict_is_one_input_error(tmp_path):
    net = GraphPlannerNet(GNNConfig(hidden=8, layers=2, hypotheses=2))
    path = _checkpoint_with(tmp_path, {"schema": "x", "config": net.config_dict(),
                                       "state_dict": list(net.state_dict()), "meta": {}})
    with pytest.raises(InputError, match="not a graph-planner checkpoint: state_dict is a list"):
        numpy_net.load(path)


def test_a_storage_of_the_wrong_declared_size_is_refused_before_it_is_inflated(tmp_path, monkeypatch):
    blob = {"config": {}, "state_dict": {"step.bias": _Tensor(_Storage("0", 4), 0, (4,), (1,))}}
    path = _crafted_checkpoint(tmp_path, blob, {"0": bytes(4_000_000)})  # deflates to a few kB
    read = []
    original = zipfile.ZipFile.read
    monkeypatch.setattr(zipfile.ZipFile, "read", lambda self, name, *a: read.append(name) or original(self, name, *a))
    with pytest.raises(InputError, match="storage 0 holds 4000000 bytes, not 4 x 4"):
        numpy_net.load(path)
    assert "archive/data/0" not in read
