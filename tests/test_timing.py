"""`plan --trajectory`: the timed joint trajectory stays within the limits and on the planned path."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from conftest import DISASSEMBLY

from hrcplan import timing
from hrcplan.robot import load_robot

TOL = 1e-9


def distance_to_polyline(q: np.ndarray, path: np.ndarray) -> float:
    """Smallest joint-space distance (rad) from ``q`` to any segment of ``path``."""
    best = np.inf
    for a, b in zip(path[:-1], path[1:]):
        d = b - a
        s = np.clip(np.dot(q - a, d) / max(np.dot(d, d), 1e-300), 0.0, 1.0)
        best = min(best, float(np.linalg.norm(q - (a + s * d))))
    return best


def check_trajectory(doc: dict, path: np.ndarray, velocity: np.ndarray, acceleration: np.ndarray, rate: float) -> None:
    t = np.array([p["time_from_start_s"] for p in doc["points"]])
    q = np.array([p["positions"] for p in doc["points"]])
    v = np.array([p["velocities"] for p in doc["points"]])
    a = np.array([p["accelerations"] for p in doc["points"]])
    assert t[0] == 0.0 and np.all(np.diff(t) > 0) and np.max(np.diff(t)) <= 1 / rate + TOL
    assert np.all(np.abs(v) <= velocity + TOL), "a velocity beyond the limit"
    assert np.all(np.abs(a) <= acceleration + TOL), "an acceleration beyond the limit"
    np.testing.assert_allclose(q[0], path[0], atol=TOL)
    np.testing.assert_allclose(q[-1], path[-1], atol=TOL)
    np.testing.assert_allclose(v[[0, -1]], 0.0, atol=TOL)
    assert max(distance_to_polyline(x, path) for x in q) < 1e-9, "a point leaves the planned path"
    for w in path:  # the robot rests at every waypoint, and that instant is a point
        hits = np.flatnonzero(np.max(np.abs(q - w), axis=1) < 1e-9)  # a grid point may fall a hair after it
        assert len(hits) and np.abs(v[hits]).max(axis=1).min() <= TOL
    # velocities are the derivative of the positions: the trapezoid rule integrates them back
    dt = np.diff(t)[:, None]
    np.testing.assert_allclose(np.diff(q, axis=0), 0.5 * (v[1:] + v[:-1]) * dt, atol=acceleration.max() * dt.max() ** 2)
    # and some joint reaches its velocity or acceleration limit: the profile is time-optimal per segment
    assert np.max(np.abs(v) / velocity) > 0.99 or np.max(np.abs(a) / acceleration) > 0.99


def test_plan_writes_a_trajectory_within_the_urdf_limits(cli, tmp_path):
    out, traj = tmp_path / "plan.json", tmp_path / "t.json"
    run = cli("plan", DISASSEMBLY, "--planner", "rrtconnect", "--trajectory", traj, "--out", out)
    assert run.code == 0, run.stderr
    plan = json.loads(out.read_text())
    doc = json.loads(traj.read_text())
    assert doc["schema"] == "hrcplan.trajectory/1"
    assert doc["joint_names"] == ["shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint",
                                  "wrist_1_joint", "wrist_2_joint", "wrist_3_joint"]
    robot = load_robot()
    velocity = robot.model.velocityLimit  # the UR5 URDF's: 3.15 / 3.2 rad/s
    np.testing.assert_allclose(doc["velocity_limits_rad_s"], velocity)
    acceleration = np.full(6, timing.DEFAULT_ACCELERATION_RAD_S2)
    check_trajectory(doc, np.array(plan["path"]), velocity, acceleration, doc["rate_hz"])
    assert plan["trajectory"]["points"] == len(doc["points"])
    assert doc["duration_s"] == pytest.approx(doc["points"][-1]["time_from_start_s"])


def test_slower_limits_give_a_longer_trajectory_at_the_stated_rate(cli, tmp_path):
    fast, slow = tmp_path / "fast.json", tmp_path / "slow.json"
    common = ("plan", DISASSEMBLY, "--planner", "rrtconnect", "--no-human")
    assert cli(*common, "--trajectory", fast).code == 0
    run = cli(*common, "--trajectory", slow, "--rate", "50", "--max-acceleration", "0.5", "--velocity-scale", "0.25")
    assert run.code == 0, run.stderr
    path = np.array(run.json()["path"])
    doc = json.loads(slow.read_text())
    velocity = load_robot().model.velocityLimit * 0.25
    check_trajectory(doc, path, velocity, np.full(6, 0.5), 50.0)
    assert doc["duration_s"] > json.loads(fast.read_text())["duration_s"]


def test_csv_holds_the_same_samples(cli, tmp_path):
    traj_csv, traj_json = tmp_path / "t.csv", tmp_path / "t.json"
    for target in (traj_csv, traj_json):
        assert cli("plan", DISASSEMBLY, "--planner", "rrtconnect", "--seed", "1", "--trajectory", target).code == 0
    rows = list(csv.reader(traj_csv.open()))
    doc = json.loads(traj_json.read_text())
    names = doc["joint_names"]
    assert rows[0] == ["time_from_start_s"] + [f"{k}_{n}" for k in ("pos", "vel", "acc") for n in names]
    values = np.array(rows[1:], dtype=float)
    want = np.array([[p["time_from_start_s"], *p["positions"], *p["velocities"], *p["accelerations"]]
                     for p in doc["points"]])
    np.testing.assert_allclose(values, want, rtol=0, atol=1e-12)


@pytest.mark.parametrize("option, value", [("--rate", "0"), ("--max-acceleration", "-1"), ("--velocity-scale", "1.5")])
def test_bad_limits_are_one_line_and_write_nothing(cli, tmp_path, option, value):
    traj = tmp_path / "t.json"
    run = cli("plan", DISASSEMBLY, "--planner", "rrtconnect", "--trajectory", traj, option, value)
    assert run.code == 2 and option in run.stderr and "Traceback" not in run.stderr
    assert not traj.exists() and run.stdout == ""
