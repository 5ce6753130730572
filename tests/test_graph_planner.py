"""Expert paths, imitation training and the `graph` planner, on tiny data made here."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from conftest import DISASSEMBLY, STATIC
from hrcplan import planning
from hrcplan import workspace as wsmod
from hrcplan.collision import CollisionChecker
from hrcplan_gnn.datasets import DatasetSettings, load_expert_data, make_dataset, random_workspace
from hrcplan.planning import PlanningProblem, solve
from hrcplan.robot import load_robot
from hrcplan_gnn import training
from hrcplan_gnn.planner import GraphPlanner, shipped_dir


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory):
    out = tmp_path_factory.mktemp("expert") / "paths.npz"
    rng = np.random.default_rng(0)
    wss = [random_workspace(rng, i) for i in range(3)]
    summary = make_dataset(wss, out, DatasetSettings(per_workspace=3, human_fraction=0.0, oracle_time_s=1.0,
                                                     shortcut_attempts=20))
    return out, summary


def test_expert_paths_are_valid_steps(tiny_data):
    out, summary = tiny_data
    data = load_expert_data(out)
    assert summary["paths"] == len(data.paths) >= 6 and len(data.scenes) == 3
    robot = load_robot()
    for scene_index, path in zip(data.path_scene, data.paths):
        from hrcplan_gnn.datasets import scene_from_record

        obstacles, arm = scene_from_record(data.scenes[scene_index])
        checker = CollisionChecker(robot, obstacles, arm, threads=1)
        assert checker.path_valid(path, 0.01)
        assert np.abs(np.diff(path, axis=0)).max() <= 0.3 + 1e-9  # resampled to the step


def test_dataset_resumes_from_its_shards(tiny_data):
    out, summary = tiny_data
    rng = np.random.default_rng(0)
    wss = [random_workspace(rng, i) for i in range(3)]
    again = make_dataset(wss, out, DatasetSettings(per_workspace=3, human_fraction=0.0))
    assert again["resumed_shards"] == 3 and again["paths"] == summary["paths"]


def test_training_learns_more_than_the_straight_line(tiny_data):
    out, _ = tiny_data
    data = load_expert_data(out)
    robot = load_robot()
    settings = training.TrainSettings(epochs=40, hidden=32, batch_size=32, patience=40, val_fraction=0.0, lr=3e-3)
    result = training.train(data, robot, settings, step_rad=0.3)
    losses = [h["train_loss"] for h in result.history]
    assert losses[-1] < 0.5 * losses[0]
    samples = training.build_samples(data, robot)
    learned = training.evaluate(result.net, samples)
    straight = training.straight_line_loss(samples, 0.3)
    print(learned, straight)
    assert learned["top1"] < straight  # the hypothesis it ranks first beats the straight step
    assert learned["best_of"] < 0.5 * straight  # and one of its hypotheses is near the expert's step


def test_split_holds_out_whole_workspaces(tiny_data):
    data = load_expert_data(tiny_data[0])
    train_ids, val_ids = training.split_by_workspace(data, 0.34, seed=0)
    names = lambda ids: {data.scenes[i]["workspace"] for i in ids}  # noqa: E731
    assert val_ids.size and not names(train_ids) & names(val_ids)


@pytest.fixture(scope="module")
def tiny_planner(tiny_data, tmp_path_factory):
    data = load_expert_data(tiny_data[0])
    result = training.train(data, load_robot(), training.TrainSettings(epochs=3, hidden=16), step_rad=0.3)
    folder = tmp_path_factory.mktemp("gnn")
    training.save(result.net, folder, {"test": True})
    return GraphPlanner(folder)


def test_planner_is_complete_through_repair(tiny_planner):
    """On a task whose straight line is blocked, the planner returns a path the core validates."""
    ws = wsmod.load(STATIC[0])
    robot = load_robot()
    checker = CollisionChecker(robot, ws.obstacles, threads=1)
    start, goal = np.array(ws.task.start), np.array(ws.task.goal)
    assert not checker.motion_valid(start, goal, 0.02)
    outcome = solve(tiny_planner, PlanningProblem(checker, start, goal, 10.0, 0))
    assert outcome.success, outcome.validation.reason
    stats = outcome.result.stats
    assert stats["network_calls"] > 0
    unrepaired = stats["neural_path"] and not stats["replanned_segments"] and not stats["fallback_segments"]
    assert stats["neural_only_with_random"] == unrepaired
    assert stats["neural_only"] == (unrepaired and stats["random_steps"] == 0)


def test_a_path_random_steps_made_is_not_neural_only(tiny_planner):
    """The straight-step proposer stays on the blocked straight line, so any path its branches make
    needs random steps: it may count "with random candidates", never as neural-only (the old accounting
    counted it as neural-only)."""
    ws = wsmod.load(STATIC[0])
    checker = CollisionChecker(load_robot(), ws.obstacles, threads=1)
    start, goal = np.array(ws.task.start), np.array(ws.task.goal)
    ablation = GraphPlanner(tiny_planner.weights, proposer="straight", replan_depth=0, max_iters=200, budget=20.0)
    connected = 0
    for seed in range(3):
        stats = ablation.plan(PlanningProblem(checker, start, goal, 10.0, seed)).stats
        assert not stats["neural_only"]
        if stats["neural_path"]:
            assert stats["random_steps"] > 0
        connected += stats["neural_only_with_random"]
    assert connected  # random steps did make paths: they are what the old measure counted


def test_a_free_straight_line_is_trivial_and_asks_no_network(tiny_planner):
    ws = wsmod.load(STATIC[0])
    checker = CollisionChecker(load_robot(), ws.obstacles, threads=1)
    rng = np.random.default_rng(3)
    while True:
        q0 = rng.uniform(-1, 1, 6)
        q1 = q0 + rng.uniform(-0.2, 0.2, 6)
        if checker.motion_valid(q0, q1, 0.01):
            break
    outcome = solve(tiny_planner, PlanningProblem(checker, q0, q1, 5.0, 0))
    stats = outcome.result.stats
    assert outcome.success and stats["trivial"] and stats["network_calls"] == 0 and not stats["neural_only"]


def test_a_path_the_fallback_closed_is_not_neural_only(tiny_data, tmp_path):
    """With no neural iterations allowed, only the fallback can make the path: stats must say so."""
    data = load_expert_data(tiny_data[0])
    result = training.train(data, load_robot(), training.TrainSettings(epochs=1, hidden=16), step_rad=0.3)
    training.save(result.net, tmp_path, {"test": True})
    planner = GraphPlanner(tmp_path, max_iters=0, replan_depth=0)
    ws = wsmod.load(STATIC[0])
    checker = CollisionChecker(load_robot(), ws.obstacles, threads=1)
    start, goal = np.array(ws.task.start), np.array(ws.task.goal)
    outcome = solve(planner, PlanningProblem(checker, start, goal, 10.0, 0))
    stats = outcome.result.stats
    assert outcome.success, outcome.validation.reason
    assert not stats["trivial"] and not stats["neural_path"] and not stats["neural_only"]
    assert stats["fallback_segments"] >= 1 and stats["fallback_time_s"] > 0


def test_a_gap_the_fallback_cannot_close_leaves_the_whole_query_to_it(tiny_planner, monkeypatch):
    """When the fallback fails on the gap between the branches (its ends may be trapped), it gets
    the whole query, start to goal, in the time left, and the plan succeeds."""
    ws = wsmod.load(STATIC[0])
    checker = CollisionChecker(load_robot(), ws.obstacles, threads=1)
    start, goal = np.array(ws.task.start), np.array(ws.task.goal)
    real, asked = GraphPlanner._fallback, []

    def fallback(problem, q0, q1, deadline, resolution_rad, share=1.0):
        whole = np.array_equal(q0, start) and np.array_equal(q1, goal)
        asked.append((whole, share))
        return real(problem, q0, q1, deadline, resolution_rad, share) if whole else None

    monkeypatch.setattr(GraphPlanner, "_fallback", staticmethod(fallback))
    planner = GraphPlanner(tiny_planner.weights, max_iters=3, replan_depth=0)
    outcome = solve(planner, PlanningProblem(checker, start, goal, 20.0, 0))
    assert outcome.success, outcome.validation.reason
    assert asked[0] == (False, 0.5) and asked[-1] == (True, 1.0)
    assert outcome.result.stats["fallback_segments"] == len(asked)


def test_the_ablation_runs_the_same_planner_without_the_network(tiny_planner):
    ws = wsmod.load(STATIC[0])
    checker = CollisionChecker(load_robot(), ws.obstacles, threads=1)
    start, goal = np.array(ws.task.start), np.array(ws.task.goal)
    ablation = GraphPlanner(tiny_planner.weights, proposer="straight")
    outcome = solve(ablation, PlanningProblem(checker, start, goal, 10.0, 0))
    stats = outcome.result.stats
    assert outcome.success and stats["network_calls"] == 0 and stats["candidates"] > 0


def test_graph_is_registered_like_any_plugin():
    assert "graph" in planning.discover()
    assert planning.get_planner("graph").name == "graph"


@pytest.mark.skipif(not (shipped_dir() / "model.pt").exists(), reason="no shipped graph-planner weights")
def test_shipped_graph_with_prediction_keeps_the_margin(cli):
    run = cli("plan", DISASSEMBLY, "--planner", "graph", "--with-prediction")
    assert run.code == 0, run.stderr
    doc = run.json()
    assert doc["success"] and doc["validated"] and doc["with_prediction"]
    assert doc["min_clearance_to_predicted_samples_m"] >= 0.0
    # the plan reports the radius it widened the arm by: predict's capsule radius, same samples and seed
    from hrcplan.human.motions import observation
    from hrcplan.human.predictor import load_shipped

    ws, shipped = wsmod.load(DISASSEMBLY), load_shipped()
    pred = shipped.predict(observation(ws.human), 5, ws.planning.seed, (ws.human.upper_arm_length, ws.human.forearm_length))
    reported = doc["prediction"]
    assert reported["interval_variant"] == shipped.calibration["variant"]
    assert np.allclose(reported["capsule_radius_m"], pred.capsule_radius_m[:reported["steps"]], atol=1e-9)


def test_train_planner_cli(tiny_data, cli, tmp_path):
    torch.manual_seed(0)
    run = cli("train", "planner", "--data", tiny_data[0], "--out", tmp_path / "m", "--epochs", "2", "--hidden", "16")
    assert run.code == 0, run.stderr
    assert run.json()["schema"] == "hrcplan.train.planner/1" and (tmp_path / "m" / "model.pt").exists()
    net, meta = training.load(tmp_path / "m")
    assert meta["seed"] == 0 and "metrics" in meta
    card = (tmp_path / "m" / "model_card.md").read_text()  # hrcplan.learning's writer, the predictor's too
    assert "## Made by" in card and "expert paths 9" in card and "straight step toward the goal (baseline)" in card


def test_candidates_checked_lazily_choose_what_checking_all_would():
    """first_valid checks states a few at a time in rank order; its choice is the first candidate
    whose state and motion are valid, as checking every candidate gives, and it checks fewer."""
    from hrcplan_gnn.planner import first_valid

    ws = wsmod.load(STATIC[0])
    validity = planning.Validity(CollisionChecker(load_robot(), ws.obstacles, threads=1))
    rng = np.random.default_rng(1)
    tips = np.array([ws.task.start, ws.task.goal], float)
    rejected = invalid = 0
    for _ in range(10):
        cands = tips[:, None] + rng.normal(0, 0.4, (2, 10, 6))
        stats = {"rejected_states": 0, "rejected_motions": 0}
        chosen = first_valid(validity, tips, cands, 0.02, stats)
        for b in range(2):
            ok = [i for i in range(10) if validity.valid_batch(cands[b, i:i + 1])[0]
                  and validity.motion_valid(tips[b], cands[b, i], 0.02)]
            assert chosen[b] == (ok[0] if ok else None)
        rejected += stats["rejected_states"]
        invalid += int((~validity.valid_batch(cands.reshape(-1, 6))).sum())
    assert rejected < invalid  # the states ranked below a chosen candidate were not checked


class _HalfSpace:
    """A stub checker: a configuration is valid iff its first joint is <= 0 (a convex set, so a
    straight motion is valid iff its ends are)."""

    def valid_batch(self, qs):
        return np.asarray(qs)[:, 0] <= 0

    def motion_valid(self, a, b, resolution_rad):
        return bool(a[0] <= 0 and b[0] <= 0)


def test_a_stuck_branch_asks_the_proposer_again_before_a_random_step():
    """_choose: when no proposal toward the other tip is valid, the proposer's step toward another
    target is taken (stage 1, a proposer step) and the random candidate only without retry."""
    from types import SimpleNamespace

    from hrcplan_gnn.planner import _choose

    asked = []

    def retry(q, targets):
        asked.append(len(q))
        return q[:, None] + np.array([-0.2, 0, 0, 0, 0, 0])  # valid: first joint goes negative

    proposals = SimpleNamespace(rng=np.random.default_rng(0), retry=retry)
    tips = np.zeros((2, 6))
    branches = [[tips[0]], [tips[1]]]
    cands = np.zeros((2, 3, 6))
    cands[:, :2, 0] = 0.2  # the two proposals: invalid
    cands[:, 2, 0] = -0.1  # the random candidate: valid
    for retry_on, stage in ((True, 1), (False, 2)):
        stats = {"rejected_states": 0, "rejected_motions": 0}
        chosen = _choose(proposals, _HalfSpace(), branches, tips, cands, 2, 0.02, stats, retry_on)
        assert [c[0] for c in chosen] == [stage, stage]
        assert stats["rejected_states"] == 4  # both proposals of both branches were checked first
    assert asked == [4]  # one call: 2 branches x (the other root, a random node of the other branch)


def test_a_shortcut_only_the_finer_check_rejects_is_redone_not_repaired(tiny_planner, monkeypatch):
    """A shortcut path valid at the planning resolution but not at the core's is shortcut again at
    the core's resolution (no repair, so it can stay neural-only); without that, repair re-plans."""
    import hrcplan_gnn.planner as gp

    ws = wsmod.load(STATIC[0])
    checker = CollisionChecker(load_robot(), ws.obstacles, threads=1)
    start, goal = np.array(ws.task.start), np.array(ws.task.goal)
    problem = PlanningProblem(checker, start, goal, 10.0, 0)
    fine = planning.validation_resolution(problem)
    real = gp.shortcut
    # at the planning resolution the "shortcut" is the blocked straight line, at the core's the real one
    monkeypatch.setattr(gp, "shortcut", lambda path, ch, res, *a, **k: np.array([path[0], path[-1]])
                        if res > fine else real(path, ch, res, *a, **k))
    for fine_shortcut in (True, False):
        planner = GraphPlanner(tiny_planner.weights, fine_shortcut=fine_shortcut, max_iters=200, budget=20.0)
        outcome = solve(planner, problem)
        stats = outcome.result.stats
        assert outcome.success, outcome.validation.reason
        repaired = stats["replanned_segments"] + stats["fallback_segments"]
        assert (repaired == 0) if fine_shortcut else (repaired > 0)


