"""benchmarks/graph_planner_failures.py: the per-iteration records of a neural phase."""

import importlib.util
from pathlib import Path

import numpy as np

from conftest import STATIC
from hrcplan import workspace as wsmod
from hrcplan.collision import CollisionChecker
from hrcplan.robot import load_robot
from hrcplan.scenarios import scenarios
from hrcplan_gnn.planner import GraphPlanner

SPEC = importlib.util.spec_from_file_location(
    "graph_planner_failures", Path(__file__).resolve().parents[1] / "benchmarks" / "graph_planner_failures.py")
failures = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(failures)


def test_the_straight_proposer_s_own_step_is_recorded_as_the_straight_step():
    """With the straight proposer, the recorded proposer step is the straight step: same validity and
    progress at every iteration; the network's differs from it somewhere."""
    ws = wsmod.load(STATIC[0])
    robot = load_robot()
    checker = CollisionChecker(robot, ws.obstacles, threads=1)
    start, goal = scenarios(checker, 1, 3, detour=True)[0]
    straight = failures.observe_query(GraphPlanner(proposer="straight"), robot, checker, ws.obstacles, None,
                                      start, goal, 1, 5.0, 0.02)
    rows = straight["rows"]
    assert rows and all(r["top_valid"] == r["straight_valid"] for r in rows)
    assert np.allclose([r["top_progress"] for r in rows], [r["straight_progress"] for r in rows])
    assert len(straight["taken"]) == len(rows)
    network = failures.observe_query(GraphPlanner(), robot, checker, ws.obstacles, None, start, goal, 1, 5.0, 0.02)
    assert not np.allclose([r["top_progress"] for r in network["rows"]], [r["straight_progress"] for r in network["rows"]])
    out = failures.summary([straight, network])
    assert out["branch_iterations"] == len(rows) + len(network["rows"])
