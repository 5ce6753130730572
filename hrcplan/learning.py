"""What every learned component shares: one fit loop, one checkpoint format, one model-card writer.

* :func:`fit` — mini-batch training of any ``torch.nn.Module`` with Adam, gradient clipping,
  learning-rate halving on a validation plateau (or a cosine decay over the epochs) and early
  stopping; it keeps the best validation epoch's weights. The model, the loss and the batches are
  the caller's.
* :func:`save_checkpoint` / :func:`load_checkpoint` — ``torch.save`` of a state_dict beside
  JSON-able ``config`` and ``meta``, read back with ``weights_only=True`` (no pickled code) and
  validated: schema, types, missing or unexpected keys, shapes and non-finite weights each give
  an :class:`~hrcplan.errors.InputError` naming the file.
* :func:`model_card` — markdown from a plain dict (command, seed, data with hashes, metric tables).

torch is imported inside the functions that need it, so importing this module is cheap.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import statistics
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterable

from hrcplan.errors import InputError
from hrcplan.io import atomic_save, atomic_write_text

CHECKPOINT_KEYS = ("schema", "config", "meta", "state_dict")


# ---- the fit loop -------------------------------------------------------------------------------

@dataclass(frozen=True)
class FitSettings:
    """Optimiser and stopping rule: ``patience`` epochs without a validation gain stop the fit."""

    epochs: int = 60
    lr: float = 2e-3
    weight_decay: float = 0.0  # Adam's L2 penalty
    patience: int = 8
    lr_patience: int = 3  # epochs without a gain before the learning rate halves
    clip_norm: float = 1.0
    seed: int = 0
    threads: int = 1
    max_seconds: float = math.inf  # wall-clock budget; the fit stops after the epoch that passes it
    schedule: str = "plateau"  # "plateau": halve after lr_patience stale epochs; "cosine": to 0 over ``epochs``
    val_weights: tuple[float, ...] | None = None  # one per validation batch: the validation loss's weights
    val_labels: tuple[str, ...] | None = None  # one per validation batch: history rows get each label's mean


SCHEDULES = ("plateau", "cosine")


@dataclass
class FitResult:
    """``history``: one row per epoch (train and validation loss, learning rate, seconds)."""

    best_epoch: int = 0
    best_val: float = math.inf
    history: list[dict] = field(default_factory=list)
    seconds: float = 0.0


def fit(model, loss_fn: Callable[[Any, Any, bool], Any], train_batches: Callable[[int], Iterable],
        val_batches: list, settings: FitSettings, on_step: Callable[[int, dict | None], None] | None = None
        ) -> FitResult:
    """Train ``model`` in place and leave it holding its best validation epoch's weights.

    Parameters
    ----------
    model : torch.nn.Module
    loss_fn : ``loss_fn(model, batch, training) -> scalar tensor``; ``training`` is False on validation
        batches, which run under ``torch.no_grad()`` with the model in eval mode
    train_batches : ``train_batches(epoch) -> iterable of batches`` (the caller seeds its own shuffling)
    val_batches : the validation batches, the same every epoch; the validation loss is their mean,
        weighted by ``settings.val_weights`` if given
    settings : optimiser, stopping rule, seed (torch's global RNG) and CPU threads
    on_step : called ``on_step(epoch, None)`` after each training batch and ``on_step(epoch, row)``
        after each epoch with its history row (for progress bars)
    """
    import torch

    if settings.schedule not in SCHEDULES:
        raise ValueError(f"schedule must be one of {SCHEDULES}, got {settings.schedule!r}")
    for name in ("val_weights", "val_labels"):
        given = getattr(settings, name)
        if given is not None and len(given) != len(val_batches):
            raise ValueError(f"{name} needs one entry per validation batch ({len(val_batches)}), got {len(given)}")
    weights = [1.0] * len(val_batches) if settings.val_weights is None else [float(w) for w in settings.val_weights]
    if any(w < 0 for w in weights) or (val_batches and sum(weights) <= 0):
        raise ValueError("val_weights must be >= 0 with a positive sum")
    torch.set_num_threads(settings.threads)
    torch.manual_seed(settings.seed)
    optimiser = torch.optim.Adam(model.parameters(), lr=settings.lr, weight_decay=settings.weight_decay)
    if settings.schedule == "cosine":
        scheduler = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser, T_max=settings.epochs)
    else:
        scheduler = torch.optim.lr_scheduler.ReduceLROnPlateau(optimiser, factor=0.5, patience=settings.lr_patience)
    result, best_state, stale = FitResult(), copy.deepcopy(model.state_dict()), 0
    start = time.perf_counter()
    for epoch in range(1, settings.epochs + 1):
        model.train()
        total, count = 0.0, 0
        for batch in train_batches(epoch):
            loss = loss_fn(model, batch, True)
            if not torch.isfinite(loss):
                raise FloatingPointError(f"non-finite training loss at epoch {epoch}")
            optimiser.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), settings.clip_norm)
            optimiser.step()
            total, count = total + loss.item(), count + 1
            if on_step is not None:
                on_step(epoch, None)
        model.eval()
        with torch.no_grad():
            losses = [loss_fn(model, b, False).item() for b in val_batches]
        val = sum(w * v for w, v in zip(weights, losses)) / max(sum(weights), 1e-300) if losses else 0.0
        scheduler.step() if settings.schedule == "cosine" else scheduler.step(val)
        row = {"epoch": epoch, "train_loss": total / max(count, 1), "val_loss": val,
               "lr": optimiser.param_groups[0]["lr"], "seconds": time.perf_counter() - start}
        if settings.val_labels is not None:
            row["val_by"] = {label: statistics.fmean(v for v, lab in zip(losses, settings.val_labels) if lab == label)
                             for label in dict.fromkeys(settings.val_labels)}
        result.history.append(row)
        if on_step is not None:
            on_step(epoch, row)
        if val < result.best_val - 1e-9:
            result.best_val, result.best_epoch, stale = val, epoch, 0
            best_state = copy.deepcopy(model.state_dict())
        else:
            stale += 1
        if stale >= settings.patience or row["seconds"] > settings.max_seconds:
            break
    model.load_state_dict(best_state)
    model.eval()
    result.seconds = time.perf_counter() - start
    return result


# ---- checkpoints --------------------------------------------------------------------------------

def _json_able(value: Any, where: str) -> None:
    try:
        json.dumps(value, allow_nan=True)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{where} must be JSON-able: {exc}") from None


def save_checkpoint(path: str | Path, schema: str, model, config: dict, meta: dict | None = None) -> Path:
    """Write ``model``'s state_dict with its ``config`` (enough to rebuild it) and ``meta``, atomically."""
    import torch

    meta = meta or {}
    _json_able(config, "config")
    _json_able(meta, "meta")
    blob = {"schema": schema, "config": config, "meta": meta,
            "state_dict": {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}}
    path = Path(path)
    atomic_save(path, lambda tmp: torch.save(blob, tmp))
    return path


def load_checkpoint(path: str | Path, schema: str, build: Callable[[dict], Any]):
    """Read a checkpoint written by :func:`save_checkpoint` -> (model in eval mode, config, meta).

    ``build(config)`` makes an untrained model of that config; its state_dict must match the file's
    exactly (names and shapes) and every weight must be finite. Any problem is an InputError.
    """
    import torch

    path = Path(path)
    if not path.is_file():
        raise InputError("checkpoint not found", path)
    try:
        blob = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types for a file that is not a checkpoint
        raise InputError(f"not a readable checkpoint: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}",
                         path) from None
    if not isinstance(blob, dict) or any(k not in blob for k in CHECKPOINT_KEYS):
        missing = [k for k in CHECKPOINT_KEYS if not isinstance(blob, dict) or k not in blob]
        raise InputError(f"not a checkpoint: missing {', '.join(missing)}", path)
    if blob["schema"] != schema:
        raise InputError(f"checkpoint schema is {blob['schema']!r}, expected {schema!r}", path, "schema")
    for key in ("config", "meta"):
        if not isinstance(blob[key], dict):
            raise InputError(f"{key} must be a mapping, got {type(blob[key]).__name__}", path, key)
    state = blob["state_dict"]
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise InputError("state_dict must map names to tensors", path, "state_dict")
    try:
        model = build(blob["config"])
    except (TypeError, ValueError, KeyError) as exc:
        raise InputError(f"bad config: {exc}", path, "config") from None
    expected = model.state_dict()
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    if missing or unexpected:
        parts = ([f"missing {', '.join(missing[:3])}"] if missing else []) + \
                ([f"unexpected {', '.join(unexpected[:3])}"] if unexpected else [])
        raise InputError("weights do not fit the model: " + "; ".join(parts), path, "state_dict")
    for name, tensor in state.items():
        if tensor.shape != expected[name].shape:
            raise InputError(f"{name} has shape {tuple(tensor.shape)}, the model needs "
                             f"{tuple(expected[name].shape)}", path, "state_dict")
        if tensor.is_floating_point() and not torch.isfinite(tensor).all():
            raise InputError(f"{name} holds NaN or infinite values", path, "state_dict")
    model.load_state_dict(state)
    model.eval()
    return model, blob["config"], blob["meta"]


# ---- model cards --------------------------------------------------------------------------------

def file_record(path: str | Path, **extra) -> dict:
    """``{"file": name, "sha256": ..., **extra}`` of a data file, for model cards and training records."""
    path = Path(path)
    return {"file": path.name, "sha256": hashlib.sha256(path.read_bytes()).hexdigest(), **extra}


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return "n/a" if not math.isfinite(value) else f"{value:.4g}"
    return "n/a" if value is None else str(value)


def markdown_table(columns: list[str], rows: list[list]) -> list[str]:
    """Lines of a markdown table; floats to 4 significant digits."""
    return ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns),
            *("| " + " | ".join(_cell(v) for v in row) + " |" for row in rows)]


