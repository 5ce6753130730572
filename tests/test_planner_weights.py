"""`--planner-weights DIR` hands trained weights to the planners that take them (plan, compare, simulate)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from conftest import DISASSEMBLY, STATIC

from hrcplan import planning
from hrcplan_gnn.planner import shipped_dir


@pytest.fixture
def weights(tmp_path):
    """A copy of the shipped weights somewhere else, as `train planner --out DIR` leaves them."""
    folder = tmp_path / "weights"
    shutil.copytree(shipped_dir(), folder)
    return folder


def test_only_the_graph_planner_takes_weights():
    known = planning.discover()
    assert known["graph"].takes_weights and not known["rrtconnect"].takes_weights


def test_plan_with_copied_weights_plans_as_the_shipped_ones(cli, weights):
    base = cli("plan", DISASSEMBLY, "--planner", "graph", "--no-human", "--seed", "1")
    run = cli("plan", DISASSEMBLY, "--planner", "graph", "--no-human", "--seed", "1", "--planner-weights", weights)
    assert run.code == base.code == 0, run.stderr
    assert run.json()["planner_weights"] == str(weights)
    np.testing.assert_allclose(run.json()["path"], base.json()["path"])


def test_plan_loads_the_given_weights(cli, weights):
    (weights / "model.pt").write_bytes(b"not a checkpoint")
    run = cli("plan", DISASSEMBLY, "--planner", "graph", "--planner-weights", weights)
    assert run.code == 2 and "not a graph-planner checkpoint" in run.stderr and "model.pt" in run.stderr


@pytest.mark.parametrize("planner, problem", [("rrtconnect", "takes no weights"), ("graph", "weights not found")])
def test_weights_a_planner_cannot_use_are_one_line(cli, tmp_path, planner, problem):
    folder = tmp_path / ("missing" if problem == "weights not found" else "")
    run = cli("plan", DISASSEMBLY, "--planner", planner, "--planner-weights", folder)
    assert run.code == 2 and problem in run.stderr and len(run.stderr.strip().splitlines()) == 1


def test_compare_and_simulate_pass_the_weights_on(cli, weights):
    (weights / "model.pt").write_bytes(b"not a checkpoint")
    run = cli("compare", STATIC[0], "--planners", "graph,rrtconnect", "--scenarios", "1", "--planner-weights", weights)
    assert run.code == 2 and "not a graph-planner checkpoint" in run.stderr
    run = cli("simulate", DISASSEMBLY, "--motion", "A", "--cases", "no-human", "--horizon", "1",
              "--planner-weights", weights)
    assert run.code == 2 and "not a graph-planner checkpoint" in run.stderr
    run = cli("compare", STATIC[0], "--planners", "rrt,rrtconnect", "--scenarios", "1", "--planner-weights", weights)
    assert run.code == 2 and "none of the planners rrt, rrtconnect takes weights" in run.stderr
