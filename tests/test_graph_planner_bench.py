"""benchmarks/graph_planner.py --merge: per-workspace outputs of one kind merge; others are refused."""

import argparse
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

SPEC = importlib.util.spec_from_file_location(
    "graph_planner_bench", Path(__file__).resolve().parents[1] / "benchmarks" / "graph_planner.py")
bench = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(bench)


def _output(tmp_path, workspace, person=True, seed=0):
    rows = [{"workspace": f"static_{workspace}", "scenario": k, "planner": "graph"} for k in range(2)]
    path = tmp_path / f"{workspace}_{person}_{seed}.json"
    path.write_text(json.dumps({"schema": "hrcplan.bench.graph_planner/1", "person": person, "seed": seed,
                                "time_limit_s": 5.0, "scenarios": 2, "runs": rows}))
    return str(path)


def _merge(*files, person=False):
    ap = argparse.ArgumentParser()
    args = argparse.Namespace(merge=list(files), person=person, seed=0, time_limit=5.0, scenarios=20)
    return bench.merged(ap, args), args


def test_outputs_of_one_kind_merge_and_give_their_settings(tmp_path):
    (rows, filtered), args = _merge(_output(tmp_path, "03_boxes"), _output(tmp_path, "07_pipes"))
    assert len(rows) == 4 and filtered == {} and args.person_scene == "union" and args.oracle_time == 0 and args.person is True and args.scenarios == 2
    assert args.commands == [f"--scenarios 2 --time-limit 5 --seed 0 --person --person-scene union --only {w}"  # none recorded
                             for w in ("03_boxes", "07_pipes")]


@pytest.mark.parametrize("second, person", [("static", False), ("seed", False), ("same", False), ("person", True)])
def test_outputs_of_different_kinds_or_the_same_queries_are_refused(tmp_path, capsys, second, person):
    first = _output(tmp_path, "03_boxes", person=second != "person")
    other = {"static": _output(tmp_path, "07_pipes", person=False), "seed": _output(tmp_path, "07_pipes", seed=1),
             "same": first, "person": _output(tmp_path, "07_pipes", person=False)}[second]
    with pytest.raises(SystemExit) as exit_:
        _merge(first, other, person=person)
    assert exit_.value.code == 2 and "--merge" in capsys.readouterr().err


def test_an_output_without_runs_is_refused(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"schema": "hrcplan.bench.graph_planner/1"}))
    with pytest.raises(SystemExit) as exit_:
        _merge(str(bad))
    assert exit_.value.code == 2 and "with runs" in capsys.readouterr().err


def test_outputs_with_another_person_scene_or_oracle_filter_are_refused(tmp_path, capsys):
    first = _output(tmp_path, "03_boxes")
    for key, value in (("person_scene", "samples"), ("oracle_time_s", 10.0)):
        second = _output(tmp_path, "07_pipes")
        doc = json.loads(Path(second).read_text())
        doc[key] = value  # the first, written before these keys, is the calibrated union, unfiltered
        Path(second).write_text(json.dumps(doc))
        with pytest.raises(SystemExit) as exit_:
            _merge(first, second, person=True)
        assert exit_.value.code == 2 and key in capsys.readouterr().err


def test_merged_oracle_counts_take_each_workspaces_longest_run(tmp_path):
    files = []
    for name, ws, tried in (("a", "03_boxes", 22), ("b", "07_pipes", 20), ("c", "03_boxes", 30)):
        rows = [{"workspace": f"static_{ws}", "scenario": k + (20 if name == "c" else 0), "planner": "graph"}
                for k in range(2)]
        path = tmp_path / f"{name}.json"
        path.write_text(json.dumps({"schema": "hrcplan.bench.graph_planner/1", "person": True, "seed": 0,
                                    "time_limit_s": 5.0, "scenarios": 2, "person_scene": "samples",
                                    "oracle_time_s": 10.0, "runs": rows,
                                    "oracle_filter": {f"static_{ws}": {"tried": tried, "unsolved_by_oracle": tried - 20}}}))
        files.append(str(path))
    (rows, filtered), args = _merge(*files, person=True)
    assert args.oracle_time == 10.0 and args.person_scene == "samples"
    assert filtered == {"static_03_boxes": {"tried": 30, "unsolved_by_oracle": 10},
                        "static_07_pipes": {"tried": 20, "unsolved_by_oracle": 0}}


def _workspace(stem):
    from hrcplan import workspace
    from hrcplan.experiments import harness

    return workspace.load(next(p for p in harness.shipped_workspaces("static") if p.stem == stem))


def test_the_oracle_keeps_the_pairs_it_solves_in_order(monkeypatch):
    checker = bench.person_checker(_workspace("03_boxes"), None, "samples")
    answers = iter([True, False, True, True])
    monkeypatch.setattr(bench.harness, "solve_safely", lambda planner, problem: argparse.Namespace(success=next(answers)))
    pairs = [(np.full(6, k, float), np.full(6, k + 0.5)) for k in range(5)]
    kept, tried = bench.solvable_pairs(checker, pairs, 3, 10.0, 0, 0.02)
    assert [p[0][0] for p in kept] == [0, 2, 3] and tried == 4
    assert bench.solvable_pairs(checker, pairs, 3, 0.0, 0, 0.02) == (pairs[:3], 0)