def model_card(card: dict) -> str:
    """Markdown of a model card.

    ``card`` keys: ``title``, ``summary`` (paragraph), ``command`` (how the weights were made),
    ``seed``, ``data`` (list of dicts with ``file`` and ``sha256`` and any counts), optional
    ``facts`` (list of "- " lines), ``tables`` (list of ``{"title", "columns", "rows", "note"}``),
    ``notes`` (list of strings) and ``acknowledgements`` (list of strings).
    """
    lines = [f"# {card['title']}", "", card["summary"], "", "## Made by", "", "```", card["command"], "```", "",
             f"- seed: {card['seed']}"]
    lines += [f"- {fact}" for fact in card.get("facts", [])]
    lines += ["", "## Data", ""]
    for d in card["data"]:
        rest = ", ".join(f"{k} {v}" for k, v in d.items() if k not in ("file", "sha256"))
        lines.append(f"- `{d['file']}` (sha256 {d['sha256'][:16]}{'; ' + rest if rest else ''})")
    for table in card.get("tables", []):
        lines += ["", f"## {table['title']}", "", *markdown_table(table["columns"], table["rows"])]
        if table.get("note"):
            lines += ["", table["note"]]
    if card.get("notes"):
        lines += ["", "## Notes", "", *(f"- {n}" for n in card["notes"])]
    if card.get("acknowledgements"):
        lines += ["", "## Acknowledgements and terms", "", *card["acknowledgements"]]
    return "\n".join(lines) + "\n"


def write_model_card(path: str | Path, card: dict) -> Path:
    """Write :func:`model_card` markdown to ``path``, atomically."""
    path = Path(path)
    atomic_write_text(path, model_card(card))
    return path
