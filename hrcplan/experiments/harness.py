"""The one experiment harness: shipped workspaces, seeded scenarios, the paper's +10 % rule, run rows.

Every comparison of planners (``hrcplan compare``, ``benchmarks/planners.py``,
``benchmarks/graph_planner.py``) runs them through here, so that they draw scenarios, set cost
thresholds and report runs the same way::

    from hrcplan.experiments import harness
    from hrcplan.scenarios import scenarios

    rule = harness.ThresholdRule()                       # RRT*, BFMT* at +10 % of the reference's length
    pairs = scenarios(checker, 10, harness.scenario_seed(seed, ws.name))
    for k, (start, goal) in enumerate(pairs):
        runs = harness.run_scenario(["graph", "rrt", "rrtstar", "bfmt"], get_planner, checker, start, goal,
                                    time_limit_s=5.0, seed=harness.scenario_seed(seed, ws.name, k),
                                    resolution_rad=0.02, rule=rule)
        rows = [run.fields() for run in runs]            # success, validated, lengths, time, threshold ...

- :func:`scenario_seed`: the seed of a workspace's scenarios (and of scenario ``k``), from the run's
  seed and the workspace's name only, so adding a workspace changes no other's scenarios.
- :class:`ThresholdRule`: which planner is the reference (it runs first in a scenario), which
  planners get ``factor`` times its end-effector path length as their cost threshold.
- :func:`run_scenario`: the planners on one start/goal pair under a rule, one :class:`Run` each.
- :func:`solve_safely`: :func:`hrcplan.planning.solve` for experiments: a planner that raises (or
  cannot be loaded) is a failed run whose ``validation_error`` carries its message, not the end of
  the experiment.
"""

from __future__ import annotations

import time
import zlib
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path
from typing import Callable, Iterable

import numpy as np

from hrcplan import planning, settings
from hrcplan.collision import CollisionChecker


def shipped_workspaces(kind: str = "static") -> list[Path]:
    """The workspace files shipped as package data (``hrcplan/workspaces/<kind>/*.yaml``), sorted;
    they are found the same way in a source checkout and in an installed wheel."""
    folder = Path(str(files("hrcplan") / "workspaces" / kind))
    return sorted(folder.glob("*.yaml"))


def scenario_seed(seed: int, workspace: str, scenario: int | None = None) -> int:
    """The seed of a workspace's scenario draw (``scenario`` None) or of the planners on scenario
    ``scenario``: a function of the run's ``seed`` and the workspace's name only."""
    parts = [seed, zlib.crc32(workspace.encode())] + ([] if scenario is None else [scenario])
    return int(np.random.SeedSequence(parts).generate_state(1)[0])


@dataclass(frozen=True)
class ThresholdRule:
    """The paper's rule: ``reference`` runs first; each of ``planners`` then gets ``factor`` (1.1:
    +10 %) times the reference's end-effector path length (m) as its cost threshold, or none (it
    plans to the time limit) when the reference is not run or failed."""

    reference: str = settings.REFERENCE_PLANNER
    factor: float = 1.1
    planners: tuple[str, ...] = settings.THRESHOLD_PLANNERS

    def threshold(self, planner: str, reference_length_m: float | None) -> float | None:
        """The cost threshold (m) of ``planner`` given the reference's length (None: no threshold)."""
        if planner not in self.planners or reference_length_m is None:
            return None
        return self.factor * reference_length_m

    def order(self, planners: Iterable[str]) -> tuple[str, ...]:
        """``planners`` in the order a scenario runs them: the reference first."""
        return tuple(sorted(planners, key=lambda p: p != self.reference))

    def applies(self, planner: str, planners: Iterable[str]) -> bool:
        """Whether ``planner`` gets a threshold when ``planners`` run (the reference among them)."""
        return planner in self.planners and self.reference in planners


@dataclass
class Run:
    """One planner on one scenario: its ``cost_threshold_m`` (or None) and the validated ``outcome``."""

    planner: str
    cost_threshold_m: float | None
    outcome: planning.Outcome

    @property
    def threshold_met(self) -> bool | None:
        if self.cost_threshold_m is None:
            return None
        return bool(self.outcome.success and self.outcome.ee_path_length_m <= self.cost_threshold_m)

    def fields(self) -> dict:
        """The run row's measured fields: the outcome's (:meth:`hrcplan.planning.Outcome.fields`),
        the cost threshold and whether it was met."""
        return {"planner": self.planner, **self.outcome.fields(), "cost_threshold_m": self.cost_threshold_m,
                "threshold_met": self.threshold_met}


def solve_safely(load: Callable[[], planning.Planner], problem: planning.PlanningProblem) -> planning.Outcome:
    """Load a planner and solve ``problem`` with it; an exception from either is a failed run (no
    path) whose validation reason is the exception's one-line message."""
    t0 = time.perf_counter()
    try:
        return planning.solve(load(), problem)
    except Exception as exc:  # noqa: BLE001 -- one planner's crash must not end an experiment
        message = str(exc).strip().splitlines()[0] if str(exc).strip() else ""
        reason = f"planner crashed: {type(exc).__name__}: {message}"
        result = planning.PlanResult(np.zeros((0, problem.robot.dof)), False, time.perf_counter() - t0,
                                     {"error": reason})
        return planning.Outcome(result, planning.Validation(False, reason), float("nan"), float("nan"))


def run_scenario(planners: Iterable[str], planner_for: Callable[[str], planning.Planner],
                 checker: CollisionChecker, start: np.ndarray, goal: np.ndarray, time_limit_s: float, seed: int,
                 resolution_rad: float, rule: ThresholdRule = ThresholdRule(),
                 reference_length_m: float | None = None) -> list[Run]:
    """Run ``planners`` (names; ``planner_for(name)`` gives the planner) from ``start`` to ``goal``
    (rad) in ``checker``'s world, the reference first, thresholds by ``rule``.

    ``reference_length_m``: the reference's EE length (m) from an earlier run (a resumed experiment)
    when the reference is not among ``planners``. Every planner gets the same ``seed``,
    ``time_limit_s`` (s) and ``resolution_rad``. Returns one :class:`Run` per planner, in run order.
    """
    runs = []
    ref_len = reference_length_m
    for name in rule.order(planners):
        threshold = rule.threshold(name, ref_len)
        problem = planning.PlanningProblem(checker, np.asarray(start, float), np.asarray(goal, float),
                                           time_limit_s, seed, threshold, resolution_rad)
        outcome = solve_safely(lambda: planner_for(name), problem)
        if name == rule.reference:
            ref_len = outcome.ee_path_length_m if outcome.success else None
        runs.append(Run(name, threshold, outcome))
    return runs
