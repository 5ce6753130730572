"""The graph planner's outcome labels, ranking training and DAgger round, on tiny data made here."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from conftest import tiny_expert_paths
from hrcplan.collision import CollisionChecker
from hrcplan_gnn import ranking, training
from hrcplan_gnn.datasets import load_expert_data, scene_from_record
from hrcplan_gnn.model import GNNConfig, GraphPlannerNet
from hrcplan_gnn.planner import limit_step


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out, data, robot, samples, checkers = tiny_expert_paths(tmp_path_factory.mktemp("expert"), seed=1)
    torch.manual_seed(0)
    net = GraphPlannerNet(GNNConfig(hidden=16, hypotheses=6))
    torch.nn.init.normal_(net.step.weight, std=1.0)  # hypotheses far apart: some valid, some not
    return out, data, robot, net, samples, checkers, ranking.label_outcomes(net, samples, checkers, 0.02)


def test_outcome_labels_match_the_checker(tiny):
    _, data, robot, net, samples, _, labels = tiny
    assert labels.valid.shape == labels.error.shape == (len(samples), 6)
    with torch.no_grad():
        steps, logits = net.forward_packed(*samples.batch(np.arange(len(samples)))[:6])
    np.testing.assert_allclose(labels.logits, logits.numpy(), atol=1e-5)
    for i in np.random.default_rng(0).permutation(len(samples))[:25]:
        obstacles, arm = scene_from_record(data.scenes[samples.scene[i]])
        checker = CollisionChecker(robot, obstacles, arm, threads=1)
        ends = samples.q[i] + limit_step(steps[i].double().numpy(), 0.3)
        assert [checker.motion_valid(samples.q[i], e, 0.02) for e in ends] == labels.valid[i].tolist()
        np.testing.assert_allclose(labels.error[i], ((ends - samples.target[i]) ** 2).sum(-1), rtol=1e-6)
        straight = samples.q[i] + limit_step(samples.goal[i] - samples.q[i], 0.3)
        assert labels.straight_valid[i] == checker.motion_valid(samples.q[i], straight, 0.02)
    target = labels.target()
    has = labels.valid.any(1)
    np.testing.assert_allclose(target[has].sum(1), 1.0)
    assert (target[~labels.valid] == 0).all()  # an invalid step is never a target


def test_ranking_trained_on_outcomes_beats_chance(tiny):
    *_, net, samples, _, labels = tiny
    chance = float((labels.valid.sum(1) / labels.valid.shape[1]).mean())  # a random ranking's top-1 valid rate
    assert 0.2 < chance < 0.9  # there is something to learn
    result = ranking.train_ranking(net, labels, labels, ranking.RankSettings(epochs=120, lr=1e-2, patience=120, batch_size=64))
    after = result["after"]
    print(chance, result["before"], after)
    # it closes a good part of the gap between a random ranking and a perfect one (any valid hypothesis first)
    assert after["top1_valid"] - chance > 0.3 * (after["any_valid"] - chance)
    assert after["top1_valid"] > result["before"]["top1_valid"]


@pytest.fixture(scope="module")
def tiny_weights(tiny, tmp_path_factory):
    """A tiny network made by the project's training pipeline (record and card included)."""
    from hrcplan_gnn.pipeline import train_planner

    folder = tmp_path_factory.mktemp("weights")
    train_planner([tiny[0]], folder, training.TrainSettings(epochs=2, hidden=16, val_fraction=0.34), "test", threads=1)
    return folder


def test_a_dagger_round_labels_stuck_states(tiny, tiny_weights, tmp_path):
    from hrcplan_gnn.dagger import DaggerSettings, dagger_round

    out, data, robot, *_ = tiny
    doc = dagger_round([out], tiny_weights, tmp_path / "dagger.npz", 2, DaggerSettings(queries=2, per_query=2))
    dag = load_expert_data(tmp_path / "dagger.npz")
    train_ids, val_ids = training.split_by_workspace(data, 0.34, 0)
    held = {data.scenes[i]["workspace"] for i in val_ids}
    assert doc["scenes"] == 2 and not {s["workspace"] for s in dag.scenes} & held  # validation stays unseen
    assert doc["paths"] == len(dag.paths) > 0
    for s, path in zip(dag.path_scene, dag.paths):
        obstacles, arm = scene_from_record(dag.scenes[s])
        assert CollisionChecker(robot, obstacles, arm, threads=1).path_valid(path, 0.02)
        assert np.abs(np.diff(path, axis=0)).max() <= 0.3 + 1e-9
    again = dagger_round([out], tiny_weights, tmp_path / "dagger.npz", 2, DaggerSettings(queries=2, per_query=2))
    assert again["resumed_shards"] == 1 and again["paths"] == doc["paths"]


def test_a_step_back_near_an_earlier_node_circles():
    from hrcplan_gnn.dagger import CIRCLE_RAD, circles

    z = np.zeros(6)
    out = [z, z + 0.3, z + 0.6]
    assert not circles(out) and not circles([z, z + 0.3])  # steps away from the branch
    assert circles(out + [z + 0.5 * CIRCLE_RAD])  # back to the root, two nodes before
    assert not circles([z, z + 0.3, z + 0.3 + 0.5 * CIRCLE_RAD])  # near only the node it grew from


def test_circling_records_the_networks_own_steps_too(tiny, tiny_weights, monkeypatch):
    from hrcplan.scenarios import scenarios
    from hrcplan_gnn import dagger
    from hrcplan_gnn.numpy_net import load as load_net

    _, data, robot, *_ = tiny
    net, _ = load_net(tiny_weights)
    checker = ranking.scene_checker(robot, data.scenes, 0)
    pair = scenarios(checker, 1, 0, detour=True)[0]
    monkeypatch.setattr(dagger, "circles", lambda branch: True)  # every network step counts as circling
    counts = [len(dagger.stuck_states(net, robot, checker, data.scenes[0], *pair, 10.0, 0, 0.02, circling=c))
              for c in (False, True)]
    assert counts[1] > counts[0]  # with circling, also the states the network stepped from


def test_several_files_remember_where_each_scene_came_from(tiny):
    from hrcplan_gnn.datasets import load_expert_files

    out, data, *_ = tiny
    both = load_expert_files([out, out])  # what `train planner --balance-data` draws alike from
    n = len(data.scenes)
    assert both.scene_file.tolist() == [0] * n + [1] * n and len(both.paths) == 2 * len(data.paths)


def test_the_commands_print_their_schemas(cli, tiny, tiny_weights, tmp_path):
    out = tiny[0]
    run = cli("dataset", "dagger", "--data", out, "--weights", tiny_weights, "--scenes", "1", "--queries", "1",
              "--per-query", "1", "--out", tmp_path / "d.npz")
    assert run.code == 0, run.stderr
    assert run.json()["schema"] == "hrcplan.dataset.dagger/1"
    run = cli("train", "planner-ranking", "--data", out, "--init", tiny_weights, "--out", tmp_path / "r",
              "--samples", "200", "--val-samples", "100", "--epochs", "2")
    assert run.code == 0, run.stderr
    doc = run.json()
    assert doc["schema"] == "hrcplan.train.planner-ranking/1" and doc["train_states"] == 200
    card = (tmp_path / "r" / "model_card.md").read_text()
    assert "Ranking (validation states; their workspaces are held out of training and pick the epoch)" in card and "imitation scores (before)" in card
