"""hrcplan.experiments.harness: the +10 % rule, the run row, a crashing planner as a failed run."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import STATIC

from hrcplan.collision import CollisionChecker
from hrcplan.experiments import compare as cmp
from hrcplan.experiments import harness
from hrcplan.planning import get_planner
from hrcplan.robot import load_robot

Q0 = np.array([0.0, -1.2, 1.2, -1.5, -1.5, 0.0])
Q1 = np.array([1.2, -1.0, 0.9, -1.4, -1.5, 0.6])


class Crashing:
    name, description = "crashing", "raises like a network given the wrong input size"

    def plan(self, problem):
        raise RuntimeError("mat1 and mat2 shapes cannot be multiplied (1x82 and 76x64)\n  a traceback line")


@pytest.fixture(scope="module")
def checker():
    return CollisionChecker(load_robot(), threads=1)


def test_the_reference_runs_first_and_sets_the_threshold(checker):
    rule = harness.ThresholdRule(reference="rrtconnect", factor=1.1, planners=("rrtstar",))
    planners = {n: get_planner(n) for n in ("rrtstar", "rrt", "rrtconnect")}
    runs = harness.run_scenario(["rrtstar", "rrt", "rrtconnect"], planners.__getitem__, checker, Q0, Q1, 5.0, 0,
                                0.05, rule)
    assert [r.planner for r in runs] == ["rrtconnect", "rrtstar", "rrt"]
    ref = runs[0].outcome
    assert ref.success
    assert runs[1].cost_threshold_m == pytest.approx(1.1 * ref.ee_path_length_m)
    assert runs[2].cost_threshold_m is None and runs[2].fields()["threshold_met"] is None
    assert runs[1].fields()["threshold_met"] == (runs[1].outcome.ee_path_length_m <= runs[1].cost_threshold_m)


def test_a_crash_is_a_failed_run_with_its_message_and_the_others_still_run(checker):
    planners = {"crashing": Crashing(), "rrtconnect": get_planner("rrtconnect")}
    rule = harness.ThresholdRule(reference="crashing", planners=("rrtconnect",))
    runs = harness.run_scenario(["rrtconnect", "crashing"], planners.__getitem__, checker, Q0, Q1, 5.0, 0, 0.05, rule)
    crash = runs[0].fields()
    assert crash["planner"] == "crashing" and crash["success"] is False and crash["waypoints"] == 0
    assert crash["validation_error"] == ("planner crashed: RuntimeError: mat1 and mat2 shapes cannot be "
                                         "multiplied (1x82 and 76x64)")
    assert runs[1].outcome.success and runs[1].cost_threshold_m is None  # the reference failed: no threshold


def test_compare_goes_on_past_a_crashing_planner(monkeypatch):
    real = cmp._planner
    monkeypatch.setattr(cmp, "_planner", lambda name: Crashing() if name == "rrt" else real(name))
    settings = cmp.CompareSettings(("rrt", "rrtconnect"), 2, 0, 3.0, reference="rrtconnect")
    result = cmp.compare(cmp.load_workspaces([STATIC[0]]), settings)
    summary = cmp.summarize(result)
    assert summary["planners"]["rrt"]["runs"] == 2 and summary["planners"]["rrt"]["successes"] == 0
    assert summary["planners"]["rrtconnect"]["successes"] == 2
    assert all("RuntimeError" in r["validation_error"] for r in result.rows if r["planner"] == "rrt")


def test_scenario_seeds_depend_on_the_workspace_name_only():
    assert harness.scenario_seed(0, "a") == harness.scenario_seed(0, "a")
    assert len({harness.scenario_seed(0, "a"), harness.scenario_seed(0, "b"), harness.scenario_seed(1, "a"),
                harness.scenario_seed(0, "a", 1)}) == 4


def test_the_static_workspaces_ship_as_package_data():
    assert [p.name for p in harness.shipped_workspaces("static")] == [p.name for p in STATIC]
