"""The workspace graph: node counts, features and edges as documented in hrcplan/graph.py."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import DISASSEMBLY
from hrcplan import workspace
from hrcplan.collision import HumanArm
from hrcplan_gnn.graph import KIND_CODE, batch_graphs, build_graph, graph_arm, obstacle_nodes
from hrcplan.scene import current_arm, load_scene


@pytest.fixture(scope="module")
def ws():
    return workspace.load(DISASSEMBLY)


@pytest.fixture(scope="module")
def scene(ws):
    return load_scene(ws)


def _predicted(arm: HumanArm, k: int = 5, m: int = 50) -> HumanArm:
    rng = np.random.default_rng(0)
    joints = np.concatenate([np.broadcast_to(arm.joints[0, :1], (k, 1, 3, 3)),
                             arm.joints[0, 0] + rng.normal(0, 0.02, (k, m, 3, 3))], axis=1)
    return HumanArm(joints, arm.radii, arm.margin, np.arange(m + 1) * 0.04)


def test_node_counts_and_kinds(ws, scene):
    g = build_graph(scene.robot, scene.start, scene.goal, ws.obstacles, current_arm(ws))
    assert g.num_nodes == 6 + 6 + 9 * len(ws.obstacles) + 3
    assert g.kinds[:6] == ["robot"] * 6 and g.kinds[6:12] == ["goal"] * 6 and g.kinds[-3:] == ["arm"] * 3
    assert g.h.shape == (g.num_nodes, 6)
    np.testing.assert_allclose(g.h[:6, 3], scene.start, atol=1e-6)  # f3: joint angles
    np.testing.assert_allclose(g.h[6:12, 3], scene.goal, atol=1e-6)
    np.testing.assert_allclose(g.h[:6, :3], scene.robot.joint_positions(scene.start), atol=1e-6)
    assert set(g.h[:, 4]) == {KIND_CODE[k] for k in set(g.kinds)}


def test_edges(ws, scene):
    g = build_graph(scene.robot, scene.start, scene.goal, ws.obstacles, current_arm(ws))
    a = g.a
    assert np.array_equal(a, a.T) and not a.diagonal().any()
    assert all(a[i, i + 1] for i in range(5)) and all(a[i, i + 6] for i in range(6))  # chain and rungs
    first = 12  # first obstacle: centre to its 8 corners, 12 box edges among them
    assert a[first, first + 1:first + 9].all()
    assert a[first + 1:first + 9, first + 1:first + 9].sum() == 2 * 12
    arm = list(range(g.num_nodes - 3, g.num_nodes))
    assert a[arm[0], arm[1]] and a[arm[1], arm[2]] and not a[arm[0], arm[2]]
    centres = [12 + 9 * i for i in range(len(ws.obstacles))]
    assert a[:12][:, centres + arm].all()  # every state node sees every obstacle centre and arm node
    assert not a[:12, first + 1].any()  # but not the corners


def test_obstacle_corners_follow_the_pose(ws):
    box = ws.obstacles[1]
    nodes = obstacle_nodes(box)
    np.testing.assert_allclose(nodes[0], box.pose.xyz)
    np.testing.assert_allclose(nodes[1:].max(0) - nodes[1:].min(0), box.size, atol=1e-9)


def test_predicted_samples_become_nodes_with_their_spread(ws, scene):
    arm = _predicted(current_arm(ws))
    ga = graph_arm(arm)
    assert ga.times_s.tolist() == pytest.approx([0.0, 0.4, 0.8, 1.2, 1.6, 2.0])
    g = build_graph(scene.robot, scene.start, scene.goal, ws.obstacles, ga)
    predicted = [i for i, k in enumerate(g.kinds) if k == "predicted"]
    assert len(predicted) == 5 * 5 * 3
    f5 = g.h[predicted, 5]
    assert np.all(f5 > arm.radii[1] + arm.margin)  # radius + margin + a positive spread
    assert sorted(set(np.round(g.h[predicted, 3].astype(float), 4))) == [0.4, 0.8, 1.2, 1.6, 2.0]


def test_batching_pads_and_masks(ws, scene):
    g1 = build_graph(scene.robot, scene.start, scene.goal, ws.obstacles[:1])
    g2 = build_graph(scene.robot, scene.start, scene.goal, ws.obstacles, current_arm(ws))
    h, a, mask = batch_graphs([g1, g2])
    assert h.shape == (2, g2.num_nodes, 6) and mask[0].sum() == g1.num_nodes and mask[1].all()
    assert not a[0, g1.num_nodes:].any() and not h[0, g1.num_nodes:].any()


def test_build_graph_cli(cli, tmp_path):
    run = cli("build-graph", DISASSEMBLY, "--npz", tmp_path / "g.npz")
    assert run.code == 0, run.stderr
    doc = run.json()
    assert doc["schema"] == "hrcplan.graph/1" and doc["num_features"] == 6
    assert len(doc["nodes"]) == doc["num_nodes"] and doc["edges"]
    with np.load(tmp_path / "g.npz") as z:
        assert z["H"].shape == (doc["num_nodes"], 6) and z["A"].shape == (doc["num_nodes"],) * 2


def test_the_graph_is_the_same_whatever_the_arms_step_count(ws, scene):
    """Training and `plan` predict at 25 Hz, `simulate` keeps every second step: one graph for both."""
    arm = _predicted(current_arm(ws))
    every_second = arm.at_steps([0] + list(range(2, arm.steps, 2)))  # 0.08, 0.16, ..., 2.0 s ahead
    assert every_second.steps == 26 and arm.steps == 51
    g_full = build_graph(scene.robot, scene.start, scene.goal, ws.obstacles, graph_arm(arm))
    g_half = build_graph(scene.robot, scene.start, scene.goal, ws.obstacles, graph_arm(every_second))
    assert g_full.num_nodes == g_half.num_nodes == 6 + 6 + 9 * len(ws.obstacles) + 3 + 5 * 5 * 3
    np.testing.assert_array_equal(g_full.h, g_half.h)
    np.testing.assert_array_equal(g_full.a, g_half.a)