def test_contraction_and_shortcuts_stop_at_the_deadline():
    """Past its deadline, contraction keeps the waypoints and shortcutting tries nothing; before it
    both shorten a detour whose corner is not needed."""
    import time

    from hrcplan.paths import contract, shortcut

    ws = wsmod.load(STATIC[0])
    validity = planning.Validity(CollisionChecker(load_robot(), ws.obstacles, threads=1))
    rng = np.random.default_rng(0)
    while True:
        q0 = rng.uniform(-1, 1, 6)
        q1 = q0 + rng.uniform(-0.3, 0.3, 6)
        if validity.motion_valid(q0, q1, 0.02) and validity.motion_valid(q0, (q0 + q1) / 2 + 0.05, 0.02) \
                and validity.motion_valid((q0 + q1) / 2 + 0.05, q1, 0.02):
            break
    path = np.array([q0, (q0 + q1) / 2 + 0.05, q1])
    past = time.perf_counter() - 1.0
    np.testing.assert_array_equal(contract(path, validity, 0.02, deadline=past), path)
    np.testing.assert_array_equal(shortcut(path, validity, 0.02, np.random.default_rng(0), 20, deadline=past), path)
    assert len(contract(path, validity, 0.02)) == 2


class _CheckClock:
    """A clock (s) that advances only when the world is checked: ``cost_s`` per sample, so a planner's
    time depends on the checks it makes, not on the machine's load."""

    def __init__(self, checker: CollisionChecker, cost_s: float = 1e-3):
        self.now = 0.0
        for name in ("valid_batch", "all_valid"):  # the Validity a planner gets checks through these
            setattr(checker, name, self._ticking(getattr(checker, name), cost_s))

    def _ticking(self, real, cost_s: float):
        def ticking(qs):
            self.now += cost_s * len(np.atleast_2d(qs))
            return real(qs)

        return ticking

    def __call__(self) -> float:
        return self.now