def test_the_corner_has_room_beside_the_predicted_samples_but_not_their_calibrated_union():
    ws = _workspace("11_corner")
    seed = bench.harness.scenario_seed(0, ws.name)
    qs = np.random.default_rng(0).uniform(-np.pi, np.pi, (300, 6))
    free = {kind: bench.person_checker(ws, bench.person_arm(ws, seed, kind), kind).valid_batch(qs).mean()
            for kind in bench.PERSON_SCENES}
    samples = bench.person_arm(ws, seed, "samples")
    assert samples.samples == 5 and not samples.extra_radius.any()
    assert free["samples"] > 0.1 and free["union"] < 0.01


def _card_section(card, scene, person=True, oracle_time=0.0, time_s=None):
    args = argparse.Namespace(card=str(card), person=person, person_scene=scene, scenarios=1, time_limit=5.0, seed=0,
                              oracle_time=oracle_time)
    row = {"runs": 1, "success_rate": 1.0, "median_planning_time_s": time_s or (0.5 if scene == "samples" else 0.25),
           "median_ee_path_length_m": 1.0}
    filtered = {"static_03_boxes": {"tried": 2, "unsolved_by_oracle": 1}} if oracle_time else {}
    bench.write_card_section(args, {"rrt": row}, {"queries": 1, "unsolved_by_any_planner": 0},
                             {("static_03_boxes", 0)}, filtered)


def test_a_samples_run_replaces_its_own_card_section_not_the_union_one(tmp_path):
    card = tmp_path / "card.md"
    card.write_text("# card\n")
    for scene in ("union", "samples", "samples"):
        _card_section(card, scene)
    text = card.read_text()
    assert text.count("## Planning benchmark") == 2 and "0.250" in text and text.count("0.500") == 1


def test_a_static_run_on_oracle_solved_queries_keeps_the_unfiltered_section(tmp_path):
    card = tmp_path / "card.md"
    card.write_text("# card\n")
    for oracle_time, time_s in ((0.0, 0.125), (10.0, 0.375), (10.0, 0.875)):
        _card_section(card, None, person=False, oracle_time=oracle_time, time_s=time_s)
    text = card.read_text()
    assert "## Planning benchmark, static\n" in text and "## Planning benchmark, static, queries the oracle solves\n" in text
    assert text.count("## Planning benchmark") == 2 and "0.125" in text and "0.375" not in text and "0.875" in text


@pytest.mark.parametrize("argv, message", [(["--weights", "nope"], "--weights: nope"),
                                           (["--baseline-weights", "nope"], "--baseline-weights: nope"),
                                           (["--person-scene", "union"], "only with --person")])
def test_wrong_options_are_refused_before_any_run(monkeypatch, capsys, argv, message):
    monkeypatch.setattr("sys.argv", ["graph_planner.py", *argv])
    monkeypatch.setattr(bench, "run_all", lambda args: pytest.fail("ran"))
    with pytest.raises(SystemExit) as exit_:
        bench.main()
    assert exit_.value.code == 2 and message in capsys.readouterr().err


def test_the_previous_planner_runs_the_neural_phase_without_any_of_its_new_rules():
    """--previous-planner: following a side, waiting and joining all off (it once left waiting on)."""
    from hrcplan_gnn.planner import GraphPlanner

    shipped, previous = GraphPlanner().phase_options, GraphPlanner(**bench.PREVIOUS_PHASE).phase_options
    changed = {k for k in shipped if shipped[k] != previous[k]}
    assert changed == {"follow", "wait", "join"} and not any(previous[k] for k in changed)


def test_rrtconnect_gets_exactly_the_graph_planner_s_post_processing(monkeypatch):
    """The row rrtconnect_same_post runs GraphPlanner.shorten on RRT-Connect's contracted path (with the
    fine re-shortcut the one-pass row lacks), so the EE comparison gives both the same shortcutting."""
    from hrcplan import planning, workspace
    from hrcplan.experiments import harness
    from hrcplan_gnn.planner import GraphPlanner

    ws = workspace.load(next(p for p in harness.shipped_workspaces("static") if p.stem == "03_boxes"))
    checker = bench.person_checker(ws, None, "samples")
    start, goal = np.array(ws.task.start), np.array(ws.task.goal)
    (run,) = harness.run_scenario(["rrtconnect"], planning.get_planner, checker, start, goal, 5.0, 0,
                                  ws.planning.resolution_rad)
    assert run.outcome.success
    graph, calls = GraphPlanner(), []
    real = GraphPlanner.shorten

    def shorten(self, path, *args, **kwargs):
        calls.append(path)
        return real(self, path, *args, **kwargs)

    monkeypatch.setattr(GraphPlanner, "shorten", shorten)
    row = bench.graph_post_rrtconnect(run, checker, 0, graph, ws.planning.resolution_rad)
    assert len(calls) == 1 and len(calls[0]) <= len(run.outcome.result.path)  # contracted first
    assert row["success"] and row["ee_path_length_m"] <= run.fields()["ee_path_length_m"] + 1e-9
    assert row["planning_time_s"] > run.outcome.result.planning_time_s
