"""Set-coverage labels and loss of the graph planner's hypotheses, on tiny data made here."""

from __future__ import annotations

import weakref
from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from conftest import tiny_expert_paths
from hrcplan.collision import CollisionChecker
from hrcplan_gnn import coverage, ranking, training
from hrcplan_gnn.datasets import scene_from_record
from hrcplan_gnn.model import GNNConfig, GraphPlannerNet


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    out, data, robot, samples, checkers = tiny_expert_paths(tmp_path_factory.mktemp("expert"), seed=2)
    return data, robot, samples, checkers, out


def _on_path(path: np.ndarray, at: int, to: int) -> SimpleNamespace:
    """One state at waypoint ``at`` of ``path`` heading to waypoint ``to``, as Samples carry it."""
    return SimpleNamespace(paths=[path], path=np.array([0]), at=np.array([at]), to=np.array([to]))


def test_progress_is_cost_to_go_saved_along_the_expert_path():
    # an L-shaped path: 4 steps along joint 0, then 4 along joint 1
    path = np.zeros((9, 6))
    path[1:5, 0] = 0.25 * np.arange(1, 5)
    path[5:, 0] = 1.0
    path[5:, 1] = 0.25 * np.arange(1, 5)
    s = _on_path(path, 1, 8)
    q = path[1]
    ends = np.stack([path[2], q + [0, 0.25, 0, 0, 0, 0], q + [-0.25, 0, 0, 0, 0, 0], q + [0, 0, 0.25, 0, 0, 0]])
    p = coverage.progress(s, np.array([0]), ends[None])[0]
    assert p[0] == pytest.approx(1.0)  # the expert's next waypoint
    assert p[2] == pytest.approx(-1.0)  # a step back
    assert p[1] < coverage.PROGRESS_MIN and p[3] < coverage.PROGRESS_MIN  # sideways is not on the way
    # at the corner, cutting it saves two steps' worth: progress is measured along the path
    corner = _on_path(path, 3, 8)
    assert coverage.progress(corner, np.array([0]), (path[3] + [0.25, 0.25, 0, 0, 0, 0])[None, None])[0, 0] > 1.5


def test_candidates_have_the_expert_steps_size_and_the_expert_first():
    rng = np.random.default_rng(0)
    q, goal = rng.normal(size=(5, 6)), rng.normal(size=(5, 6))
    target = q + 0.2 * rng.uniform(-1, 1, (5, 6))
    cands = coverage.sample_candidates(q, goal, target, 16, rng)
    assert cands.shape == (5, 16, 6)
    np.testing.assert_allclose(cands[:, 0], target)
    np.testing.assert_allclose(np.abs(cands - q[:, None]).max(-1), np.abs(target - q).max(-1)[:, None] * np.ones(16))
    assert len({tuple(np.round(c, 6)) for c in cands[0]}) == 16  # distinct directions


def test_labels_match_the_checker(tiny):
    data, robot, samples, checkers, _ = tiny
    idx = np.random.default_rng(0).permutation(len(samples))[:20]
    labels = coverage.label_states(samples, idx, checkers.__getitem__, 8, 0.02, np.random.default_rng(1))
    assert sorted(labels.index.tolist()) == sorted(idx.tolist()) and labels.cands.shape == (20, 8, 6)
    np.testing.assert_allclose(labels.cands[:, 0], samples.target[labels.index], atol=1e-6)
    for row in range(0, 20, 4):
        i = labels.index[row]
        obstacles, arm = scene_from_record(data.scenes[samples.scene[i]])
        checker = CollisionChecker(robot, obstacles, arm, threads=1)
        valid = [checker.motion_valid(samples.q[i], c, 0.02) for c in labels.cands[row].astype(float)]
        assert valid[1:] == labels.valid[row, 1:].tolist()
    assert (labels.useful == labels.valid & (labels.progress >= coverage.PROGRESS_MIN)).all()
    assert labels.useful[:, 0].all()  # the expert's step is valid and has progress 1


def test_coverage_loss_spreads_hypotheses_over_both_ways():
    """Useful steps in two separate groups (left and right of an obstacle): hypotheses trained by the
    coverage loss cover both, where winner-takes-all on the expert step alone leaves one uncovered."""
    torch.manual_seed(0)
    q = torch.zeros(1, 6)
    left = torch.tensor([0.3, 0.3, 0, 0, 0, 0]) + 0.02 * torch.randn(8, 6)
    right = torch.tensor([0.3, -0.3, 0, 0, 0, 0]) + 0.02 * torch.randn(8, 6)
    cands = torch.cat([left[:1], left[1:], right])[None]  # the expert went left
    useful = torch.ones(1, 16, dtype=torch.bool)
    prog = torch.ones(1, 16)

    def fitted(loss_of):
        steps = (0.3 * torch.tensor([1.0, 0, 0, 0, 0, 0]) + 0.01 * torch.randn(4, 6))[None].requires_grad_()
        logits = torch.zeros(1, 4, requires_grad=True)
        opt = torch.optim.Adam([steps, logits], lr=0.01)
        for _ in range(400):
            opt.zero_grad()
            loss_of(steps, logits).backward()
            opt.step()
        return steps.detach()[0]

    def nearest(steps, points):  # rad: from the group's centre to the nearest hypothesis
        return torch.cdist(points.mean(0, keepdim=True), steps).min().item()

    cov = fitted(lambda s, lg: coverage.coverage_loss(s, lg, q, cands, useful, prog))
    wta = fitted(lambda s, lg: ((s - cands[:, :1]) ** 2).sum(-1).min())
    print(nearest(cov, left), nearest(cov, right), nearest(wta, right))
    assert nearest(cov, left) < 0.12 and nearest(cov, right) < 0.12
    assert nearest(wta, right) > 0.25  # the hypotheses it did not pick stay where they started