def _phases_of_a_plan(planner_module, monkeypatch, make_planner, problem, clock, limit_s):
    """Plan with ``limit_s`` on ``clock``: the result and the (phase, time entered) the planner went through."""
    entered = []

    class Recorded(planner_module.Deadline):
        def enter(self, phase):
            entered.append((phase, self.clock()))
            super().enter(phase)

    monkeypatch.setattr(planner_module, "Deadline", Recorded)
    start = clock()
    result = make_planner().plan(problem.replace(time_limit_s=limit_s))
    return result, [(p, t - start) for p, t in entered]


def test_every_phase_stops_at_the_deadline(tiny_planner, monkeypatch):
    """With a clock that counts checked samples, a deadline put in the middle of each phase a plan
    without a deadline goes through stops the plan in that phase, within one batched check of the
    limit, with an honest failure that says the time limit was reached."""
    from hrcplan_gnn import planner as planner_module
    from hrcplan_gnn.deadline import MAX_BATCH

    ws = wsmod.load(STATIC[0])
    checker = CollisionChecker(load_robot(), ws.obstacles, threads=1)
    clock = _CheckClock(checker)
    problem = PlanningProblem(checker, np.array(ws.task.start), np.array(ws.task.goal), 120.0, 0)
    make = lambda: GraphPlanner(tiny_planner.weights, clock=clock)  # noqa: E731
    free, phases = _phases_of_a_plan(planner_module, monkeypatch, make, problem, clock, 120.0)
    assert free.success and not free.stats["time_limit_reached"] and free.stats["time_limit_phase"] is None
    ends = [t for _, t in phases[1:]] + [free.planning_time_s]
    spans = [(p, t0, t1) for (p, t0), t1 in zip(phases, ends) if t1 - t0 > 2 * MAX_BATCH * 1e-3 and p != "fallback"]
    assert {"neural planning", "repair", "shortcut", "final check"} <= {p for p, _, _ in spans}, phases
    for phase, t0, t1 in spans:
        limit = (t0 + t1) / 2
        result, _ = _phases_of_a_plan(planner_module, monkeypatch, make, problem, clock, limit)
        stats = result.stats
        assert not result.success and len(result.path) == 0, phase
        assert stats["time_limit_reached"] and stats["time_limit_phase"] == phase
        assert limit <= result.planning_time_s <= limit + MAX_BATCH * 1e-3 + 1e-9, (phase, result.planning_time_s)


