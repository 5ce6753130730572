"""The core's settings: which registered planners it uses when the user names none.

The core knows planners only by their entry-point names (group ``hrcplan.planners``), and only
here; an environment variable overrides each setting, so an installation without the graph
planner, or a user who prefers another default, changes a setting rather than code.

- ``HRCPLAN_PLANNER``: the planner of ``hrcplan plan`` (and ``simulate``) without ``--planner``.
- ``HRCPLAN_COMPARE_PLANNERS``: comma-separated planners of ``hrcplan compare`` without ``--planners``.
- ``HRCPLAN_REFERENCE``: the planner whose end-effector path length sets the cost threshold of
  the ``HRCPLAN_THRESHOLD_PLANNERS`` (the paper's +10 % rule, :mod:`hrcplan.experiments.harness`).
"""

from __future__ import annotations

import os


def _names(variable: str, default: str) -> tuple[str, ...]:
    return tuple(n.strip() for n in os.environ.get(variable, default).split(",") if n.strip())


DEFAULT_PLANNER: str = os.environ.get("HRCPLAN_PLANNER", "graph")
COMPARE_PLANNERS: tuple[str, ...] = _names("HRCPLAN_COMPARE_PLANNERS", "graph,rrt,rrtstar,bfmt")
REFERENCE_PLANNER: str = os.environ.get("HRCPLAN_REFERENCE", "graph")
THRESHOLD_PLANNERS: tuple[str, ...] = _names("HRCPLAN_THRESHOLD_PLANNERS", "rrtstar,bfmt")
