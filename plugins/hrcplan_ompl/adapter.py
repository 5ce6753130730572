"""OMPL 2.x over the shared collision checker: the one place hrcplan meets OMPL's types.

The state space is a RealVectorStateSpace bounded by the robot's joint limits (rad). States are
checked with the problem's :class:`~hrcplan.planning.Validity`; motions are interpolated at the
problem's resolution and checked spread first in batches by ``Validity.motion_valid``.
"""

from __future__ import annotations

import numpy as np
from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from hrcplan.planning import PlanningProblem, Validity

# OMPL logs information to stdout, which carries JSON only; warnings and errors go to stderr.
ou.setLogLevel(ou.LOG_WARN)


def seed_ompl(seed: int) -> None:
    """Seed OMPL's global generator so that every RNG created after this is deterministic.

    OMPL ignores seed 0 and warns when RNGs already exist (they keep their seeds, ours are all made
    afterwards), so the seed is shifted into 1..2**32-1 and the warning silenced.
    """
    level = ou.getLogLevel()
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) % (2**32 - 1) + 1)
    ou.setLogLevel(level)


class BatchMotionValidator(ob.MotionValidator):
    """Straight joint-space motions checked by the problem's validity at ``resolution_rad``, batched."""

    def __init__(self, si: ob.SpaceInformation, validity: Validity, resolution_rad: float, dof: int):
        super().__init__(si)
        self.validity, self.resolution_rad, self.dof = validity, resolution_rad, dof
        self.checked = 0

    def checkMotion(self, s1: ob.State, s2: ob.State) -> bool:
        self.checked += 1
        return self.validity.motion_valid(np.array(s1[0:self.dof]), np.array(s2[0:self.dof]), self.resolution_rad)


class OmplProblem:
    """OMPL's view of a :class:`PlanningProblem`: space information with validity and motion checks."""

    def __init__(self, problem: PlanningProblem):
        self.problem = problem
        self.dof = dof = problem.robot.dof
        space = ob.RealVectorStateSpace(dof)
        bounds = ob.RealVectorBounds(dof)
        for i, (lo, hi) in enumerate(zip(problem.robot.lower, problem.robot.upper)):
            bounds.setLow(i, float(lo))
            bounds.setHigh(i, float(hi))
        space.setBounds(bounds)
        self.space = space
        self.si = ob.SpaceInformation(space)
        self.states_checked = 0
        self.si.setStateValidityChecker(self._state_valid)
        self.motions = BatchMotionValidator(self.si, problem.validity, problem.resolution_rad, dof)
        self.si.setMotionValidator(self.motions)
        self.si.setup()

    def _state_valid(self, state: ob.State) -> bool:
        self.states_checked += 1
        return self.si.satisfiesBounds(state) and self.problem.validity.is_valid(np.array(state[0:self.dof]))

    def state(self, q: np.ndarray) -> ob.State:
        s = self.si.allocState()
        for i, v in enumerate(q):
            s[i] = float(v)
        return s

    def definition(self) -> ob.ProblemDefinition:
        """A fresh problem definition: exact start and goal states, joint-space path-length objective."""
        pdef = ob.ProblemDefinition(self.si)
        pdef.setStartAndGoalStates(self.state(self.problem.start), self.state(self.problem.goal))
        pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(self.si))
        return pdef

    def to_array(self, path: og.PathGeometric) -> np.ndarray:
        """The waypoints of an OMPL path: (L, dof) rad."""
        return np.array([path.getState(i)[0:self.dof] for i in range(path.getStateCount())], dtype=float)

    def counts(self) -> dict[str, int]:
        return {"state_checks": self.states_checked, "motion_checks": self.motions.checked}
