"""CLI conventions: '-' reads a workspace or a motion from standard input; -h is help."""

from __future__ import annotations

import json

import numpy as np
import pytest
from conftest import DISASSEMBLY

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
