"""benchmarks/graph_planner.py --merge: per-workspace outputs of one kind merge; others are refused."""

import argparse
import importlib.util
import json
from pathlib import Path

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
    rows, args = _merge(_output(tmp_path, "03_boxes"), _output(tmp_path, "07_pipes"))
    assert len(rows) == 4 and args.person is True and args.scenarios == 2
    assert args.commands == [f"--scenarios 2 --time-limit 5 --seed 0 --person --only {w}"  # none recorded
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