def test_the_fallback_gets_only_the_time_left(tiny_planner, monkeypatch):
    """The fallback is handed the time left on the planner's clock, and a plan that used it all fails
    with the time limit reached."""
    from hrcplan_gnn import planner as planner_module

    ws = wsmod.load(STATIC[0])
    checker = CollisionChecker(load_robot(), ws.obstacles, threads=1)
    clock = _CheckClock(checker)
    given = []

    class Spends:  # a fallback that uses all the time it is given and finds nothing
        def plan(self, sub):
            given.append((sub.time_limit_s, deadline_at[0] - clock()))
            clock.now += sub.time_limit_s
            return planning.PlanResult(np.zeros((0, 6)), False, sub.time_limit_s)

    deadline_at = []

    class Kept(planner_module.Deadline):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            deadline_at.append(self.at)

    monkeypatch.setattr(planner_module, "get_planner", lambda name: Spends())
    monkeypatch.setattr(planner_module, "Deadline", Kept)
    planner = GraphPlanner(tiny_planner.weights, max_iters=0, replan_depth=0, clock=clock)
    result = planner.plan(PlanningProblem(checker, np.array(ws.task.start), np.array(ws.task.goal), 2.0, 0))
    assert given and all(0 < limit <= left + 1e-12 for limit, left in given)
    assert not result.success and result.stats["time_limit_reached"] and result.stats["fallback_segments"] >= 1
    assert result.planning_time_s <= 2.0 + 1e-9


