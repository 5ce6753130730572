"""The core commands through the real typer app: --version, check."""

from __future__ import annotations

from conftest import DISASSEMBLY

import hrcplan


def test_version(cli):
    run = cli("--version")
    assert run.code == 0 and hrcplan.__version__ in run.stdout


def test_check_defaults_to_the_start(cli):
    run = cli("check", DISASSEMBLY)
    assert run.code == 0, run.stderr
    doc = run.json()
    assert doc["schema"] == "hrcplan.check/1"
    assert doc["in_collision"] is False and doc["pairs"] == []
    assert doc["clearance_m"] > 0


def test_check_reports_the_colliding_pair(cli):
    run = cli("check", DISASSEMBLY, "--q", "0,0,0,0,0,0")
    doc = run.json()
    assert doc["in_collision"] is True
    assert ["wrist_2_link_0", "workstation"] in doc["pairs"]
    assert doc["clearance_m"] < 0


def test_check_bad_q_is_one_line(cli):
    for q in ("1,2", "a,b,c,d,e,f", "0,0,9,0,0,0"):
        run = cli("check", DISASSEMBLY, "--q", q)
        assert run.code == 2 and len(run.stderr.strip().splitlines()) == 1 and "--q" in run.stderr


def test_check_reports_world_and_self_clearance_apart(cli):
    """The world clearance is to obstacles or the person, never a self pair; self-clearance is apart."""
    from hrcplan import workspace
    from hrcplan.scene import load_scene

    doc = cli("check", DISASSEMBLY).json()
    scene = load_scene(workspace.load(DISASSEMBLY))
    robot_links = {go.name for go in scene.robot.collision_model.geometryObjects}
    a, b = doc["closest_pair"]
    assert a in robot_links and b not in robot_links
    s1, s2 = doc["closest_self_pair"]
    assert s1 in robot_links and s2 in robot_links
    d = scene.checker.distances(scene.start)
    world = [d[i] for i, (_, other) in enumerate(scene.checker.pair_names) if other not in robot_links]
    own = [d[i] for i, (_, other) in enumerate(scene.checker.pair_names) if other in robot_links]
    assert doc["clearance_m"] == min(world) and doc["self_clearance_m"] == min(own)
