"""The wheel is complete: built, installed into a fresh venv (dependencies taken from this one) and
run from outside the source tree, `hrcplan compare --scenarios 1` finds the shipped workspaces and
planners' data as package data."""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
from pathlib import Path

from conftest import ROOT

SOURCES = ("hrcplan", "plugins", "workspaces", "pyproject.toml", "README.md")


def run(*args, **kw):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True, timeout=300, **kw)


def test_an_installed_wheel_compares_the_shipped_workspaces(tmp_path):
    tree = tmp_path / "src"  # a copy, so that the build leaves nothing in the checkout
    tree.mkdir()
    for name in SOURCES:
        if (ROOT / name).is_dir():
            shutil.copytree(ROOT / name, tree / name, symlinks=True, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(ROOT / name, tree / name)
    built = run(sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w",
                tmp_path / "dist", tree)
    assert built.returncode == 0, built.stderr
    wheel = next((tmp_path / "dist").glob("hrcplan-*.whl"))

    venv = tmp_path / "venv"
    assert run(sys.executable, "-m", "venv", "--without-pip", venv).returncode == 0
    fresh_site = next(venv.glob("lib/python*/site-packages"))
    base = Path(site.getsitepackages()[0])
    (fresh_site / "base.pth").write_text(f"{base}\n")  # this venv's dependencies, not its hrcplan
    for pth in base.glob("*.pth"):
        if not pth.name.startswith("__editable__"):
            shutil.copy2(pth, fresh_site / pth.name)  # e.g. cmeel's, which puts Pinocchio and Coal on the path
    installed = run(sys.executable, "-m", "pip", "--python", venv / "bin" / "python", "install", "-q",
                    "--no-deps", "--no-index", wheel)
    assert installed.returncode == 0, installed.stderr

    outside = tmp_path / "elsewhere"
    outside.mkdir()
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    env.pop("PYTHONPATH", None)
    where = run(venv / "bin" / "python", "-c", "import hrcplan, hrcplan_gnn; print(hrcplan.__file__, "
                "hrcplan_gnn.__file__)", cwd=outside, env=env)
    assert where.returncode == 0 and str(ROOT) not in where.stdout and str(fresh_site) in where.stdout, where
    result = run(venv / "bin" / "hrcplan", "compare", "--scenarios", "1", "--time-limit", "2", cwd=outside, env=env)
    assert result.returncode == 0, result.stderr[-2000:]
    doc = json.loads(result.stdout)
    assert len(doc["workspaces"]) == 12 and doc["runs"] == 12 * len(doc["planners"])
    assert "graph" in doc["planners"] and doc["planners"]["graph"]["successes"] > 0  # its weights shipped too
