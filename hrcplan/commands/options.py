"""Checks shared by the commands' options: bounded numbers, seeds, sample counts, output paths, joint vectors,
capture-file columns, the predictor's radius variant.

Each is a typer ``callback`` (or the ``min``/``max`` of an int option), so a bad value is refused as
one line naming the option before the command starts its work.
"""

from __future__ import annotations

import math
from pathlib import Path

from hrcplan.errors import InputError
from hrcplan.io import check_output_file, check_output_folder
from hrcplan.workspace import MAX_ARM_LENGTH_M, MAX_SAMPLES, MAX_SEED, MAX_TIME_LIMIT_S, MIN_ARM_LENGTH_M

SEED = {"min": 0, "max": MAX_SEED}  # typer.Option(..., **SEED)
SAMPLES = {"min": 1, "max": MAX_SAMPLES}


def _name(param) -> str | None:
    opts = getattr(param, "opts", None)
    return max(opts, key=len) if opts else getattr(param, "name", None)


def output_file(ctx, param, value: Path | None) -> Path | None:
    """Callback of an output-file option: a regular file that can be written, checked before the work."""
    return None if value is None else check_output_file(value, _name(param))


def output_folder(ctx, param, value: Path | None) -> Path | None:
    """Callback of an output-folder option: a folder that exists or can be made, and can be written."""
    return None if value is None else check_output_folder(value, _name(param))


def bounded(low: float, high: float, unit: str = "", low_open: bool = False):
    """A callback for a float option: None, or a finite value in [low, high] ((low, high] with
    ``low_open``); anything else is an InputError naming the option."""

    def check(ctx, param, value: float | None) -> float | None:
        if value is None:
            return None
        above = value > low if low_open else value >= low
        if not (math.isfinite(value) and above and value <= high):
            interval = f"{'(' if low_open else '['}{low:g}, {high:g}]"
            raise InputError(f"must be in {interval}{unit}, got {value:g}", key=_name(param))
        return value

    return check


def joint_values(ctx, param, value: str | None) -> list[float] | None:
    """Callback of a joint-vector option (``--q``): comma-separated numbers (rad); the library checks
    them against the robot's joints and limits."""
    if value is None:
        return None
    try:
        return [float(v) for v in value.replace(" ", "").split(",") if v != ""]
    except ValueError:
        raise InputError(f"expected comma-separated numbers, got {value!r}", key=_name(param)) from None


def columns(ctx, param, value: str | None) -> list[int] | None:
    """Callback of a ``--columns`` option: the 9 column indices (shoulder, elbow, wrist xyz) of a
    capture file, comma- or space-separated."""
    if value is None:
        return None
    try:
        cols = [int(c) for c in value.replace(",", " ").split()]
    except ValueError:
        raise InputError(f"--columns must be 9 integers, got {value!r}", key="--columns") from None
    if len(cols) != 9:
        raise InputError(f"--columns must list 9 indices (shoulder, elbow, wrist xyz), got {len(cols)}",
                         key="--columns")
    return cols


# --radius of the predictor's training and calibration commands -> the calibration variant it stores
RADIUS_VARIANTS = {"pooled": "combined", "state": "combined_by_state", "state-and-pooled": "combined_state_and_pooled"}
RADIUS_HELP = ("the calibrated radius scales the uncertainty by the conformal quantile pooled over all windows "
               "('pooled'), that of the observed motion state: still, slow or moving ('state'), or the larger of "
               "the two ('state-and-pooled'); the shipped model's is pooled")


def radius_variant(ctx, param, value: str | None) -> str | None:
    """Callback of ``--radius``: one of :data:`RADIUS_VARIANTS` -> the calibration variant's name."""
    if value is None:
        return None
    if value not in RADIUS_VARIANTS:
        raise InputError(f"must be one of {', '.join(RADIUS_VARIANTS)}, got {value!r}", key=_name(param))
    return RADIUS_VARIANTS[value]


def weights(ctx, param, value: str | None) -> tuple[float, ...] | None:
    """Callback of a list of weights (comma- or space-separated non-negative numbers) -> a tuple."""
    if value is None:
        return None
    try:
        out = tuple(float(w) for w in value.replace(",", " ").split())
    except ValueError:
        raise InputError(f"must be numbers separated by commas, got {value!r}", key=_name(param)) from None
    if not out or any(not w >= 0 or w == float("inf") for w in out):
        raise InputError(f"must be finite numbers >= 0, got {value!r}", key=_name(param))
    return out


time_limit = bounded(0.0, MAX_TIME_LIMIT_S, " s", low_open=True)
arm_length = bounded(MIN_ARM_LENGTH_M, MAX_ARM_LENGTH_M, " m")
