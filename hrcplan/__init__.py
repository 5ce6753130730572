"""hrcplan: human-aware motion planning for a robot arm sharing a workstation with a person.

The Python API, for notebooks and scripts::

    import hrcplan

    ws = hrcplan.load_workspace("workspaces/disassembly.yaml")
    result = hrcplan.plan(ws, planner="rrtconnect", seed=0)
    result.success, result.path.shape, result.metrics["ee_path_length_m"]
    timed = result.trajectory()                          # within the URDF's velocity limits
    arm = hrcplan.predict(ws, samples=5, seed=0)         # arm.joints: (K, M, 3, 3) m

- :func:`load_workspace` reads and validates a workspace YAML file.
- :func:`plan` plans with a registered planner (or your own :class:`Planner`) and returns a
  :class:`Plan`: ``path``, ``success`` (validated by the core), ``validated``, ``metrics``.
- :func:`predict` predicts the person's arm (the shipped LSTM, Monte Carlo dropout).
- :class:`Planner` is the protocol a planner follows (``name``, ``description``,
  ``plan(problem: PlanningProblem) -> PlanResult``); :func:`planners` lists the installed ones.

Importing :mod:`hrcplan` is light: each name loads its module (Pinocchio, torch ...) when first used.
"""

from importlib import import_module
from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("hrcplan")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0"

_LAZY = {"load_workspace": "hrcplan.api", "plan": "hrcplan.api", "predict": "hrcplan.api",
         "planners": "hrcplan.api", "Plan": "hrcplan.api", "Planner": "hrcplan.planning",
         "PlanningProblem": "hrcplan.planning", "PlanResult": "hrcplan.planning", "InputError": "hrcplan.errors"}
__all__ = ["__version__", *_LAZY]


def __getattr__(name: str):
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'hrcplan' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
