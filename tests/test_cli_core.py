"""The core commands through the real typer app: --version, check."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DISASSEMBLY

import hrcplan
from hrcplan import workspace
from hrcplan.collision import CollisionChecker
from hrcplan.errors import InputError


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


# --- soundness of the core's path validation (issue 11) ------------------------------------------

class ClaimsTheStraightLine:
    """A planner that returns start -> goal and says it succeeded, whatever lies between."""

    name, description = "claims", "the straight line, unchecked"

    def plan(self, problem):
        from hrcplan.planning import PlanResult

        return PlanResult(np.stack([problem.start, problem.goal]), True, 0.0, {})


def _hull_points(robot, q) -> np.ndarray:
    """World positions (m) of every vertex of the robot's hull geometry at ``q``: (P, 3)."""
    import pinocchio as pin

    data, gdata = robot.model.createData(), robot.collision_model.createData()
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, gdata, np.asarray(q, float))
    points = []
    for go, placement in zip(robot.collision_model.geometryObjects, gdata.oMg):
        g = go.geometry
        local = np.array([g.point(i) for i in range(g.num_points)]) if hasattr(g, "num_points") else np.zeros((1, 3))
        points.append(local @ placement.rotation.T + placement.translation)
    return np.vstack(points)


def test_no_point_of_the_robot_moves_more_than_the_stated_sweep_between_checked_samples():
    """The bound the validation resolution rests on, measured on the hull vertices themselves."""
    from hrcplan import planning
    from hrcplan.scene import load_scene

    scene = load_scene(workspace.load(DISASSEMBLY))
    problem = planning.PlanningProblem(scene.checker, scene.start, scene.goal,
                                       resolution_rad=workspace.MAX_RESOLUTION_RAD)
    step, sweep = planning.validation_resolution(problem), planning.validation_sweep_m(problem)
    assert sweep == pytest.approx(min(planning.MAX_SWEEP_M, 0.5 * workspace.load(DISASSEMBLY).human.safety_margin))
    rng = np.random.default_rng(0)
    lo, hi = scene.robot.lower, scene.robot.upper
    worst = 0.0
    for _ in range(200):
        q = rng.uniform(lo, hi)
        dq = rng.choice([-step, step], size=len(q))  # every joint at the largest step: the worst corner
        moved = np.linalg.norm(_hull_points(scene.robot, q + dq) - _hull_points(scene.robot, q), axis=1).max()
        worst = max(worst, moved)
    assert worst <= sweep
    assert worst > 0.3 * sweep  # the bound is not vacuous: the step is not far finer than it needs to be


def test_a_path_asked_to_be_checked_at_100_rad_is_never_validated(cli, tmp_path):
    """The straight start -> goal of the disassembly, with the person 0.16 m nearer the robot than the
    shipped layout, passes through the person's arm (issue 11, item 1)."""
    from hrcplan import planning
    from hrcplan.scene import load_scene

    nearer = DISASSEMBLY.read_text().replace("shoulder: [1.11, 0.0, 0.45]", "shoulder: [0.95, 0.0, 0.45]")
    assert nearer != DISASSEMBLY.read_text()
    ws_file, near_file = tmp_path / "ws.yaml", tmp_path / "near.yaml"
    ws_file.write_text(nearer.replace("  seed: 0\n", "  seed: 0\n  resolution_rad: 100\n"))
    near_file.write_text(nearer)
    run = cli("plan", ws_file)
    assert run.code == 2 and "planning.resolution_rad" in run.stderr and str(ws_file) in run.stderr
    assert run.stdout == ""

    scene = load_scene(workspace.load(near_file))
    with pytest.raises(InputError, match="resolution"):
        planning.PlanningProblem(scene.checker, scene.start, scene.goal, resolution_rad=100.0)
    coarsest = planning.PlanningProblem(scene.checker, scene.start, scene.goal,
                                        resolution_rad=workspace.MAX_RESOLUTION_RAD)
    assert coarsest.validity.motion_valid(scene.start, scene.goal, 100.0)  # at 100 rad the line looks free
    outcome = planning.solve(ClaimsTheStraightLine(), coarsest)
    assert outcome.result.success and not outcome.validation.valid and not outcome.success
    hit = CollisionChecker.interpolate(scene.start, scene.goal, 0.01)
    pairs = {p for q in hit for p in scene.checker.check(q).pairs}
    assert any(b.startswith("human/") for _, b in pairs)  # what validation caught is the person


# --- exit codes: a bug is exit 3 with one line, --debug adds the traceback ------------------------

def _buggy_app():
    import typer

    from hrcplan.cli import ErrorsAsOneLine

    app = typer.Typer(cls=ErrorsAsOneLine, add_completion=False)

    @app.command()
    def boom(kind: str = "bug") -> None:
        if kind == "input":
            raise InputError("no good", "f.yaml", "a.b", 3)
        raise ZeroDivisionError("division by zero")

    @app.command()
    def other() -> None:  # two commands, so that the app is a group like hrcplan's
        pass

    return app


def test_a_bug_is_exit_3_with_one_line_and_debug_adds_the_traceback():
    from typer.testing import CliRunner

    app = _buggy_app()
    run = CliRunner().invoke(app, ["boom"])
    assert run.exit_code == 3
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("hrcplan: error: internal error") and "ZeroDivisionError" in lines[0]
    debug = CliRunner().invoke(app, ["boom"], env={"HRCPLAN_DEBUG": "1"})
    assert debug.exit_code == 3 and "Traceback" in debug.stderr
    bad = CliRunner().invoke(app, ["boom", "--kind", "input"])
    assert bad.exit_code == 2 and bad.stderr.strip() == "hrcplan: error: f.yaml: a.b (line 3): no good"


def test_debug_is_an_option_of_hrcplan(cli):
    assert cli("--debug", "schema").code == 0


def test_a_usage_error_is_one_line_naming_the_option(cli):
    run = cli("plan", DISASSEMBLY, "--samples", "0")
    assert run.code == 2 and run.stderr.strip().splitlines() == [run.stderr.strip()]
    assert run.stderr.startswith("hrcplan: error: --samples: ")


def test_a_name_cannot_forge_a_second_error_line():
    err = InputError("bad\nhrcplan: error: forged", "ws\n.yaml", "obstacles[0].name")
    assert "\n" not in err.one_line() and "\\n" in err.one_line()
