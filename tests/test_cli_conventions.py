"""CLI conventions: '-' reads a workspace or a motion from standard input; -h is help."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import DISASSEMBLY, STATIC

from hrcplan.human.motions import synthetic_motion
from hrcplan.workspace import load


def test_validate_reads_the_workspace_from_stdin(cli):
    from typer.testing import CliRunner

    from hrcplan.cli import app

    piped = CliRunner().invoke(app, ["validate", "-"], input=DISASSEMBLY.read_text())
    direct = cli("validate", DISASSEMBLY).json()
    assert piped.exit_code == 0, piped.stderr
    doc = json.loads(piped.stdout)
    assert doc["file"] == "-" and {k: v for k, v in doc.items() if k != "file"} == \
        {k: v for k, v in direct.items() if k != "file"}


def test_plan_from_stdin_plans_as_from_the_file(cli):
    from typer.testing import CliRunner

    from hrcplan.cli import app

    args = ["--planner", "rrtconnect", "--seed", "4"]
    piped = CliRunner().invoke(app, ["plan", "-", *args], input=DISASSEMBLY.read_text())
    assert piped.exit_code == 0, piped.stderr
    np.testing.assert_allclose(json.loads(piped.stdout)["path"], cli("plan", DISASSEMBLY, *args).json()["path"])


def test_compare_reads_a_workspace_from_stdin_as_from_the_file(cli):
    from typer.testing import CliRunner

    from hrcplan.cli import app

    args = ["--planners", "rrtconnect", "--scenarios", "1", "--seed", "2"]
    piped = CliRunner().invoke(app, ["compare", "-", *args], input=STATIC[0].read_text())
    assert piped.exit_code == 0, piped.stderr
    doc, direct = json.loads(piped.stdout), cli("compare", STATIC[0], *args).json()
    assert doc["workspaces"] == direct["workspaces"] and doc["runs"] == 1
    assert doc["planners"]["rrtconnect"]["path_length_m"] == direct["planners"]["rrtconnect"]["path_length_m"]


def test_a_bad_workspace_on_stdin_names_stdin_in_one_line():
    from typer.testing import CliRunner

    from hrcplan.cli import app

    run = CliRunner().invoke(app, ["validate", "-"], input="task: {start: [0, 0]}\n")
    assert run.exit_code == 2 and run.stdout == ""
    assert run.stderr.strip() == "hrcplan: error: <stdin>: task.goal (line 1): Field required"


def test_predict_reads_a_motion_from_stdin(cli, tmp_path):
    from typer.testing import CliRunner

    from hrcplan.cli import app

    human = load(DISASSEMBLY).human
    motion = synthetic_motion("B", human, 3, 4.0).reshape(-1, 9)
    text = "\n".join(",".join(f"{v:.6f}" for v in row) for row in motion) + "\n"
    file = tmp_path / "motion.csv"
    file.write_text(text)
    piped = CliRunner().invoke(app, ["predict", "--motion", "-", "--seed", "2"], input=text)
    assert piped.exit_code == 0, piped.stderr
    direct = cli("predict", "--motion", file, "--seed", "2").json()
    doc = json.loads(piped.stdout)
    assert doc["schema"] == "hrcplan.predict/1"
    assert doc["motion"] == "-"
    np.testing.assert_allclose(doc["mean"], direct["mean"])
    np.testing.assert_allclose(doc["std_m"], direct["std_m"])


@pytest.mark.parametrize("args", [[], ["plan"], ["view"], ["train", "planner"], ["dataset"]])
def test_dash_h_is_help(cli, args):
    short, long = cli(*args, "-h"), cli(*args, "--help")
    assert short.code == long.code == 0 and short.stdout == long.stdout and "Usage: hrcplan" in short.stdout


# Every command that prints JSON, run small here, or where a test of its own checks its schema.
QUICK = {
    "schema": ["schema"],
    "validate": ["validate", DISASSEMBLY],
    "check": ["check", DISASSEMBLY],
    "plan": ["plan", DISASSEMBLY, "--planner", "rrtconnect", "--no-human"],
    "planners": ["planners"],
    "predict": ["predict", DISASSEMBLY, "--samples", "2"],
    "build-graph": ["build-graph", DISASSEMBLY],
    "dataset motions": ["dataset", "motions", "--per-kind", "1", "--out", "{tmp}/m.npz"],
    "dataset paths": ["dataset", "paths", "--workspaces", DISASSEMBLY, "--per-workspace", "1", "--oracle-runs", "1",
                      "--human-fraction", "0", "--out", "{tmp}/p.npz"],
}
ELSEWHERE = {"compare": "test_compare.py", "simulate": "test_simulate.py", "view": "test_view.py",
             "train predictor": "test_prediction_cli.py", "eval predictor": "test_prediction_cli.py",
             "train planner": "test_graph_planner.py", "train planner-ranking": "test_gnn_ranking.py",
             "dataset dagger": "test_gnn_ranking.py", "train calibration": "test_conditional_calibration.py"}


def registered_commands() -> set[str]:
    import typer.main

    from hrcplan.cli import app

    root = typer.main.get_command(app)
    return {f"{name} {sub}" if hasattr(cmd, "commands") else name
            for name, cmd in root.commands.items() for sub in (getattr(cmd, "commands", None) or [None])}


def test_every_command_is_checked_for_its_schema():
    assert registered_commands() == set(QUICK) | set(ELSEWHERE)


@pytest.mark.parametrize("name", sorted(ELSEWHERE))
def test_the_commands_tested_elsewhere_have_their_schema_checked_there(name):
    """The file named for a command asserts its schema (hrcplan.NAME/, spaces as dots)."""
    schema = '"hrcplan.' + name.replace(" ", ".") + "/"
    assert schema in (Path(__file__).parent / ELSEWHERE[name]).read_text(), (ELSEWHERE[name], schema)


@pytest.mark.parametrize("name", sorted(QUICK))
def test_every_command_prints_one_json_document_naming_its_schema(cli, tmp_path, name):
    run = cli(*(str(a).format(tmp=tmp_path) for a in QUICK[name]))
    assert run.code == 0, run.stderr
    schema = run.json()["schema"]
    assert schema.startswith("hrcplan.") and schema.endswith("/1"), schema
