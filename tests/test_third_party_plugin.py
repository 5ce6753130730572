"""A planner from another distribution (tests/fixtures/thirdparty_straight) found and used like the built-in ones.

The fixture package is "installed" without network or pip: its module is copied into a site folder
beside a ``*.dist-info`` holding the METADATA and entry_points.txt an installer would write from its
pyproject.toml. A fresh ``hrcplan`` process with that folder on PYTHONPATH discovers it.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from conftest import FIXTURES
from test_planning import FREE_WORKSPACE

PACKAGE = FIXTURES / "thirdparty_straight"
HRCPLAN = [sys.executable, "-c", "from hrcplan.cli import main; main()"]


def install(package: Path, site: Path) -> dict:
    """Copy ``package``'s modules into ``site`` with the dist-info an installer writes; returns [project]."""
    project = tomllib.loads((package / "pyproject.toml").read_text())["project"]
    for module in package.iterdir():
        if (module / "__init__.py").is_file():
            shutil.copytree(module, site / module.name, ignore=shutil.ignore_patterns("__pycache__"))
    info = site / f"{project['name'].replace('-', '_')}-{project['version']}.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {project['name']}\nVersion: {project['version']}\n"
                                   f"Summary: {project['description']}\n")
    groups = project["entry-points"]
    (info / "entry_points.txt").write_text("".join(
        f"[{group}]\n" + "".join(f"{name} = {target}\n" for name, target in eps.items()) + "\n"
        for group, eps in groups.items()))
    return project


@pytest.fixture(scope="module")
def site(tmp_path_factory):
    site = tmp_path_factory.mktemp("site")
    install(PACKAGE, site)
    return site


def hrcplan(site: Path, *args) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(site), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run(HRCPLAN + [str(a) for a in args], capture_output=True, text=True, env=env, timeout=120)


def test_planners_lists_the_third_party_planner(site):
    run = hrcplan(site, "planners")
    assert run.returncode == 0, run.stderr
    rows = {r["name"]: r for r in json.loads(run.stdout)["planners"]}
    assert rows["straight"]["distribution"] == "hrcplan-straight" and rows["straight"]["version"] == "0.3.1"
    assert rows["straight"]["description"].startswith("Straight line (third party)")
    assert "rrtconnect" in rows


def test_plan_uses_the_third_party_planner_and_validates_it(site, tmp_path):
    ws = tmp_path / "free.yaml"
    ws.write_text(FREE_WORKSPACE)
    run = hrcplan(site, "plan", ws, "--planner", "straight")
    assert run.returncode == 0, run.stderr
    doc = json.loads(run.stdout)
    assert doc["planner"] == "straight" and doc["success"] and doc["validated"] and doc["waypoints"] == 2
    assert doc["stats"] == {"checked": True}


def test_without_the_package_the_planner_is_unknown(tmp_path):
    run = hrcplan(tmp_path, "plan", tmp_path / "any.yaml", "--planner", "straight")
    assert run.returncode == 2 and "unknown planner 'straight'" in run.stderr
