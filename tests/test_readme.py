"""The README's shell examples run as written (all but the few that take minutes, named below)."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT

# Lines that are not run here, and why: each is covered by its own tests on smaller settings.
SLOW = {"pip install": "installs the package (CI does that itself)",
        "--trials 20": "twenty simulated trials take minutes (tests/test_simulate.py runs one)",
        "--trials 50": "fifty simulated trials take many minutes (tests/test_simulate.py runs one)",
        "--with-prediction": "the graph planner with the predicted arm (tests/test_graph_planner.py)"}


def readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    lines = []
    for block in re.findall(r"```(?:bash|sh)\n(.*?)```", text, flags=re.S):
        lines += [ln.strip() for ln in block.splitlines() if re.search(r"(^|\| )hrcplan ", ln.strip())]
    return lines


def runnable() -> list[str]:
    return [c for c in readme_commands() if not any(k in c for k in SLOW)]


def test_the_readme_has_examples_to_run():
    commands = runnable()
    assert len(commands) >= 8
    assert "cat workspaces/disassembly.yaml | hrcplan validate -" in commands
    assert any(c.startswith("hrcplan view ") for c in commands)


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    """A scratch folder that sees the repository's workspaces/ as the README's commands expect."""
    path = tmp_path_factory.mktemp("readme")
    (path / "workspaces").symlink_to(ROOT / "workspaces")
    return path


def test_each_readme_command_runs_as_written(folder):
    env = dict(os.environ, PATH=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))
    for command in runnable():  # in order: later lines use the files earlier ones write
        run = subprocess.run(["bash", "-o", "pipefail", "-c", command], cwd=folder, env=env,
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, f"{command}\n{run.stderr}"
        out = run.stdout.strip()
        if out and not command.endswith(" -h"):  # every command's stdout is one JSON document naming its schema
            assert json.loads(out)["schema"].startswith("hrcplan."), command
    assert json.loads((folder / "workspace.schema.json").read_text())["schema"] == "hrcplan.schema/1"
    assert (folder / "scene.html").stat().st_size > 1_000_000 and (folder / "t.csv").read_text().count("\n") > 10
