"""`hrcplan plan` and `hrcplan planners` through the real typer app: documents, files and exit codes."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import DISASSEMBLY, STATIC
from test_planning import FREE_WORKSPACE

from hrcplan.planning import DEFAULT_PLANNER

KEYS = {"schema", "planner", "success", "validated", "path", "planning_time_s", "ee_path_length_m",
        "joint_path_length_rad", "waypoints", "seed", "stats"}


@pytest.fixture
def free_ws(tmp_path):
    path = tmp_path / "free.yaml"
    path.write_text(FREE_WORKSPACE)
    return path


def test_plan_prints_a_validated_path_and_writes_the_same_file(cli, free_ws, tmp_path):
    out = tmp_path / "out" / "plan.json"
    run = cli("plan", free_ws, "--seed", "3", "--time-limit", "2", "--out", out)
    assert run.code == 0, run.stderr
    doc = run.json()
    assert KEYS <= set(doc) and doc["schema"] == "hrcplan.plan/1"
    assert doc["planner"] == DEFAULT_PLANNER and doc["seed"] == 3
    assert doc["success"] is True and doc["validated"] is True
    path = np.array(doc["path"])
    assert path.shape == (doc["waypoints"], 6) and doc["ee_path_length_m"] > 0
    assert json.loads(out.read_text()) == doc


def test_plan_with_the_person_and_without(cli):
    for extra in ((), ("--no-human",)):
        run = cli("plan", DISASSEMBLY, "--planner", "rrtconnect", "--time-limit", "3", *extra)
        assert run.code == 0, run.stderr
        assert run.json()["success"] is True


def test_no_path_exits_1_and_still_prints_the_document(cli):
    run = cli("plan", STATIC[0], "--planner", "bfmt", "--time-limit", "0.0001")
    assert run.code == 1
    doc = run.json()
    assert doc["success"] is False and doc["path"] == [] and doc["ee_path_length_m"] is None


def test_planners_lists_the_ompl_plugins(cli):
    run = cli("planners")
    assert run.code == 0
    doc = run.json()
    assert doc["schema"] == "hrcplan.planners/1"
    rows = {r["name"]: r for r in doc["planners"]}
    assert {"rrt", "rrtstar", "bfmt", "rrtconnect"} <= set(rows)
    assert set(rows["rrt"]) == {"name", "distribution", "version", "description"}


def one_line_error(run, *words):
    lines = run.stderr.strip().splitlines()
    return run.code == 2 and len(lines) == 1 and all(w in lines[0] for w in words) and run.stdout == ""


def test_unknown_planner_exits_2_listing_the_known(cli, free_ws):
    assert one_line_error(cli("plan", free_ws, "--planner", "nope"), "nope", "rrtconnect", "bfmt")


@pytest.mark.parametrize("limit", ["0", "-1"])
def test_nonpositive_time_limit_exits_2(cli, free_ws, limit):
    assert one_line_error(cli("plan", free_ws, "--time-limit", limit), "--time-limit")


def test_start_in_collision_exits_2_naming_the_pair(cli, tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text(FREE_WORKSPACE.replace("start: [0.431, -1.26, 1.549, -1.859, -1.571, -1.14]",
                                          "start: [0, 0, 0, 0, 0, 0]"))
    assert one_line_error(cli("plan", bad), "task.start", "workstation")


def test_plan_queries_gives_one_result_per_line_equal_to_single_plans(cli, tmp_path):
    import json as _json

    from conftest import STATIC

    lines = [{"workspace": str(STATIC[0]), "planner": "rrtconnect", "seed": 1},
             {"workspace": str(STATIC[1]), "planner": "rrt", "seed": 2, "time_limit_s": 5.0},
             {"workspace": str(STATIC[0]), "planner": "rrtconnect", "seed": 4, "human": "none"}]
    file = tmp_path / "q.jsonl"
    file.write_text("".join(_json.dumps(q) + "\n" for q in lines))
    run = cli("plan", "--queries", file)
    assert run.code == 0, run.stderr
    docs = [_json.loads(line) for line in run.stdout.splitlines()]
    assert [d["line"] for d in docs] == [1, 2, 3] and all(d["schema"] == "hrcplan.plan/1" for d in docs)
    for q, doc in zip(lines, docs):
        single = cli("plan", q["workspace"], "--planner", q["planner"], "--seed", str(q["seed"])).json()
        assert doc["path"] == single["path"] and doc["ee_path_length_m"] == single["ee_path_length_m"]


def test_a_bad_query_line_is_one_error_and_nothing_is_planned(cli, tmp_path):
    from conftest import STATIC

    file = tmp_path / "q.jsonl"
    file.write_text(f'{{"workspace": "{STATIC[0]}"}}\n{{"workspace": "{STATIC[0]}", "seed": -1}}\n')
    run = cli("plan", "--queries", file)
    assert run.code == 2 and run.stdout == ""
    assert "q.jsonl: seed (line 2)" in run.stderr and len(run.stderr.strip().splitlines()) == 1


def test_plan_queries_on_a_terminal_keeps_stdout_json_and_shows_progress(tmp_path):
    """With stderr a terminal the progress bar draws there; the JSON lines still go to stdout."""
    import json as _json
    import os
    import pty
    import subprocess
    import sys
    import threading
    from pathlib import Path

    from conftest import STATIC

    file = tmp_path / "q.jsonl"
    file.write_text("".join(_json.dumps({"workspace": str(STATIC[0]), "planner": "rrtconnect", "seed": s}) + "\n"
                            for s in (1, 2)))
    leader, follower = pty.openpty()
    shown = bytearray()

    def read_terminal():
        while True:
            try:
                chunk = os.read(leader, 65536)
            except OSError:  # the terminal closed
                return
            if not chunk:
                return
            shown.extend(chunk)

    reader = threading.Thread(target=read_terminal, daemon=True)
    reader.start()
    hrcplan = Path(sys.executable).parent / "hrcplan"
    run = subprocess.run([str(hrcplan), "plan", "--queries", str(file)], stdout=subprocess.PIPE, stderr=follower,
                         text=True, timeout=300, env={**os.environ, "COLUMNS": "100"})
    os.close(follower)
    reader.join(10)
    os.close(leader)
    assert run.returncode == 0
    docs = [_json.loads(line) for line in run.stdout.splitlines()]
    assert [d["line"] for d in docs] == [1, 2] and all(d["schema"] == "hrcplan.plan/1" for d in docs)
    assert b"2/2" in shown and b"queries" in shown and b'"schema"' not in shown
