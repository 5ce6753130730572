"""Output conventions shared by every command: JSON on stdout, humans on stderr, atomic files.

Output paths are checked before a command starts its work (:func:`check_output_file`,
:func:`check_output_folder`; the commands' options call them through
:mod:`hrcplan.commands.options`) and again when written: a file is only ever written as a regular file beside its temporary copy, never
through a device, FIFO or folder; a place that cannot be written is an InputError naming the option.
"""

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

from hrcplan.errors import InputError

console = Console(stderr=True)


def _existing_ancestor(path: Path) -> Path:
    p = path.absolute()
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _probe_writable(folder: Path, what: str, key: str | None) -> None:
    """Create and remove a temporary file in ``folder``: the one test that read-only mounts, immutable
    folders and pseudo-filesystems (/proc) all answer truthfully."""
    try:
        fd, tmp = tempfile.mkstemp(dir=folder, prefix=".hrcplan-probe.")
        os.close(fd)
        os.unlink(tmp)
    except OSError as exc:
        raise InputError(f"cannot write {what} in {folder}: {exc.strerror or exc}", key=key) from None


def check_output_file(path: str | Path, key: str | None = None) -> Path:
    """Raise an InputError (naming ``key``, e.g. ``--out``) unless ``path`` can be written as a regular
    file: not empty, not a folder or special file, in a folder that exists (or can be made) and is
    writable. Creates nothing."""
    if str(path) == "":
        raise InputError("an output path must not be empty", key=key)
    path = Path(path)
    if "\x00" in str(path) or len(path.name.encode()) > 255:
        raise InputError(f"not a usable file name: {str(path)[:80]!r}", key=key)
    if path.is_dir():
        raise InputError(f"{path} is a folder; give a file name", key=key)
    if path.exists() and not path.is_file():
        raise InputError(f"{path} is a special file (device, FIFO or socket); give a regular file", key=key)
    parent = _existing_ancestor(path.parent)
    if not parent.is_dir():
        raise InputError(f"{parent} is not a folder", key=key)
    _probe_writable(parent, str(path.name), key)
    return path


def check_output_folder(path: str | Path, key: str | None = None) -> Path:
    """Raise an InputError (naming ``key``) unless ``path`` is a writable folder or can be made one."""
    if str(path) == "":
        raise InputError("an output folder must not be empty", key=key)
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(f"{path} exists and is not a folder", key=key)
    parent = _existing_ancestor(path)
    if not parent.is_dir():
        raise InputError(f"{parent} is not a folder", key=key)
    _probe_writable(parent, "files", key)
    return path


def _prepare(path: Path) -> None:
    """Make the folder of ``path``; refuse to replace anything but a regular file."""
    if path.exists() and not path.is_file():
        raise InputError(f"{path} is a folder or special file; it is not replaced")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"cannot make the folder {path.parent}: {exc.strerror or exc}", path) from None


def _publish(tmp: str | Path, path: Path) -> None:
    """Give the temporary file the mode a plain open() would (mkstemp makes it 0600), then rename."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    if path.exists() and not path.is_file():  # made special since _prepare looked: leave it be
        raise InputError(f"{path} is a folder or special file; it is not replaced")
    os.replace(tmp, path)


def progress_bar(label: str, *fields: str, count: bool = True, elapsed: bool = False, remaining: bool = True,
                 enabled: bool = True, redirect_stdout: bool = True):
    """A rich progress bar on the stderr console, for ``with progress_bar(...) as bar``: ``label`` in
    bold, the bar, done/total (``count``), the text columns ``fields`` (rich templates such as
    ``"{task.fields[ok]} ok"``), the time elapsed and the time remaining; nothing shown unless
    ``enabled``. ``redirect_stdout=False`` keeps stdout a JSON stream on a terminal."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, \
        TimeRemainingColumn

    columns = [TextColumn(f"[bold]{label}"), BarColumn(), *([MofNCompleteColumn()] if count else []),
               *map(TextColumn, fields), *([TimeElapsedColumn()] if elapsed else []),
               *([TimeRemainingColumn()] if remaining else [])]
    return Progress(*columns, console=console, disable=not enabled, redirect_stdout=redirect_stdout)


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
    _prepare(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror or exc}", path) from None
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        _publish(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise InputError(f"cannot write: {exc.strerror or exc}", path) from None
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
    _prepare(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.stem}.", suffix=path.suffix)
    except OSError as exc:
        raise InputError(f"cannot write: {exc.strerror or exc}", path) from None
    os.close(fd)
    try:
        writer(tmp)
        _publish(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise InputError(f"cannot write: {exc.strerror or exc}", path) from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
