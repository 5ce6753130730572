"""A disk cache of what is computed from a mesh once and for all (its inscribed spheres).

Entries are named by the mesh's content (:func:`hrcplan.inner_spheres.mesh_key`: its vertices and
triangles) and the version of the computation, so a changed mesh file, or a changed algorithm, is
a new entry and never reads a stale one. The folder is ``$HRCPLAN_CACHE_DIR``, else
``$XDG_CACHE_HOME/hrcplan``, else ``~/.cache/hrcplan``; entries are written atomically, and a
folder that cannot be written only means computing again next time.
"""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path
from typing import Callable

import numpy as np


def cache_dir() -> Path:
    """The cache folder (not created here)."""
    if os.environ.get("HRCPLAN_CACHE_DIR"):
        return Path(os.environ["HRCPLAN_CACHE_DIR"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "hrcplan"


def cached_arrays(kind: str, key: str, compute: Callable[[], dict[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """The arrays ``compute()`` returns for entry ``kind``/``key``: read from the cache if there,
    else computed and stored (an unreadable entry is computed again and replaced)."""
    path = cache_dir() / f"{kind}-{key}.npz"
    try:
        with np.load(path, allow_pickle=False) as stored:
            return {name: stored[name] for name in stored.files}
    except (OSError, ValueError, EOFError):
        pass
    arrays = compute()
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp.write_bytes(buffer.getvalue())
        os.replace(tmp, path)
    except OSError:  # a read-only home: compute again next time
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
    return arrays
