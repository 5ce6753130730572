"""Output conventions shared by every command: JSON on stdout, humans on stderr, atomic files."""

from __future__ import annotations

import json
import math
import os
import shlex
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console

console = Console(stderr=True)


def _publish(tmp: str | Path, path: Path) -> None:
    """Give the temporary file the mode a plain open() would (mkstemp makes it 0600), then rename."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, path)


def command_line() -> str:
    """The command this process runs, as a shell would take it (for model cards and data records)."""
    return shlex.join(["hrcplan", *sys.argv[1:]])


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, np.generic):
        return _plain(obj.item())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def to_json(doc: dict, indent: int | None = None) -> str:
    """Serialise a document with numpy values; non-finite floats become null."""
    return json.dumps(_plain(doc), indent=indent, allow_nan=False)


def emit_json(doc: dict) -> None:
    """Print one JSON document on stdout."""
    sys.stdout.write(to_json(doc) + "\n")
    sys.stdout.flush()


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and a rename: never half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        _publish(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def atomic_save(path: str | Path, writer) -> None:
    """Call ``writer(tmp_path)`` to write a file (np.savez, torch.save, savefig ...), then rename it to ``path``.

    The temporary name keeps the final suffix so writers that add one (``np.savez``) write where told.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    os.close(fd)
    try:
        writer(tmp)
        _publish(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