def test_the_benchmark_workspaces_cannot_enter_training():
    from hrcplan.errors import InputError
    from hrcplan_gnn.datasets import HELD_OUT
    from hrcplan_gnn.pipeline import expert_workspaces

    held = [p for p in STATIC if any(h in p.stem for h in HELD_OUT)]
    assert len(held) == len(HELD_OUT)
    with pytest.raises(InputError, match="held out"):
        expert_workspaces(held[:1])


@pytest.mark.parametrize("fine_shortcut", [False, True])
def test_the_planner_checks_a_valid_shortcut_path_at_the_core_s_resolution_once(tiny_planner, monkeypatch,
                                                                                fine_shortcut):
    """Neither the shipped planner nor one without the fine re-shortcut (fine_shortcut=False) checks a path
    the core's resolution accepts twice, so the benchmark's times compare the two fairly."""
    from hrcplan_gnn.deadline import TimedValidity

    ws = wsmod.load(STATIC[0])
    checker = CollisionChecker(load_robot(), ws.obstacles, threads=1)
    problem = PlanningProblem(checker, np.array(ws.task.start), np.array(ws.task.goal), 10.0, 0)
    fine, real, calls = planning.validation_resolution(problem), TimedValidity.first_invalid, []

    def counted(self, path, resolution_rad):
        calls.append(resolution_rad)
        return real(self, path, resolution_rad)

    monkeypatch.setattr(TimedValidity, "first_invalid", counted)
    outcome = solve(GraphPlanner(tiny_planner.weights, fine_shortcut=fine_shortcut, max_iters=200, budget=20.0),
                    problem)
    assert outcome.success, outcome.validation.reason
    assert calls.count(fine) == 1


