"""RRT, RRT*, BFMT* and RRT-Connect from OMPL as hrcplan planners (entry points of ``hrcplan.planners``).

OMPL minimises joint-space path length (rad); the paper's cost threshold is on the end effector's
path length (m), so the threshold is checked on the paths themselves with
:func:`hrcplan.planning.ee_path_length`, at the resolution the core validates with (so the planner
stops on the number the core reports):

- RRT* (anytime) is solved in slices of ``SLICE_ITERATIONS`` iterations and stops after the first
  slice whose best path is within the threshold, else at the time limit.
- BFMT* (a batch planner) is rerun with twice the samples until its path is within the threshold,
  else until the time limit; the shortest path found is returned.
- RRT and RRT-Connect stop at their first solution and ignore the threshold.

Simplification: only RRT-Connect's path is simplified (OMPL's vertex reduction, a fixed number of
deterministic steps); RRT, RRT* and BFMT* return what the planner found, as in the paper.
"""

from __future__ import annotations

import math
import time
from typing import Callable

import numpy as np
from ompl import base as ob
from ompl import geometric as og

from hrcplan.planning import PlanningProblem, PlanResult, ee_path_length, validation_resolution
from hrcplan_ompl.adapter import OmplProblem, seed_ompl

SLICE_ITERATIONS = 50
BFMT_SAMPLES = 1000


class Deadline:
    """The time limit of one plan: wall-clock ``seconds`` from now (time.perf_counter), remembering whether
    it stopped the planner.

    A plan the deadline did not stop depends on the seed alone; one it did stop depends on how fast the
    machine was (a loaded machine gets less done in the same seconds), so every plan reports
    ``time_limit_reached``.
    """

    def __init__(self, seconds: float):
        self.at = time.perf_counter() + seconds
        self.reached = False

    def passed(self) -> bool:
        """Whether the time limit is up (and, if so, remember that it stopped the planner)."""
        self.reached = self.reached or time.perf_counter() >= self.at
        return self.reached

    def condition(self, iterations: int | None = None) -> ob.PlannerTerminationCondition:
        """Stop at the deadline or after ``iterations`` evaluations, whichever comes first; a stop by
        the count does not count as reaching the time limit."""
        calls = [0]

        def done() -> bool:
            calls[0] += 1
            return (iterations is not None and calls[0] > iterations) or self.passed()

        return ob.PlannerTerminationCondition(done)


class OmplPlanner:
    """One OMPL geometric planner behind the :class:`hrcplan.planning.Planner` protocol.

    ``make`` builds the OMPL planner on a SpaceInformation; ``mode`` is "first" (stop at the first
    solution), "anytime" (RRT*: improve until the time limit or threshold) or "rounds" (BFMT*).
    """

    def __init__(self, name: str, description: str, make: Callable[[ob.SpaceInformation], ob.Planner],
                 mode: str = "first", simplify: bool = False):
        self.name, self.description, self.make, self.mode, self.simplify = name, description, make, mode, simplify

    def plan(self, problem: PlanningProblem) -> PlanResult:
        t0 = time.perf_counter()
        deadline = Deadline(problem.time_limit_s)
        seed_ompl(problem.seed)
        op = OmplProblem(problem)
        run = {"first": self._first, "anytime": self._anytime, "rounds": self._rounds}[self.mode]
        path, stats = run(op, problem, deadline)
        stats.update(op.counts())
        stats["time_limit_reached"] = deadline.reached
        return PlanResult(path, len(path) > 0, time.perf_counter() - t0, stats)

    # --- the three ways of running ----------------------------------------------------------------
    def _start(self, op: OmplProblem, **settings) -> tuple[ob.Planner, ob.ProblemDefinition]:
        pdef = op.definition()
        planner = self.make(op.si)
        for key, value in settings.items():
            getattr(planner, key)(value)
        planner.setProblemDefinition(pdef)
        planner.setup()
        return planner, pdef

    def _first(self, op, problem, deadline):
        planner, pdef = self._start(op)
        status = planner.solve(deadline.condition())
        if not pdef.hasExactSolution():
            return _none(op), {"status": status.asString()}
        path = pdef.getSolutionPath()
        if self.simplify:
            og.PathSimplifier(op.si, pdef.getGoal()).reduceVertices(path)
        return op.to_array(path), {"status": status.asString(), "simplified": self.simplify}

    def _anytime(self, op, problem, deadline):
        planner, pdef = self._start(op)
        threshold = problem.cost_threshold_m
        if threshold is None:
            status = planner.solve(deadline.condition())
            met = None
        else:
            met, last, status = False, None, None
            while not met and not deadline.passed():
                status = planner.solve(deadline.condition(SLICE_ITERATIONS))
                if pdef.hasExactSolution() and pdef.getSolutionPath().length() != last:
                    last = pdef.getSolutionPath().length()
                    met = _ee(problem, op.to_array(pdef.getSolutionPath())) <= threshold
        stats = {"status": status.asString() if status is not None else "not run",
                 "iterations": planner.numIterations(), "threshold_met": met}
        if not pdef.hasExactSolution():
            return _none(op), stats
        return op.to_array(pdef.getSolutionPath()), stats

    def _rounds(self, op, problem, deadline):
        threshold = problem.cost_threshold_m
        best, best_ee, samples, rounds, status = _none(op), math.inf, BFMT_SAMPLES // 2, 0, None
        while not deadline.passed():
            samples *= 2
            planner, pdef = self._start(op, setNumSamples=samples)
            status = planner.solve(deadline.condition())
            rounds += 1
            if pdef.hasExactSolution():
                path = op.to_array(pdef.getSolutionPath())
                ee = _ee(problem, path)
                if ee < best_ee:
                    best, best_ee = path, ee
            if threshold is None or best_ee <= threshold:
                break
        met = None if threshold is None else bool(best_ee <= threshold)
        return best, {"status": status.asString() if status is not None else "not run", "rounds": rounds,
                      "samples": samples, "threshold_met": met}


def _none(op: OmplProblem) -> np.ndarray:
    return np.zeros((0, op.dof))


def _ee(problem: PlanningProblem, path: np.ndarray) -> float:
    return ee_path_length(problem.robot, path, validation_resolution(problem))


# --- entry points --------------------------------------------------------------------------------------
def rrt() -> OmplPlanner:
    return OmplPlanner("rrt", "RRT (OMPL): the raw first solution, not simplified (the paper's baseline)", og.RRT)


def rrtstar() -> OmplPlanner:
    return OmplPlanner("rrtstar", "RRT* (OMPL): improves joint-space length until the time limit or the "
                       "EE cost threshold", og.RRTstar, mode="anytime")


def bfmt() -> OmplPlanner:
    return OmplPlanner("bfmt", "BFMT* (OMPL): bidirectional FMT*, rerun with doubled samples until the "
                       "EE cost threshold or the time limit", og.BFMT, mode="rounds")


def rrtconnect() -> OmplPlanner:
    return OmplPlanner("rrtconnect", "RRT-Connect (OMPL): bidirectional RRT, first solution with redundant "
                       "waypoints removed", og.RRTConnect, simplify=True)
