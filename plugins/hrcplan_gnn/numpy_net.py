"""The graph planner's network at planning time, in NumPy: no torch import, so a graph plan starts fast.

The trained :class:`hrcplan_gnn.model.GraphPlannerNet` (torch, for training) and
:class:`NumpyPlannerNet` (this module, for planning) compute the same forward pass from the same
weights; tests check the two against each other on random graphs. The weights are read from the
checkpoint ``hrcplan train planner`` writes (``model.pt``, a ``torch.save`` zip archive) by a
restricted unpickler that knows only plain containers and tensors: it builds NumPy arrays from the
archive's raw storages and never imports torch (nor runs any other code, like ``weights_only``).
The network has no dropout or batch statistics, so its inference is a plain function of the weights.
"""

from __future__ import annotations

import collections
import math
import pickle
import zipfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hrcplan.errors import InputError
from hrcplan_gnn.graph import NUM_FEATURES

CHECKPOINT = "model.pt"
_STORAGE_DTYPES = {"FloatStorage": np.float32, "DoubleStorage": np.float64, "HalfStorage": np.float16,
                   "LongStorage": np.int64, "IntStorage": np.int32, "ShortStorage": np.int16,
                   "CharStorage": np.int8, "ByteStorage": np.uint8, "BoolStorage": np.bool_}


@dataclass(frozen=True)
class GNNConfig:
    """The network's shape (shared by the torch model and this one)."""

    dof: int = 6  # the robot's joints the weights were trained on (the layers themselves fit any chain)
    hidden: int = 64
    layers: int = 5
    hypotheses: int = 6
    max_step_rad: float = 0.3


# ---- a torch checkpoint without torch -------------------------------------------------------------

class _StorageType:
    """Stands for ``torch.FloatStorage`` and the like in the pickle: carries the NumPy dtype."""

    def __init__(self, dtype):
        self.dtype = np.dtype(dtype)


def _rebuild_tensor(storage: np.ndarray, offset: int, size: tuple, stride: tuple, *_ignored) -> np.ndarray:
    """``torch._utils._rebuild_tensor_v2``: a strided view of a storage, copied to its own array.

    Every element the view reaches must lie inside ``storage``: offset, sizes and strides (in
    elements) are non-negative ints, and a non-empty tensor's last element index is below
    ``len(storage)`` (a scalar, ``size == ()``, reads one element at ``offset``)."""
    size, stride = tuple(size), tuple(stride)
    if not isinstance(storage, np.ndarray) or len(size) != len(stride) \
            or not all(type(v) is int and v >= 0 for v in (offset, *size, *stride)):
        raise ValueError("a tensor has a malformed storage, offset, size or stride (negative, non-integer or mismatched)")
    if math.prod(size) > 0 and offset + sum((n - 1) * s for n, s in zip(size, stride)) >= len(storage):
        raise ValueError("a tensor reaches past its storage")
    view = np.lib.stride_tricks.as_strided(storage[offset:], size, tuple(s * storage.itemsize for s in stride))
    return np.array(view)


class _CheckpointUnpickler(pickle.Unpickler):
    """Unpickles ``data.pkl`` of a torch zip archive: dicts, lists, numbers, strings and tensors only."""

    def __init__(self, file, archive: zipfile.ZipFile, prefix: str, byteorder: str):
        super().__init__(file)
        self.archive, self.prefix, self.byteorder = archive, prefix, byteorder

    def find_class(self, module: str, name: str):
        if (module, name) == ("collections", "OrderedDict"):
            return collections.OrderedDict
        if (module, name) in (("torch._utils", "_rebuild_tensor_v2"), ("torch._utils", "_rebuild_tensor")):
            return _rebuild_tensor
        if module == "torch" and name in _STORAGE_DTYPES:
            return _StorageType(_STORAGE_DTYPES[name])
        raise pickle.UnpicklingError(f"{module}.{name} is not allowed in a checkpoint")

    def persistent_load(self, pid):
        kind, storage_type, key, _location, numel = pid
        if kind != "storage" or not isinstance(storage_type, _StorageType):
            raise pickle.UnpicklingError(f"unknown persistent object {kind!r}")
        dtype = storage_type.dtype.newbyteorder("<" if self.byteorder == "little" else ">")
        name, nbytes = f"{self.prefix}data/{key}", numel * dtype.itemsize
        declared = self.archive.getinfo(name).file_size  # checked before inflating the entry
        if declared != nbytes:
            raise pickle.UnpicklingError(f"storage {key} holds {declared} bytes, not {numel} x {dtype.itemsize}")
        raw = self.archive.read(name)
        if len(raw) != nbytes:  # an entry whose data ends before its declared size
            raise pickle.UnpicklingError(f"storage {key} holds {len(raw)} bytes, not {numel} x {dtype.itemsize}")
        return np.frombuffer(raw, dtype=dtype).astype(dtype.newbyteorder("="))