def test_follow_order_puts_progress_first_then_the_branch_s_own_direction():
    from hrcplan_gnn.planner import follow_order

    steps = np.array([[0.0, -0.3], [0.3, 0.0], [0.0, 0.3], [-0.3, 0.0]])
    last = np.array([0.0, 0.3])  # the branch went up
    assert list(follow_order(steps, np.array([-1.0, -1.0, -1.0, -1.0]), last)) == [2, 1, 3, 0]
    assert list(follow_order(steps, np.array([-1.0, 0.1, -1.0, 0.2]), last)) == [1, 3, 2, 0]


class _Wall:
    """A stub 2-joint checker: the wall |x| < 0.1, |y| < 0.6 is blocked; motions sampled at the resolution."""

    def valid_batch(self, qs):
        qs = np.asarray(qs)
        return ~((np.abs(qs[:, 0]) < 0.1) & (np.abs(qs[:, 1]) < 0.6))

    def motion_valid(self, a, b, resolution_rad):
        n = int(np.ceil(np.abs(b - a).max() / resolution_rad)) + 1
        return bool(self.valid_batch(a + np.linspace(0, 1, n)[:, None] * (b - a)).all())


class _Flipping:
    """A stub proposer whose ranking flips sides every call (as a network's may while the other tip
    moves): the straight step, then 60 and 90 degrees off it, up first on even calls, down on odd."""

    max_step = 0.3

    def __init__(self):
        self.rng, self.calls = np.random.default_rng(0), 0

    def retry(self, q, targets):
        return self(q, targets, None)[0]

    def __call__(self, q, targets, spread):
        self.calls += 1
        d = targets - q
        d = 0.3 * d / np.linalg.norm(d, axis=1, keepdims=True)
        rot = lambda a: np.stack([d[:, 0] * np.cos(a) - d[:, 1] * np.sin(a),  # noqa: E731
                                  d[:, 0] * np.sin(a) + d[:, 1] * np.cos(a)], -1)
        steps = [d]
        for a in np.radians([60, 90]):
            pair = [rot(a), rot(-a)]
            up = (pair[0][:, 1] > pair[1][:, 1])[:, None]
            first, second = np.where(up, pair[0], pair[1]), np.where(up, pair[1], pair[0])
            steps += [first, second] if self.calls % 2 else [second, first]
        steps = np.stack(steps, 1)
        return q[:, None] + steps, steps.shape[1]