def test_a_copy_with_more_hypotheses_keeps_the_graph_layers():
    torch.manual_seed(0)
    net = GraphPlannerNet(GNNConfig(hidden=16, hypotheses=4))
    more = net.with_hypotheses(7)
    assert more.config.hypotheses == 7 and more.step.out_features == 7 and more.score[2].out_features == 7
    for name, value in net.state_dict().items():
        if not name.startswith(("step.", "score.2.")):
            assert torch.equal(value, more.state_dict()[name]), name


def test_coverage_training_learns_to_cover_the_useful_steps(tiny, monkeypatch):
    """Trained on tiny data, the hypotheses cover the checked useful candidates closer than the
    straight step does (the 1-hypothesis baseline), and the checked outcomes are reported; the
    scenes' checkers (each holds its meshes) are built one at a time, never all at once."""
    data, robot, samples, checkers, _ = tiny
    live, most, build = weakref.WeakSet(), [0], training.scene_checker

    def tracked(*args):
        checker = build(*args)
        live.add(checker)
        most[0] = max(most[0], len(live))
        return checker

    monkeypatch.setattr(training, "scene_checker", tracked)
    monkeypatch.setattr(ranking, "scene_checker", tracked)  # what ranking.scene_checkers builds with
    settings = training.TrainSettings(epochs=8, hidden=16, batch_size=32, patience=8, val_fraction=0.0, lr=5e-3,
                                      hypotheses=6, coverage=16, coverage_states=200)
    result = training.train(data, robot, settings, step_rad=0.3)
    assert most[0] <= 2 < len(np.unique(samples.scene))  # the labels' loop holds the last one while it builds the next
    losses = [h["train_loss"] for h in result.history]
    print(losses)
    assert losses[-1] < losses[0]
    out = result.metrics["outcomes"]["network"]
    assert 0 <= out["straight_valid"] <= 1 and out["any_valid"] >= out["top1_valid"]
    idx = np.arange(0, len(samples), max(1, len(samples) // 200))
    labels = coverage.label_states(samples, idx, checkers.__getitem__, 16, 0.02, np.random.default_rng(5))
    with torch.no_grad():
        steps, _ = result.net.forward_packed(*samples.batch(labels.index)[:6])
    ends = samples.q[labels.index][:, None] + steps.double().numpy()
    straight = samples.q[labels.index] + result.net.straight_step(
        torch.as_tensor(samples.q[labels.index]), torch.as_tensor(samples.goal[labels.index])).numpy()

    def covered(points):  # mean squared distance (rad^2) of each useful candidate to its nearest point
        d = ((labels.cands[:, :, None] - points[:, None]) ** 2).sum(-1).min(2)
        return float(d[labels.useful].mean())

    print(covered(ends), covered(straight[:, None]))
    assert covered(ends) < 0.75 * covered(straight[:, None])


def test_train_planner_coverage_cli_writes_the_checked_outcomes(tiny, cli, tmp_path):
    torch.manual_seed(0)
    run = cli("train", "planner", "--data", tiny[4], "--out", tmp_path / "m", "--epochs", "1", "--hidden", "16",
              "--hypotheses", "4", "--coverage", "6", "--coverage-states", "40")
    assert run.code == 0, run.stderr
    doc = run.json()
    assert doc["coverage"]["train_states"] == 40 and doc["outcomes"]["network"]["hypotheses"] == 4
    card = (tmp_path / "m" / "model_card.md").read_text()
    assert "## Checked outcomes" in card and "this network (4 hypotheses)" in card and '"coverage": 6' in card


def test_fine_tuning_keeps_the_init_networks_hypotheses_unless_asked(tiny):
    """Without a number of hypotheses, fine-tuning keeps the init network's (the shipped one has 8,
    not the default 6): its step and score heads are trained on, not replaced by new ones."""
    data, robot, _, _, _ = tiny
    torch.manual_seed(0)
    init = GraphPlannerNet(GNNConfig(hidden=16, hypotheses=4, max_step_rad=0.3))
    start = {k: v.clone() for k, v in init.state_dict().items()}
    settings = training.TrainSettings(epochs=1, hidden=16, batch_size=32, val_fraction=0.0, samples_per_epoch=64)
    tuned = training.train(data, robot, settings, step_rad=0.3, init=init).net
    assert tuned.config.hypotheses == 4 and tuned.step.out_features == 4
    moved = (tuned.state_dict()["step.weight"] - start["step.weight"]).abs().max()
    assert 0 < moved < 0.1  # the init's step head, fine-tuned (a new one would start anywhere)
    asked = training.train(data, robot, replace(settings, hypotheses=7), step_rad=0.3,
                           init=GraphPlannerNet(GNNConfig(hidden=16, hypotheses=4, max_step_rad=0.3))).net
    assert asked.config.hypotheses == 7
