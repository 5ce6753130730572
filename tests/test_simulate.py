"""`hrcplan simulate`: time parameterisation, metrics on hand-made data, the closed loop through the CLI."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DISASSEMBLY

from hrcplan.experiments import simulate as sim
from hrcplan.experiments.trajectory import Limits, Trajectory
from hrcplan.human.motions import DT_S

LIMITS = Limits(np.array([0.4, 0.3, 0.5, 0.6, 0.6, 0.6]), np.array([1.0, 0.8, 1.2, 1.5, 1.5, 1.5]))
# B, seed 1: the reach crosses the carry about 2 s in; 6 s of simulated time keep the test short.
RUN = ("simulate", DISASSEMBLY, "--motion", "B", "--seed", "1", "--horizon", "6", "--planner", "rrtconnect")


def _path(seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).uniform(-1.5, 1.5, (5, 6))


def test_time_parameterisation_respects_the_limits_and_follows_the_path():
    path = _path()
    traj = Trajectory.from_path(path, LIMITS, t_start=1.0)
    t = np.arange(1.0, traj.t_end + 1e-3, 1e-3)
    states = [traj.state(x) for x in t]
    v = np.array([s[1] for s in states])
    a = np.array([s[2] for s in states])
    assert np.all(np.abs(v) <= LIMITS.velocity * (1 + 1e-9))
    assert np.all(np.abs(a) <= LIMITS.acceleration * (1 + 1e-9))
    q = np.array([s[0] for s in states])
    fd = np.diff(q, axis=0) / 1e-3  # the positions agree with the velocities
    assert np.all(np.abs(fd) <= LIMITS.velocity * (1 + 1e-6))
    assert np.allclose(traj.position(1.0), path[0]) and np.allclose(traj.final, path[-1])
    assert np.allclose(traj.remaining_path(1.0)[1:], path[1:])
    # time-optimal per segment: some joint reaches its velocity or acceleration limit
    assert np.isclose(np.max(np.abs(v) / LIMITS.velocity), 1.0) or np.isclose(np.max(np.abs(a) / LIMITS.acceleration), 1.0)


def test_braking_stops_on_the_current_segment_within_the_limits():
    path = _path(1)
    traj = Trajectory.from_path(path, LIMITS)
    t_brake = traj.pieces[1].t0 + 0.5 * traj.pieces[1].duration
    braked = traj.brake(t_brake)
    assert np.allclose(braked.position(t_brake), traj.position(t_brake))
    assert braked.t_end < traj.t_end
    _, v_end, _ = braked.state(braked.t_end)
    assert np.allclose(v_end, 0.0)
    a = np.array([braked.state(x)[2] for x in np.linspace(t_brake, braked.t_end, 50)])
    assert np.all(np.abs(a) <= LIMITS.acceleration * (1 + 1e-9))
    d0, d1 = path[1] - path[0], braked.final - path[0]  # still on the first segment
    assert np.isclose(np.linalg.norm(np.cross(d0[:3], d1[:3])), 0.0, atol=1e-9)


def test_smoothness_against_a_numpy_reference():
    t = np.arange(40) * DT_S
    q = np.stack([t**3, 2 * t**2, np.sin(t), np.zeros_like(t), -t**3, t], axis=1)
    acc, jerk = sim.smoothness(q, DT_S)
    ref_acc = np.gradient(np.gradient(q, DT_S, axis=0), DT_S, axis=0)[2:-2]  # central differences, interior
    assert acc == pytest.approx(np.abs(np.diff(q, 2, axis=0) / DT_S**2).mean())
    assert acc == pytest.approx(np.abs(ref_acc).mean(), rel=0.05)
    third = np.diff(q, 3, axis=0) / DT_S**3  # exact for the cubics: 6 and -6, 0 for the lower polynomials
    assert np.allclose(third[:, 0], 6.0) and np.allclose(third[:, 4], -6.0)
    assert np.allclose(third[:, [1, 3, 5]], 0.0, atol=1e-6)
    assert jerk == pytest.approx(np.abs(third).mean())


def test_metrics_of_a_hand_made_run(disassembly_scene):
    n = 30
    q = np.tile(disassembly_scene.start, (n, 1))
    contact = np.zeros(n, bool)
    contact[10:14] = True
    clearance = np.linspace(0.2, -0.05, n)
    run = sim.CaseRun("current", np.arange(n) * DT_S, q, clearance, contact,
                      [sim.Event(0.0, "initial", True, 0.1), sim.Event(0.6, "retry", False, 0.1),
                       sim.Event(0.8, "collision", True, 0.1)], completion_s=1.16)
    m = sim.case_metrics(run, disassembly_scene, reach_s=1.0, resolution_rad=0.02)
    assert m["contact_cycles"] == 4 and m["contact_time_s"] == pytest.approx(4 * DT_S)
    assert m["min_clearance_m"] == pytest.approx(-0.05)
    assert m["first_replan_after_reach_s"] == pytest.approx(-0.2)  # the first collision-triggered plan
    assert m["replans"] == 2 and m["completed"] and m["completion_time_s"] == 1.16
    assert m["ee_path_length_m"] == 0.0 and m["mean_abs_jerk_rad_s3"] == 0.0


def test_reach_start_is_where_the_wrist_leaves_its_spot():
    motion = np.zeros((200, 3, 3))
    motion[120:, 2, 1] = np.linspace(0.0, 0.3, 80)
    start = sim.reach_start_s(motion)
    first_away = np.flatnonzero(np.abs(motion[:, 2, 1]) > sim.REACH_THRESHOLD_M)[0]
    assert start == pytest.approx((first_away - sim.START_FRAME) * DT_S)
    assert sim.reach_start_s(np.zeros((200, 3, 3))) is None


@pytest.fixture(scope="module")
def disassembly_scene():
    from hrcplan import workspace as wsmod
    from hrcplan.scene import load_scene

    return load_scene(wsmod.load(DISASSEMBLY), human="none")


def _without_wall_times(doc: dict) -> dict:
    for trial in doc["per_trial"]:
        for m in trial["cases"].values():
            m.pop("planning_wall_time_s")
    return doc


def test_the_three_cases_collide_replan_and_repeat_with_a_seed(cli):
    first = cli(*RUN)
    assert first.code == 0, first.stderr
    doc = first.json()
    assert doc["schema"] == sim.SCHEMA and doc["cases"] == list(sim.CASES)
    cases = doc["per_trial"][0]["cases"]
    assert cases["no-human"]["contact_cycles"] > 0 and cases["no-human"]["replans"] == 0  # the arm is ignored
    assert cases["predicted"]["replans"] >= 1 and cases["predicted"]["contact_cycles"] == 0
    assert "no-human" in first.stderr and "predicted" in first.stderr  # the table
    again = cli(*RUN)
    assert _without_wall_times(again.json()) == _without_wall_times(doc)


@pytest.mark.parametrize("args, words", [
    (("--cases", "no-human,sideways"), ("--cases", "sideways")),
    (("--motion", "C"), ("--motion", "unknown motion")),
    (("--trials", "0"), ("--trials", ">= 1")),
])
def test_bad_input_exits_2_with_one_line(cli, args, words):
    base = {"--motion": "A", "--cases": "no-human", "--trials": "1"}
    base.update(dict(zip(args[::2], args[1::2])))
    run = cli("simulate", DISASSEMBLY, *[x for kv in base.items() for x in kv])
    assert run.code == 2
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and all(w in lines[0] for w in words), run.stderr