def read_checkpoint(path: str | Path) -> dict:
    """The object a ``torch.save`` zip archive holds, with every tensor as a NumPy array.

    Raises ValueError, KeyError, zipfile.BadZipFile or pickle.UnpicklingError for a file that is
    not such an archive or holds anything but plain containers and tensors."""
    with zipfile.ZipFile(path) as archive:
        pkl = [n for n in archive.namelist() if n.endswith("/data.pkl") and n.count("/") == 1]
        if len(pkl) != 1:
            raise ValueError("no data.pkl in the archive")
        prefix = pkl[0][: -len("data.pkl")]
        names = set(archive.namelist())
        byteorder = archive.read(prefix + "byteorder").decode() if prefix + "byteorder" in names else "little"
        with archive.open(pkl[0]) as f:
            return _CheckpointUnpickler(f, archive, prefix, byteorder).load()


# ---- the forward pass -----------------------------------------------------------------------------

def expected_shapes(c: GNNConfig) -> dict[str, tuple[int, ...]]:
    """Every weight of :class:`hrcplan_gnn.model.GraphPlannerNet` of config ``c`` and its shape."""
    h, k = c.hidden, c.hypotheses
    sizes = [NUM_FEATURES] + [h] * c.layers
    shapes = {f"convs.{i}.theta.weight": (o, n) for i, (n, o) in enumerate(zip(sizes, sizes[1:]))}
    shapes.update({"joint.0.weight": (h, 3 * h + 3), "joint.0.bias": (h,), "joint.2.weight": (h, h),
                   "joint.2.bias": (h,), "step.weight": (k, h), "step.bias": (k,),
                   "score.0.weight": (h, 2 * h), "score.0.bias": (h,), "score.2.weight": (k, h),
                   "score.2.bias": (k,)})
    return shapes


def _relu(x: np.ndarray) -> np.ndarray:
    return np.maximum(x, 0.0, dtype=x.dtype)