def test_a_branch_that_makes_no_progress_follows_its_side_around_the_obstacle():
    """With a ranking that flips sides, the tips slide up and down the wall and never meet; with
    ``follow`` they keep going one way, pass the wall's end and connect, with proposer steps only."""
    from hrcplan_gnn.deadline import Deadline
    from hrcplan_gnn.planner import neural_bidirectional

    for follow, connects in ((0, False), (2, True)):
        stats = {"rejected_states": 0, "rejected_motions": 0, "proposer_steps": 0, "random_steps": 0}
        path, connected = neural_bidirectional(_Flipping(), _Wall(), np.array([-0.9, 0.0]), np.array([0.9, 0.0]),
                                               0.02, 60, Deadline(30.0), stats, follow=follow)
        assert connected == connects
        if connects:
            assert _Wall().valid_batch(path).all() and stats["random_steps"] == 0


class _OneLongMotion:
    """A stub 2-joint checker: every state is free, motions of at most 0.3 rad are valid and of the
    longer ones only ``pair``'s (either way)."""

    def __init__(self, pair):
        self.pair = {tuple(np.round(p, 6)) for p in pair}

    def valid_batch(self, qs):
        return np.ones(len(qs), bool)

    def motion_valid(self, a, b, resolution_rad):
        return bool(np.abs(b - a).max() <= 0.3 + 1e-9 or {tuple(np.round(a, 6)), tuple(np.round(b, 6))} == self.pair)


class _Up:
    """A stub proposer: one step, 0.3 rad up the second joint, whatever the target."""

    max_step = 0.3
    rng = np.random.default_rng(0)

    def retry(self, q, targets):
        return q[:, None] + np.array([0.0, 0.3])

    def __call__(self, q, targets, spread):
        return self.retry(q, targets), 1


def test_branches_whose_tips_never_meet_are_joined_where_two_earlier_nodes_see_each_other():
    """``join``: when the budget ends, two nodes of the two branches that a straight valid motion
    joins (never a tip and the other branch's node nearest to it, which is all the iterations
    check) connect the branches; without it the gap is left to repair."""
    from hrcplan_gnn.deadline import Deadline
    from hrcplan_gnn.planner import neural_bidirectional

    start, goal = np.array([-1.0, 0.0]), np.array([1.0, 0.0])
    a1, b3 = start + [0, 0.3], goal + [0, 0.9]
    checker = _OneLongMotion((a1, b3))
    for join in (False, True):
        stats = {"rejected_states": 0, "rejected_motions": 0, "proposer_steps": 0, "random_steps": 0}
        path, connected = neural_bidirectional(_Up(), checker, start, goal, 0.02, 5, Deadline(30.0), stats, join=join)
        assert connected == join
        if join:
            assert np.allclose(path, [start, a1, b3, goal + [0, 0.6], goal + [0, 0.3], goal])
            assert all(checker.motion_valid(p, q, 0.02) for p, q in zip(path[:-1], path[1:]))


