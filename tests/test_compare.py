"""`hrcplan compare` and hrcplan.experiments.compare: table, summary, determinism, resume, threshold, OMPL db."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import STATIC

from hrcplan.errors import InputError
from hrcplan.experiments import compare as cmp
from hrcplan.planning import PlanResult

TWO = [str(p) for p in STATIC[:2]]
# a generous limit: outcomes must not hinge on the machine's load (RRT and RRT* here need well under 1 s)
SMALL = ["--scenarios", "2", "--planners", "rrtconnect,rrt,rrtstar", "--time-limit", "3", "--reference", "rrtconnect"]
SUMMARY_KEYS = {"runs", "successes", "success_rate", "path_length_m", "planning_time_s"}


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """One serial compare of 2 scenarios x 2 static workspaces x 3 planners with every output file."""
    from typer.testing import CliRunner

    from hrcplan.cli import app

    out = tmp_path_factory.mktemp("compare")
    files = {"jsonl": out / "runs.jsonl", "db": out / "runs.db", "plot": out / "box.png"}
    args = [*TWO, *SMALL, "--paper"] + [a for k, v in files.items() for a in (f"--{k}", str(v))]
    result = CliRunner().invoke(app, ["compare", *args])
    return result, files


def outcomes(summary_or_rows):
    """What must not change with the seed fixed: per run key, success and EE length (rounded)."""
    return {r["key"]: (r["success"], None if r["ee_path_length_m"] is None else round(r["ee_path_length_m"], 9))
            for r in summary_or_rows}


def rows_of(path):
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_prints_the_table_and_the_summary(small):
    result, files = small
    assert result.exit_code == 0, result.stderr
    doc = json.loads(result.stdout)
    assert doc["schema"] == "hrcplan.compare/1" and doc["runs"] == 12
    assert list(doc["planners"]) == ["rrtconnect", "rrt", "rrtstar"]
    for p in doc["planners"].values():
        assert SUMMARY_KEYS <= set(p) and p["runs"] == 4
        assert set(p["path_length_m"]) == {"mean", "std", "median"} == set(p["planning_time_s"])
    assert doc["planners"]["rrtconnect"]["successes"] == 4  # the reference: every scenario is solvable
    for words in ("Path length (m)", "Planning time (s)", "Success rate", "RRT-Connect", "RRT*(±10%)",
                  "1.695 ± 0.725", "93.5%"):
        assert words in result.stderr
    assert doc["paper"]["graph"]["success_rate"] == 0.881


def test_every_run_is_a_jsonl_row_and_in_the_ompl_database(small):
    _, files = small
    rows = rows_of(files["jsonl"])
    assert len(rows) == len({r["key"] for r in rows}) == 12
    with sqlite3.connect(files["db"]) as db:
        names = {n for (n,) in db.execute("SELECT name FROM sqlite_master WHERE type IN ('table', 'view')")}
        assert {"experiments", "plannerConfigs", "runs", "progress", "enums", "bestPlannerConfigs",
                "bestPlannerConfigsPerExperiment"} <= names
        count = lambda table: db.execute(f"SELECT count(*) FROM {table}").fetchone()[0]  # noqa: E731
        assert (count("experiments"), count("plannerConfigs"), count("runs")) == (2, 3, 12)
        solved = dict(db.execute("SELECT run_key, solved FROM runs"))
        assert solved == {r["key"]: int(r["success"]) for r in rows}
        assert db.execute("SELECT runcount, timelimit FROM experiments").fetchall() == [(2, 3.0), (2, 3.0)]
        assert count("bestPlannerConfigs") == 3
    assert files["plot"].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_same_seed_gives_the_same_outcomes_on_two_workers(small, cli, tmp_path):
    _, files = small
    run = cli("compare", *TWO, *SMALL, "--workers", "2", "--jsonl", tmp_path / "again.jsonl")
    assert run.code == 0, run.stderr
    assert outcomes(rows_of(tmp_path / "again.jsonl")) == outcomes(rows_of(files["jsonl"]))
    first = json.loads(small[0].stdout)["planners"]
    for name, p in run.json()["planners"].items():
        assert (p["successes"], p["path_length_m"]) == (first[name]["successes"], first[name]["path_length_m"])


def test_a_killed_run_resumes_with_every_run_exactly_once(cli, tmp_path):
    jsonl = tmp_path / "runs.jsonl"
    args = ["compare", *TWO, "--scenarios", "3", "--planners", "rrtconnect,rrtstar", "--time-limit", "0.5",
            "--jsonl", str(jsonl)]  # no reference: RRT* plans to the time limit, so a task takes >= 0.5 s
    proc = subprocess.Popen([sys.executable, "-c", "from hrcplan.cli import main; main()", *args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 60
        while not (jsonl.exists() and jsonl.read_text().count("\n") >= 2) and time.time() < deadline:
            time.sleep(0.05)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    before = jsonl.read_text().count("\n")
    assert 2 <= before < 12, "the run should be killed midway"
    with jsonl.open("a") as f:  # a kill in the middle of a write leaves half a line
        f.write('{"schema": "hrcplan.compare.run/1", "key": "static_0')
    run = cli(*args, "--resume")
    assert run.code == 0, run.stderr
    rows = rows_of(jsonl)
    keys = [r["key"] for r in rows]
    assert len(keys) == len(set(keys)) == 12
    assert run.json()["resumed_runs"] == before and run.json()["runs"] == 12


def test_a_truncated_last_line_is_dropped_and_a_bad_middle_line_is_an_error(tmp_path):
    path = tmp_path / "runs.jsonl"
    path.write_text('{"key": "a"}\n{"key": "b"}\n{"key": "c", "x": [1, ')
    assert set(cmp.read_runs(path)) == {"a", "b"}
    assert path.read_text() == '{"key": "a"}\n{"key": "b"}\n'
    path.write_text('{"key": "a"}\nnot json\n{"key": "b"}\n')
    with pytest.raises(InputError, match="line 2"):
        cmp.read_runs(path)


def _tasks(planners, reference="rrtconnect", done=None, scenarios=1):
    settings = cmp.CompareSettings(planners, scenarios, seed=3, time_limit_s=2.0, reference=reference)
    return cmp.make_tasks(cmp.load_workspaces([STATIC[0]]), settings, done or {})


def test_rrtstar_and_bfmt_get_110_percent_of_the_reference_length():
    (task,) = _tasks(("rrt", "rrtstar", "rrtconnect"))
    assert task.planners == ("rrtconnect", "rrt", "rrtstar")  # the reference runs first
    rows = {r["planner"]: r for r in cmp.run_task(task)}
    ref = rows["rrtconnect"]
    assert ref["success"] and rows["rrt"]["cost_threshold_m"] is None and ref["cost_threshold_m"] is None
    assert rows["rrtstar"]["cost_threshold_m"] == pytest.approx(1.1 * ref["ee_path_length_m"])
    if rows["rrtstar"]["threshold_met"]:
        assert rows["rrtstar"]["ee_path_length_m"] <= rows["rrtstar"]["cost_threshold_m"]


def test_resume_refuses_rows_made_with_another_time_limit(cli, tmp_path):
    jsonl = tmp_path / "runs.jsonl"
    args = ["compare", TWO[0], "--scenarios", "1", "--planners", "rrtconnect", "--reference", "rrtconnect",
            "--jsonl", str(jsonl)]
    assert cli(*args, "--time-limit", "1").code == 0
    run = cli(*args, "--time-limit", "5", "--resume")
    assert run.code == 2 and str(jsonl) in run.stderr and "--resume" in run.stderr and "time limit" in run.stderr
    assert cli(*args, "--time-limit", "1", "--resume").json()["resumed_runs"] == 1


def test_a_resumed_reference_still_sets_the_threshold():
    (task,) = _tasks(("rrtconnect", "bfmt"))
    key = cmp.run_key(task.workspace, 3, 0, "rrtconnect")
    (resumed,) = _tasks(("rrtconnect", "bfmt"), done={key: {"success": True, "ee_path_length_m": 2.0}})
    assert resumed.planners == ("bfmt",) and resumed.reference_length_m == 2.0
    assert resumed.start == task.start and resumed.seed == task.seed


class Fails:
    name, description = "fails", "finds nothing"

    def plan(self, problem):
        return PlanResult(np.zeros((0, problem.robot.dof)), False, 0.0)


def test_without_a_successful_reference_there_is_no_threshold(monkeypatch):
    real = cmp._planner
    monkeypatch.setattr(cmp, "_planner", lambda name: Fails() if name == "rrtconnect" else real(name))
    (task,) = _tasks(("rrtconnect", "bfmt"))
    rows = {r["planner"]: r for r in cmp.run_task(task)}
    assert not rows["rrtconnect"]["success"] and rows["bfmt"]["cost_threshold_m"] is None
    (task,) = _tasks(("rrt", "bfmt"), reference="graph")  # the reference is not compared
    assert all(r["cost_threshold_m"] is None for r in cmp.run_task(task))


def one_line_error(run, *words):
    lines = run.stderr.strip().splitlines()
    return run.code == 2 and len(lines) == 1 and all(w in lines[0] for w in words) and run.stdout == ""


@pytest.mark.parametrize("args, words", [
    (["--planners", "rrt,nope"], ["--planners", "nope", "rrtconnect"]),
    (["--scenarios", "0"], ["--scenarios"]),
    (["--time-limit", "0"], ["--time-limit"]),
    (["--resume"], ["--resume", "--jsonl"]),
    (["--executor", "dask"], ["--executor"]),
])
def test_bad_options_exit_2_with_one_line(cli, args, words):
    assert one_line_error(cli("compare", TWO[0], "--scenarios", "1", "--planners", "rrt", *args), *words)


def test_a_bad_workspace_file_exits_2_naming_it(cli, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n")
    assert one_line_error(cli("compare", bad, "--scenarios", "1", "--planners", "rrt"), str(bad))


def test_the_graph_planner_is_the_reference_by_default(monkeypatch, tmp_path):
    """With throwaway untrained weights (it is complete through its OMPL fallback), so no shipped weights needed."""
    import torch
    from hrcplan_gnn.model import GNNConfig, GraphPlannerNet
    from hrcplan_gnn.planner import GraphPlanner
    from hrcplan_gnn.training import save

    torch.manual_seed(0)
    weights = save(GraphPlannerNet(GNNConfig(hidden=16, layers=2)), tmp_path, {})
    real = cmp._planner
    monkeypatch.setattr(cmp, "_planner", lambda name: GraphPlanner(weights) if name == "graph" else real(name))
    (task,) = _tasks(("rrtstar", "graph"), reference=cmp.CompareSettings.reference)
    rows = {r["planner"]: r for r in cmp.run_task(task)}
    assert rows["graph"]["success"], rows["graph"]["validation_error"]
    assert rows["rrtstar"]["cost_threshold_m"] == pytest.approx(1.1 * rows["graph"]["ee_path_length_m"])
    json.dumps(rows["graph"]["stats"])  # the planner's stats go into the JSONL rows as they are


def test_the_graph_row_with_the_shipped_weights(cli):
    run = cli("compare", TWO[0], "--scenarios", "1", "--planners", "graph,rrtstar", "--time-limit", "2")
    assert run.code == 0, run.stderr
    assert run.json()["planners"]["graph"]["runs"] == 1 and "Graph Planner" in run.stderr
