"""What importing costs: the library layer and a classical plan stay free of the heavy modules."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest
from conftest import ROOT, STATIC

HEAVY = ("torch", "matplotlib")


def imported(code: str) -> tuple[subprocess.CompletedProcess, set[str]]:
    """Run ``code`` in a fresh interpreter with -X importtime; the top-level names of what it imported."""
    run = subprocess.run([sys.executable, "-X", "importtime", "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120)
    names = {m.group(1).split(".")[0] for m in re.finditer(r"^import time:\s+\d+ \|\s+\d+ \|\s+(\S+)$", run.stderr,
                                                           re.MULTILINE)}
    return run, names


def test_the_library_layer_imports_no_heavy_module():
    run, names = imported("import hrcplan.workspace, hrcplan.robot, hrcplan.collision, hrcplan.planning, "
                          "hrcplan.scene, hrcplan.human.arm, hrcplan.human.motions")
    assert run.returncode == 0, run.stderr[-2000:]
    assert "numpy" in names  # the parse of -X importtime works
    assert not names & {*HEAVY, "typer", "click"}, names & {*HEAVY, "typer", "click"}


@pytest.mark.parametrize("planner", ["rrtconnect", "graph"])
def test_a_plan_imports_no_torch(planner):
    """Classical planners need no torch, and the graph planner plans with its NumPy forward pass."""
    code = (f"import sys; sys.argv = ['hrcplan', 'plan', {str(STATIC[0])!r}, '--planner', {planner!r}]; "
            "from hrcplan.cli import main; main()")
    run, names = imported(code)
    assert run.returncode == 0, run.stderr[-2000:]
    assert '"success": true' in run.stdout
    if planner == "graph":
        assert '"network_calls": 0' not in run.stdout  # the network did plan
    else:
        assert "ompl" in names
    assert not names & set(HEAVY), names & set(HEAVY)