class _Block(_Wall):
    """A stub 2-joint checker: the box 0.5 < x < 0.9, |y| < 0.1 is blocked."""

    def valid_batch(self, qs):
        qs = np.asarray(qs)
        return ~((qs[:, 0] > 0.5) & (qs[:, 0] < 0.9) & (np.abs(qs[:, 1]) < 0.1))


class _StraightOrUp:
    """A stub proposer: the 0.3 rad step toward the target, then one random candidate 0.3 rad up."""

    max_step = 0.3
    rng = np.random.default_rng(0)

    def retry(self, q, targets):
        d = targets - q
        return (q + 0.3 * d / np.linalg.norm(d, axis=1, keepdims=True))[:, None]

    def __call__(self, q, targets, spread):
        return np.concatenate([self.retry(q, targets), (q + [0.0, 0.3])[:, None]], axis=1), 1


def test_with_wait_a_blocked_branch_waits_for_the_other_s_move_instead_of_a_random_step():
    from hrcplan_gnn.deadline import Deadline
    from hrcplan_gnn.planner import neural_bidirectional

    for wait in (False, True):
        stats = {"rejected_states": 0, "rejected_motions": 0, "proposer_steps": 0, "random_steps": 0}
        neural_bidirectional(_StraightOrUp(), _Block(), np.array([-1.0, 0.0]), np.array([1.0, 0.0]), 0.02, 1,
                             Deadline(30.0), stats, retry=True, wait=wait)
        assert (stats["proposer_steps"], stats["random_steps"]) == ((1, 0) if wait else (1, 1))


class _Counting(_Block):
    """:class:`_Block`, recording every state it is asked about."""

    def __init__(self):
        self.seen = []

    def valid_batch(self, qs):
        self.seen += [tuple(np.round(q, 6)) for q in np.asarray(qs)]
        return super().valid_batch(qs)


def test_a_waiting_branch_s_random_candidates_are_never_checked():
    """With ``wait``, the blocked branch (its straight step and retry in the box) waits while the other
    moves: its random candidate (1, 0.3) is not checked; without ``wait`` it is, and taken."""
    from hrcplan_gnn.deadline import Deadline
    from hrcplan_gnn.planner import neural_bidirectional

    for wait in (False, True):
        checker = _Counting()
        stats = {"rejected_states": 0, "rejected_motions": 0, "proposer_steps": 0, "random_steps": 0}
        neural_bidirectional(_StraightOrUp(), checker, np.array([-1.0, 0.0]), np.array([1.0, 0.0]), 0.02, 1,
                             Deadline(30.0), stats, retry=True, wait=wait)
        assert ((1.0, 0.3) in checker.seen) == (not wait)


class _SameFirstJoint(_OneLongMotion):
    """A stub 2-joint checker: every state is free, motions of at most 0.3 rad or keeping the first joint are valid."""

    def __init__(self):
        pass

    def motion_valid(self, a, b, resolution_rad):
        return bool(np.abs(b - a).max() <= 0.3 + 1e-9 or a[0] == b[0])


def test_branches_that_cannot_be_joined_come_back_contracted_for_repair():
    """``join`` failing: the branches come back contracted (each to its root and tip, the gap between
    the tips), so repair does not contract them a second time; without ``join`` they come back whole."""
    from hrcplan_gnn.deadline import Deadline
    from hrcplan_gnn.planner import neural_bidirectional

    start, goal = np.array([-1.0, 0.0]), np.array([1.0, 0.0])
    for join in (False, True):
        stats = {"rejected_states": 0, "rejected_motions": 0, "proposer_steps": 0, "random_steps": 0}
        path, connected = neural_bidirectional(_Up(), _SameFirstJoint(), start, goal, 0.02, 5, Deadline(30.0), stats,
                                               join=join)
        assert not connected
        assert np.allclose(path, [start, start + [0, 1.5], goal + [0, 1.5], goal] if join
                           else [start + [0, 0.3 * i] for i in range(6)] + [goal + [0, 0.3 * i] for i in range(5, -1, -1)])
