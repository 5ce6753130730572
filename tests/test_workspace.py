"""Workspace files: valid files load; bad ones give exit 2 and one line naming file, key and line."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import DISASSEMBLY, STATIC
from hrcplan import workspace

BASE = yaml.safe_load(DISASSEMBLY.read_text())


def test_shipped_workspaces_load():
    for path in [DISASSEMBLY, *STATIC]:
        ws = workspace.load(path)
        assert ws.path == path and len(ws.task.start) == 6


def test_schema_lists_sections(cli):
    run = cli("schema")
    assert run.code == 0 and run.json()["schema"] == "hrcplan.schema/1"
    props = run.json()["properties"]
    assert {"robot", "obstacles", "human", "task", "planning"} <= set(props)
    assert "path" not in props


def test_validate_ok(cli):
    run = cli("validate", DISASSEMBLY)
    assert run.code == 0 and run.json()["valid"] is True


def _write(tmp_path: Path, doc) -> Path:
    p = tmp_path / "ws.yaml"
    p.write_text(doc if isinstance(doc, str) else yaml.safe_dump(doc, sort_keys=False))
    return p


def _assert_one_line_error(run, path: Path, *fragments: str):
    assert run.code == 2, (run.stdout, run.stderr)
    assert run.stdout == ""
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1, run.stderr
    assert "Traceback" not in run.stderr
    assert str(path) in lines[0]
    for f in fragments:
        assert f in lines[0], lines[0]


def _mutated(edit):
    doc = copy.deepcopy(BASE)
    edit(doc)
    return doc


CASES = {
    "unknown key": (lambda d: d["task"].__setitem__("speed", 3), ["task.speed", "unknown key"]),
    "wrong-length start": (lambda d: d["task"].__setitem__("start", [0.0] * 5), ["task.start", "expected 6"]),
    "negative size": (lambda d: d["obstacles"][1].__setitem__("size", [0.3, -0.2, 0.06]),
                      ["obstacles[1].size[1]", "greater than 0"]),
    "nan": (lambda d: d["human"].__setitem__("safety_margin", math.nan), ["human.safety_margin", "finite"]),
    "goal outside limits": (lambda d: d["task"]["goal"].__setitem__(2, 4.0), ["task.goal[2]", "outside the limits"]),
    "missing urdf": (lambda d: d.__setitem__("robot", {"urdf": "nowhere/arm.urdf"}), ["robot.urdf", "not found"]),
    "box size count": (lambda d: d["obstacles"][0].__setitem__("size", [1.0, 1.0]), ["obstacles[0]", "3 size"]),
    "start in collision": (lambda d: d["task"].__setitem__("start", [0.0] * 6), ["task.start", "collision"]),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_names_key(cli, tmp_path, case):
    edit, fragments = CASES[case]
    path = _write(tmp_path, _mutated(edit))
    _assert_one_line_error(cli("validate", path), path, *fragments)


def test_line_numbers_point_at_the_key(cli, tmp_path):
    text = DISASSEMBLY.read_text().replace("  safety_margin: 0.05", "  safety_margin: -0.05")
    path = _write(tmp_path, text)
    line = next(i for i, t in enumerate(text.splitlines(), 1) if "safety_margin" in t)
    _assert_one_line_error(cli("validate", path), path, "human.safety_margin", f"(line {line})")


def test_malformed_yaml(cli, tmp_path):
    path = _write(tmp_path, "task: [1, 2\nrobot: {")
    _assert_one_line_error(cli("validate", path), path, "malformed YAML", "line")


def test_missing_file(cli, tmp_path):
    path = tmp_path / "absent.yaml"
    _assert_one_line_error(cli("validate", path), path, "not found")


def test_relative_paths_resolve_against_the_file(tmp_path):
    urdf = Path(__file__).parent / "fixtures" / "robots" / "two_link.urdf"
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "arm.urdf").write_text(urdf.read_text())
    doc = {"robot": {"urdf": "robots/arm.urdf"}, "task": {"start": [0, 0], "goal": [1, 1]}}
    ws = workspace.load(_write(tmp_path, doc))
    assert ws.robot.urdf == tmp_path / "robots" / "arm.urdf"


# --- fuzzing: hundreds of generated bad files --------------------------------------------------

def _leaf_paths(node, prefix=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaf_paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _leaf_paths(v, prefix + (i,))
    else:
        yield prefix


LEAVES = [p for p in _leaf_paths(BASE) if p[0] not in ("name", "description")]
BAD_VALUES = st.sampled_from([math.nan, math.inf, -1.0e9, "text", None, [1, 2, 3, 4, 5, 6, 7], {"x": 1}, -0.5])


def _set(doc, path, value):
    node = doc
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value


@st.composite
def bad_documents(draw):
    doc = copy.deepcopy(BASE)
    kind = draw(st.sampled_from(["value", "extra_key", "drop_key", "truncate"]))
    if kind == "value":
        _set(doc, draw(st.sampled_from(LEAVES)), draw(BAD_VALUES))
    elif kind == "extra_key":
        section = draw(st.sampled_from(["robot", "human", "task", "planning", None]))
        key = draw(st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=8))
        target = doc if section is None else doc[section]
        if key in target:
            key += "_x"
        target[key] = 1
    elif kind == "drop_key":
        section = draw(st.sampled_from(["task", "human"]))
        drop = draw(st.sampled_from(sorted({"task": ["start", "goal"], "human": ["shoulder", "motion"]}[section])))
        del doc[section][drop]
    else:
        text = yaml.safe_dump(doc, sort_keys=False)
        cut = draw(st.integers(1, len(text) - 1))
        return text[:cut] + draw(st.sampled_from(["[", ": {", "\t- ", "\n  - :", ""]))
    return doc


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=bad_documents())
def test_fuzzed_files_never_traceback(cli, tmp_path, doc):
    """Through the real command: every generated file is valid (exit 0) or gets exit 2 and one line."""
    path = _write(tmp_path, doc)
    run = cli("validate", path)
    assert run.code in (0, 2), (run.stdout, run.stderr)
    if run.code == 2:
        _assert_one_line_error(run, path)
    else:  # a mutation can stay legal (a cut at a line end, a value still in range)
        workspace.load(path)


# --- the loader's budgets (issue 11) -------------------------------------------------------------

HEAD = "task: {start: [0, 0, 0, 0, 0, 0], goal: [0, 0, 0, 0, 0, 0]}\n"
LAUGHS = "".join(f"a{n}: &a{n} [{', '.join([f'*a{n - 1}'] * 9)}]\n" for n in range(1, 6))  # 45 aliases, 9^5 values
BUDGETS = {
    "self-referencing anchor": ("description: &r [*r]\n" + HEAD, ["line 1", "cycle"]),
    "billion laughs": ("a0: &a0 [x, x, x, x, x, x, x, x, x]\n" + LAUGHS + HEAD, ["aliases are expanded"]),
    "too many aliases": ("x: &x 1\ny: [" + ", ".join(["*x"] * 60) + "]\n" + HEAD, ["more than 50 aliases"]),
    "5000 nested lists": ("description: " + "[" * 5000 + "]" * 5000 + "\n" + HEAD, ["nested deeper than 20"]),
    "5000-digit integer": ("planning: {seed: " + "9" * 5000 + "}\n" + HEAD, ["planning.seed"]),
    "duplicate key": (HEAD + "task: {start: [0], goal: [0]}\n", ["duplicate key 'task'", "line 2"]),
    "boolean as a number": (HEAD + "planning: {time_limit_s: true}\n", ["planning.time_limit_s", "number"]),
    "newline in a name": (HEAD + "obstacles: [{name: \"a\\nb\", type: sphere, size: [0.1]}]\n",
                          ["obstacles[0].name", "letters, digits"]),
    "too large": ("description: '" + "x" * 300_000 + "'\n" + HEAD, ["larger than 256000 bytes"]),
    "resolution 100 rad": (HEAD + "planning: {resolution_rad: 100}\n", ["planning.resolution_rad", "0.1"]),
    "resolution 1e-9 rad": (HEAD + "planning: {resolution_rad: 1.0e-9}\n", ["planning.resolution_rad", "0.001"]),
    "forearm 1e300": (HEAD + "human: {shoulder: [1, 0, 0], forearm_length: 1.0e300, motion: {synthetic: A}}\n",
                      ["human.forearm_length"]),
    "shoulder 1e20": (HEAD + "human: {shoulder: [1.0e20, 0, 0], motion: {synthetic: A}}\n", ["human.shoulder[0]"]),
    "joint limits 1e6": (HEAD + "robot: {joint_limits: {lower: [-1.0e6, 0, 0, 0, 0, 0], upper: [1, 1, 1, 1, 1, 1]}}\n",
                         ["robot.joint_limits.lower[0]"]),
}


@pytest.mark.parametrize("case", sorted(BUDGETS))
def test_the_loader_refuses_what_exceeds_its_budgets(cli, tmp_path, case):
    text, fragments = BUDGETS[case]
    path = _write(tmp_path, text)
    _assert_one_line_error(cli("validate", path), path, *fragments)


def test_joint_limit_overrides_stay_within_the_robot_models(cli, tmp_path):
    doc = _mutated(lambda d: d["robot"].__setitem__("joint_limits", {"lower": [-7.0] + [-1.0] * 5,
                                                                     "upper": [1.0] * 6}))
    path = _write(tmp_path, doc)
    _assert_one_line_error(cli("validate", path), path, "robot.joint_limits.lower[0]", "outside the model's limits")


def test_a_workspace_on_standard_input(cli):
    from typer.testing import CliRunner

    from hrcplan.cli import app

    run = CliRunner().invoke(app, ["validate", "-"], input=DISASSEMBLY.read_text())
    assert run.exit_code == 0, run.stderr
    assert json.loads(run.stdout)["name"] == "disassembly"


def test_importing_the_loader_does_not_import_the_command_line():
    import subprocess
    import sys

    code = "import sys, hrcplan.workspace; print('typer' in sys.modules or 'click' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout.strip() == "False"


def test_exponent_floats_are_numbers_as_in_yaml_1_2(tmp_path):
    path = _write(tmp_path, DISASSEMBLY.read_text().replace("time_limit_s: 5.0", "time_limit_s: 1e3"))
    assert workspace.load(path).planning.time_limit_s == 1000.0