class NumpyPlannerNet:
    """:class:`hrcplan_gnn.model.GraphPlannerNet`'s forward pass (eval mode) in float32 NumPy.

    ``weights`` maps the torch state_dict's names to arrays of :func:`expected_shapes`.
    """

    def __init__(self, config: GNNConfig, weights: dict[str, np.ndarray]):
        self.config = config
        self.w = {name: np.asarray(weights[name], dtype=np.float32) for name in expected_shapes(config)}
        self._theta_t = [self.w[f"convs.{i}.theta.weight"].T.copy() for i in range(config.layers)]

    @staticmethod
    def normalised_adjacency(a: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """D^-1/2 (A + I) D^-1/2 on the real nodes: ``a`` (B, N, N) 0/1 symmetric without self loops,
        ``mask`` (B, N) True for real nodes -> (B, N, N) float32, zero rows and columns for padded nodes."""
        m = np.asarray(mask, dtype=np.float32)
        n = m.shape[-1]
        a_tilde = (np.asarray(a, dtype=np.float32) + m[:, :, None] * np.eye(n, dtype=np.float32)) \
            * m[:, :, None] * m[:, None, :]
        deg = a_tilde.sum(-1)
        d = np.where(deg > 0, 1.0 / np.sqrt(np.maximum(deg, 1e-12)), 0.0).astype(np.float32)
        return d[:, :, None] * a_tilde * d[:, None, :]

    def _linear(self, x: np.ndarray, name: str) -> np.ndarray:
        return x @ self.w[f"{name}.weight"].T + self.w[f"{name}.bias"]

    def straight_step(self, q: np.ndarray, goal: np.ndarray) -> np.ndarray:
        """The step toward the goal, at most ``max_step_rad`` in any joint, (B, dof)."""
        d = goal - q
        scale = np.minimum(np.float32(self.config.max_step_rad) / np.maximum(np.abs(d).max(-1, keepdims=True), 1e-9),
                           1.0).astype(np.float32)
        return d * scale

    def forward_normalised(self, h: np.ndarray, a_norm: np.ndarray, mask: np.ndarray, q: np.ndarray,
                           goal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Dense batch: node features ``h`` (B, N, 6), normalised adjacency ``a_norm`` (B, N, N)
        (:meth:`normalised_adjacency`), ``mask`` (B, N), ``q``, ``goal`` (B, dof) rad ->
        steps (B, H, dof) rad and logits (B, H), float32."""
        h = np.asarray(h, dtype=np.float32)
        a_norm = np.asarray(a_norm, dtype=np.float32)
        q, goal = np.asarray(q, dtype=np.float32), np.asarray(goal, dtype=np.float32)
        for theta_t in self._theta_t:
            h = _relu(a_norm @ (h @ theta_t))
        pooled = (h * np.asarray(mask, dtype=np.float32)[..., None]).sum(1)
        b, dof = q.shape
        straight = self.straight_step(q, goal)
        x = np.concatenate([h[:, :dof], h[:, dof:2 * dof], np.broadcast_to(pooled[:, None], (b, dof, pooled.shape[1])),
                            np.stack([q, goal - q, straight], axis=-1)], axis=-1)
        z = _relu(self._linear(_relu(self._linear(x, "joint.0")), "joint.2"))  # (B, dof, C)
        steps = straight[:, None, :] + self._linear(z, "step").transpose(0, 2, 1)  # (B, H, dof)
        logits = self._linear(_relu(self._linear(np.concatenate([pooled, z.mean(1)], axis=-1), "score.0")), "score.2")
        return steps, logits


def load(folder: str | Path) -> tuple[NumpyPlannerNet, dict]:
    """The network and meta of a checkpoint (``folder``/model.pt, or the file itself); any problem
    with the file is one InputError naming it."""
    path = Path(folder)
    path = path / CHECKPOINT if path.is_dir() else path
    if not path.is_file():
        raise InputError("graph-planner checkpoint not found", path)
    try:
        blob = read_checkpoint(path)
        if not isinstance(blob, dict) or not isinstance(blob.get("config"), dict):
            raise ValueError("no config")
        config = GNNConfig(**blob["config"])
        state = blob["state_dict"]
        if not isinstance(state, dict) or not all(isinstance(name, str) for name in state):
            raise ValueError(f"state_dict is a {type(state).__name__}, not a dict of weight names to tensors")
    except Exception as exc:  # a file that is not a checkpoint fails in many ways
        raise InputError(f"not a graph-planner checkpoint: {exc}".splitlines()[0], path) from None
    shapes = expected_shapes(config)
    missing, unexpected = sorted(set(shapes) - set(state)), sorted(set(state) - set(shapes))
    if missing or unexpected:
        raise InputError("not a graph-planner checkpoint: weights do not fit the network: "
                         + "; ".join([f"missing {', '.join(missing[:3])}"] * bool(missing)
                                     + [f"unexpected {', '.join(unexpected[:3])}"] * bool(unexpected)), path)
    for name, shape in shapes.items():
        if not isinstance(state[name], np.ndarray) or state[name].shape != shape:
            raise InputError(f"not a graph-planner checkpoint: {name} has shape "
                             f"{getattr(state[name], 'shape', None)}, the network needs {shape}", path)
        if not np.isfinite(state[name]).all():
            raise InputError(f"not a graph-planner checkpoint: {name} holds NaN or infinite values", path)
    return NumpyPlannerNet(config, state), blob.get("meta", {})
