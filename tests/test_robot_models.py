"""Robots by example-robot-data name, planning groups and locked joints; the Panda example workspace."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from conftest import WORKSPACES

from hrcplan.errors import InputError
from hrcplan.robot import load_robot
from hrcplan.workspace import RobotSpec

PANDA = WORKSPACES / "panda_bench.yaml"


def finger_gap(robot, q) -> float:
    pin.framesForwardKinematics(robot.model, robot.data, q)
    left, right = (robot.data.oMf[robot.model.getFrameId(f)].translation for f in ("panda_leftfinger",
                                                                                     "panda_rightfinger"))
    return float(np.linalg.norm(left - right))


def test_panda_plans_its_srdf_arm_group_with_the_fingers_locked():
    shut = load_robot(RobotSpec(model="panda", locked={"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}))
    wide = load_robot(RobotSpec(model="panda", locked={"panda_finger_joint1": 0.04, "panda_finger_joint2": 0.04}))
    assert shut.dof == wide.dof == 7 and list(shut.model.names[1:]) == [f"panda_joint{i}" for i in range(1, 8)]
    assert shut.ee_frame == "panda_hand_tcp"  # the SRDF's end effector
    q = np.zeros(7)
    assert finger_gap(wide, q) - finger_gap(shut, q) == pytest.approx(0.08, abs=1e-9)


def test_joints_pick_a_group_of_the_ur5():
    robot = load_robot(RobotSpec(model="ur5", joints=["shoulder_pan_joint", "elbow_joint"],
                                 locked={"shoulder_lift_joint": -1.57}))
    assert robot.dof == 2 and list(robot.model.names[1:]) == ["shoulder_pan_joint", "elbow_joint"]


@pytest.mark.parametrize("spec, key", [
    (RobotSpec(model="panda", group="legs"), "robot.group"),
    (RobotSpec(model="ur5", joints=["knee"]), "robot.joints"),
    (RobotSpec(model="panda", locked={"panda_joint1": 0.0}), "robot.locked.panda_joint1"),
    (RobotSpec(model="panda", locked={"panda_finger_joint1": 0.5}), "robot.locked.panda_finger_joint1"),
])
def test_bad_groups_are_input_errors(spec, key):
    with pytest.raises(InputError) as err:
        load_robot(spec)
    assert err.value.key == key


@pytest.mark.parametrize("planner", ["rrtconnect", "rrt", "bfmt"])
def test_the_panda_workspace_validates_and_plans(cli, planner):
    doc = cli("validate", PANDA).json()
    assert doc["dof"] == 7 and doc["joints"] == [f"panda_joint{i}" for i in range(1, 8)]
    run = cli("plan", PANDA, "--planner", planner, "--seed", "0")
    assert run.code == 0, run.stderr
    doc = run.json()
    assert doc["success"] and doc["validated"] and len(doc["path"][0]) == 7


def test_the_graph_planner_without_weights_for_the_robot_exits_2_saying_how_to_train(cli):
    run = cli("plan", PANDA, "--planner", "graph")
    assert run.code == 2 and run.stdout == ""
    line = run.stderr.strip()
    assert len(line.splitlines()) == 1 and "7 joints" in line and "train planner" in line


def test_start_and_goal_are_sized_to_the_group(cli, tmp_path):
    ws = tmp_path / "six.yaml"
    ws.write_text(PANDA.read_text().replace("start: [1.326, 1.278, -1.128, -0.821, 1.112, 1.387, -1.821]",
                                            "start: [1.326, 1.278, -1.128, -0.821, 1.112, 1.387]"))
    run = cli("validate", ws)
    assert run.code == 2 and "task.start" in run.stderr and "expected 7 joint values, got 6" in run.stderr
