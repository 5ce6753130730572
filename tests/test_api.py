"""The Python API: the README's example runs as written, and `import hrcplan` stays light."""

from __future__ import annotations

import re
import subprocess
import sys

import numpy as np
from conftest import DISASSEMBLY, ROOT

import hrcplan


def readme_python_blocks() -> list[str]:
    text = (ROOT / "README.md").read_text()
    section = text.split("## Python API", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```python\n(.*?)```", section, flags=re.S)


def test_the_readme_example_runs_as_written(monkeypatch, capsys):
    blocks = readme_python_blocks()
    assert len(blocks) == 1 and "hrcplan.plan(" in blocks[0] and "hrcplan.predict(" in blocks[0]
    monkeypatch.chdir(ROOT)
    exec(compile(blocks[0], "README.md", "exec"), {"__name__": "readme"})
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("(") and lines[0].endswith(" m")
    assert lines[2] == "(5, 50, 3, 3)"
    assert lines[3].startswith("True "), "a plan with the prediction"
    assert "task.goal" in lines[4], "the predicted arm reaches the shipped goal: the horizon is cut there"
    assert lines[5] == "True 2", "the straight line is free without the person"


def test_import_loads_no_torch_typer_or_matplotlib():
    code = "import sys, hrcplan; print(sorted(m for m in ('torch', 'typer', 'matplotlib', 'pinocchio') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_plan_matches_the_cli(cli):
    run = cli("plan", DISASSEMBLY, "--planner", "rrtconnect", "--seed", "2")
    result = hrcplan.plan(str(DISASSEMBLY), planner="rrtconnect", seed=2)
    doc = run.json()
    np.testing.assert_allclose(result.path, np.array(doc["path"]))
    assert result.success == doc["success"] and result.metrics["ee_path_length_m"] == doc["ee_path_length_m"]


def test_an_object_that_is_no_planner_is_one_error():
    import pytest

    with pytest.raises(hrcplan.InputError, match="not a planner"):
        hrcplan.plan(str(DISASSEMBLY), planner=object())


def test_predict_is_deterministic_for_a_seed_and_takes_an_observation():
    from hrcplan.human.motions import observation

    ws = hrcplan.load_workspace(DISASSEMBLY)
    a, b = hrcplan.predict(ws, samples=4, seed=7), hrcplan.predict(ws, samples=4, seed=7)
    np.testing.assert_array_equal(a.joints, b.joints)
    c = hrcplan.predict(observation(ws.human), samples=4, seed=7)
    assert c.joints.shape == a.joints.shape


def test_plan_document_is_the_cli_document_and_writes_the_trajectory(cli, tmp_path):
    """`hrcplan plan` prints what hrcplan.plan(...).document() gives (timings aside), trajectory included."""
    import json

    from hrcplan.io import to_json

    args = ("--planner", "rrtconnect", "--seed", "2", "--no-human")
    run = cli("plan", DISASSEMBLY, *args, "--trajectory", tmp_path / "cli.json", "--rate", "50")
    result = hrcplan.plan(str(DISASSEMBLY), planner="rrtconnect", seed=2, human=False,
                          trajectory=tmp_path / "api.json", rate_hz=50)
    doc = json.loads(to_json(result.document()))
    want = run.json()
    for d in (doc, want):
        d.pop("planning_time_s")
        d["trajectory"].pop("file")
    assert doc == want and doc["trajectory"]["points"] > 2
    written = json.loads((tmp_path / "api.json").read_text())
    assert written["schema"] == "hrcplan.trajectory/1" and written["rate_hz"] == 50
    assert written == json.loads((tmp_path / "cli.json").read_text())
