"""Bad input through the real CLI: hundreds of generated cases across every command, motion and model
files and command-line values. Each must end in exit 2 with one line naming the file and key (or in a
correct 0/1 where the input turns out legal), never a traceback, within CPU_LIMIT_S of CPU time and
MEMORY_LIMIT_BYTES of address space.

Most cases run in two batch processes (each a python that invokes the typer app in-process, case
after case, under RLIMIT_AS); the heaviest reproducers of issue 11 run one `hrcplan` process each,
under the same limits and a wall-clock timeout.
"""

from __future__ import annotations

import base64
import copy
import functools
import io
import pickle
import json
import math
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
DISASSEMBLY = ROOT / "workspaces" / "disassembly.yaml"
TWO_LINK = ROOT / "tests" / "fixtures" / "robots" / "two_link.urdf"
CPU_LIMIT_S = 10.0
MEMORY_LIMIT_BYTES = 1 << 30
WALL_TIMEOUT_S = 120.0  # a hard stop for a hung process; the limit that counts is CPU_LIMIT_S
BATCHES = 2
HRCPLAN = [sys.executable, "-c", "from hrcplan.cli import main; main()"]
BASE = yaml.safe_load(DISASSEMBLY.read_text())


@dataclass
class Case:
    """One invocation: ``args`` after `hrcplan`, with ``{dir}`` the case's own folder, where ``files``
    (name -> text) are written first. ``expect``: allowed exit codes; ``fragments``: what the error
    line must contain (``{dir}`` replaced) when the exit code is 2."""

    name: str
    args: list[str]
    files: dict[str, str] = field(default_factory=dict)
    expect: tuple[int, ...] = (2,)
    fragments: tuple[str, ...] = ()
    stdin: str | None = None
    binary: dict[str, str] = field(default_factory=dict)  # name -> base64 of the bytes to write


def _yaml(doc) -> str:
    return yaml.safe_dump(doc, sort_keys=False)


def _mutated(path: tuple, value) -> dict:
    doc = copy.deepcopy(BASE)
    node = doc
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value
    return doc


def _dotted(path: tuple) -> str:
    return ".".join(f"[{p}]" if isinstance(p, int) else str(p) for p in path).replace(".[", "[")


def _leaves(node, prefix=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _leaves(v, prefix + (i,))
    else:
        yield prefix


WS = "{dir}/ws.yaml"
FAST_PLAN = ["--planner", "rrtconnect", "--time-limit", "0.5"]
# Values no leaf of the disassembly workspace takes: every one is exit 2 at that leaf's key.
BAD_LEAF_VALUES = [math.nan, math.inf, -math.inf, 1e300, -1e300, True, "text", [1, 2, 3, 4, 5, 6, 7], {"x": 1},
                   10**30, "a\nhrcplan: error: forged"]
COMMANDS_ON_A_WORKSPACE = [
    ["validate", WS], ["check", WS], ["plan", WS, *FAST_PLAN], ["build-graph", WS], ["predict", WS],
    ["compare", WS, "--planners", "rrtconnect", "--scenarios", "1", "--time-limit", "0.5", "--reference",
     "rrtconnect"],
    ["simulate", WS, "--motion", "A", "--cases", "no-human", "--planner", "rrtconnect", "--horizon", "1"],
]


def workspace_mutations() -> list[Case]:
    """Every leaf of the disassembly workspace set to every bad value, spread over the commands."""
    cases, i = [], 0
    for leaf in _leaves(BASE):
        for value in BAD_LEAF_VALUES:
            if leaf[-1] in ("name", "description") and isinstance(value, str) and "\n" not in value:
                continue  # any one-line text is a fine description, a word a fine name
            args = COMMANDS_ON_A_WORKSPACE[i % len(COMMANDS_ON_A_WORKSPACE)]
            i += 1
            cases.append(Case(f"{args[0]} {_dotted(leaf)}={value!r:.20}", args, {"ws.yaml": _yaml(_mutated(leaf, value))},
                              fragments=(WS, _dotted(leaf))))
    return cases


def _ws_text(**replace: str) -> str:
    text = DISASSEMBLY.read_text()
    for old, new in replace.items():
        assert old in text, old
        text = text.replace(old, new)
    return text


def yaml_structure() -> list[Case]:
    """Budgets of the loader: aliases, cycles, depth, long integers, duplicates, size, encodings."""
    head = "task: {start: [0, 0, 0, 0, 0, 0], goal: [0, 0, 0, 0, 0, 0]}\n"
    laughs = ["a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    for n in range(1, 10):
        laughs.append(f"a{n}: &a{n} [{', '.join([f'*a{n - 1}'] * 9)}]")
    texts = {
        "self alias": "description: &r [*r]\n" + head,
        "self alias in a map": "robot: &r {base: *r}\n" + head,
        "billion laughs": "\n".join(laughs) + "\n" + head,
        "many aliases": "x: &x 1\ny: [" + ", ".join(["*x"] * 200) + "]\n" + head,
        "nesting 5000": "description: " + "[" * 5000 + "]" * 5000 + "\n" + head,
        "nesting 30": "description: " + "[" * 30 + "]" * 30 + "\n" + head,
        "map nesting": "".join("  " * d + f"k{d}:\n" for d in range(40)) + "  " * 40 + "v: 1\n",
        "5000-digit int": "planning: {seed: " + "9" * 5000 + "}\n" + head,
        "duplicate key": head + "task: {start: [0], goal: [0]}\n",
        "duplicate nested key": _ws_text(**{"  forearm_radius: 0.04": "  forearm_radius: 0.04\n  forearm_radius: 0.2"}),
        "over 1 MB": "description: '" + "x" * 1_100_000 + "'\n" + head,
        "not UTF-8": "description: \xff\xfe\n",
        "a list": "- 1\n- 2\n",
        "a scalar": "42\n",
        "empty": "",
        "tab indent": "task:\n\tstart: [0]\n",
        "unclosed": "task: [1, 2\nrobot: {",
        "python tag": "description: !!python/object/apply:os.system ['echo hi']\n" + head,
        "bool size": _ws_text(**{"size: [0.30, 0.25, 0.06]": "size: [true, true, true]"}),
        "10000 obstacles": "obstacles:\n" + "".join(
            f"  - {{name: o{i}, type: sphere, size: [0.01], pose: {{xyz: [2.0, {i * 0.001}, 2.0]}}}}\n"
            for i in range(10_000)) + head,
        "newline in a name": _ws_text(**{"name: table_a": "name: \"table_a\\nhrcplan: error: forged\""}),
        "escape in a name": _ws_text(**{"name: table_a": "name: \"table\\e[31m\""}),
        "slash in a name": _ws_text(**{"name: table_a": "name: ../../etc"}),
        "newline in the description": "description: \"UR5\\nx\"\n" + head,
        "resolution 100 rad": _ws_text(**{"  seed: 0\n": "  seed: 0\n  resolution_rad: 100\n"}),
        "resolution 1e-9 rad": _ws_text(**{"  seed: 0\n": "  seed: 0\n  resolution_rad: 1.0e-9\n"}),
        "time limit 1e9": _ws_text(**{"time_limit_s: 5.0": "time_limit_s: 1.0e9"}),
        "seed 2**64": _ws_text(**{"  seed: 0\n": "  seed: 18446744073709551616\n"}),
        "forearm 1e300": _ws_text(**{"forearm_length: 0.27": "forearm_length: 1.0e300"}),
        "shoulder 1e20": _ws_text(**{"shoulder: [1.11, 0.0, 0.45]": "shoulder: [1.0e20, 0, 0.45]"}),
        "at_s 1e6": _ws_text(**{"at_s: 3.0": "at_s: 1.0e6"}),
        "at_s past the end": _ws_text(**{"at_s: 3.0": "at_s: 900.0"}),
        "limits 1e6": _ws_text(**{"  base:": "  joint_limits: {lower: [-1.0e6, -1.0e6, -1.0e6, -1.0e6, -1.0e6, -1.0e6], "
                                             "upper: [1.0e6, 1.0e6, 1.0e6, 1.0e6, 1.0e6, 1.0e6]}\n  base:"}),
        "limits 1e308": _ws_text(**{"  base:": "  joint_limits: {lower: [-1.0e308, -1, -1, -1, -1, -1], "
                                               "upper: [1.0e308, 1, 1, 1, 1, 1]}\n  base:"}),
        "limits wider than the URDF's": _ws_text(**{"  base:": "  joint_limits: {lower: [-7, -6, -3, -6, -6, -6], "
                                                             "upper: [7, 6, 3, 6, 6, 6]}\n  base:"}),
        "NUL in a path": _ws_text(**{"  model: ur5\n": "  urdf: \"a\\0b.urdf\"\n"}),
        "urdf a folder": _ws_text(**{"  model: ur5\n": "  urdf: /tmp\n"}),
        "urdf /dev/zero": _ws_text(**{"  model: ur5\n": "  urdf: /dev/zero\n"}),
        "motion file /dev/zero": _ws_text(**{"synthetic: A, seed: 0,": "file: /dev/zero,"}),
    }
    keys = {"resolution 100 rad": "planning.resolution_rad", "resolution 1e-9 rad": "planning.resolution_rad",
            "time limit 1e9": "planning.time_limit_s", "seed 2**64": "planning.seed",
            "forearm 1e300": "human.forearm_length", "shoulder 1e20": "human.shoulder[0]",
            "at_s 1e6": "human.motion.at_s", "at_s past the end": "human.motion.at_s",
            "limits 1e6": "robot.joint_limits.lower[0]", "limits 1e308": "robot.joint_limits.lower[0]",
            "limits wider than the URDF's": "robot.joint_limits.lower[0]", "bool size": "obstacles[1].size[0]",
            "newline in a name": "obstacles[1].name", "escape in a name": "obstacles[1].name",
            "slash in a name": "obstacles[1].name", "newline in the description": "description",
            "10000 obstacles": "larger than", "5000-digit int": "planning.seed", "duplicate key": "duplicate key",
            "NUL in a path": "robot.urdf", "urdf a folder": "robot.urdf", "urdf /dev/zero": "robot.urdf",
            "motion file /dev/zero": "human.motion.file", "duplicate nested key": "duplicate key"}
    cases = []
    for i, (name, text) in enumerate(texts.items()):
        for args in (["validate", WS], ["plan", WS, *FAST_PLAN], ["check", WS])[: 1 + (i % 3 == 0)]:
            cases.append(Case(f"{args[0]} {name}", args, {"ws.yaml": text},
                              fragments=(WS,) + ((keys[name],) if name in keys else ())))
    cases += [
        Case("stdin workspace", ["validate", "-"], stdin="task: {start: [0], goal: [0]}\n", fragments=("<stdin>",)),
        Case("missing file", ["validate", "{dir}/absent.yaml"], fragments=("{dir}/absent.yaml", "not found")),
        Case("a folder", ["plan", "{dir}"], fragments=("{dir}", "folder")),
        Case("/dev/zero", ["plan", "/dev/zero"], fragments=("/dev/zero", "larger than")),
        Case("/dev/null", ["validate", "/dev/null"], fragments=("/dev/null",)),
    ]
    return cases


URDF_JOINTLESS = """<?xml version="1.0"?>
<robot name="one"><link name="base"><collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link></robot>
"""


def _urdf_variant(joint_type: str = "revolute", lower: str = "-3.14", upper: str = "3.14") -> str:
    text = TWO_LINK.read_text().replace('lower="-3.14" upper="3.14"', f'lower="{lower}" upper="{upper}"')
    return text.replace('<joint name="j1" type="revolute">', f'<joint name="j1" type="{joint_type}">')


def robot_files() -> list[Case]:
    """Robots from files: no joints, continuous joints, huge limits, broken URDF and SRDF."""
    two = {"robot": {"urdf": "arm.urdf"}, "task": {"start": [0, 0], "goal": [1, 1]}}
    with_srdf = {"robot": {"urdf": "arm.urdf", "srdf": "arm.srdf"}, "task": {"start": [0, 0], "goal": [1, 1]}}
    one = {"robot": {"urdf": "arm.urdf"}, "task": {"start": [0], "goal": [0]}}
    variants = {
        "no joints": (one, URDF_JOINTLESS, None, "robot.urdf"),
        "continuous joint": (two, _urdf_variant("continuous"), None, "continuous"),
        "limits 1e6": (two, _urdf_variant(lower="-1e6", upper="1e6"), None, "robot.urdf"),
        "limits 1e308": (two, _urdf_variant(lower="-1e308", upper="1e308"), None, "robot.urdf"),
        "URDF not XML": (two, "this is <not xml", None, "robot.urdf"),
        "URDF empty": (two, "", None, "robot.urdf"),
        "SRDF not XML": (with_srdf, TWO_LINK.read_text(), "<<<", "robot.srdf"),
        "SRDF empty": (with_srdf, TWO_LINK.read_text(), "", "robot.srdf"),
        "ee frame absent": ({**two, "robot": {"urdf": "arm.urdf", "ee_frame": "nope"}}, TWO_LINK.read_text(), None,
                            "robot.ee_frame"),
        "override outside the URDF's": ({**two, "robot": {"urdf": "arm.urdf", "joint_limits":
                                                          {"lower": [-3.5, -1], "upper": [1, 1]}}},
                                        TWO_LINK.read_text(), None, "robot.joint_limits.lower[0]"),
    }
    cases = []
    for name, (doc, urdf, srdf, key) in variants.items():
        files = {"ws.yaml": _yaml(doc), "arm.urdf": urdf}
        if srdf is not None:
            files["arm.srdf"] = srdf
        for args in (["validate", WS], ["plan", WS, *FAST_PLAN], ["build-graph", WS], ["check", WS]):
            cases.append(Case(f"{args[0]} robot {name}", args, files, fragments=(WS, key)))
    return cases


def _motion_rows(n: int = 100, scale: float = 1.0) -> list[list[float]]:
    rows = []
    for t in range(n):
        s = [0.95, 0.0, 0.45]
        e = [0.95, 0.0 + 0.001 * t, 0.15]
        w = [0.70, 0.0 + 0.001 * t, 0.15]
        rows.append([v * scale for v in s + e + w])
    return rows


def _csv(rows) -> str:
    return "\n".join(",".join(str(v) for v in r) for r in rows) + "\n"


def motion_files() -> list[Case]:
    """Captured motion files a workspace (human.motion.file) or predict --motion names."""
    good = _motion_rows()
    spike = [r[:] for r in good]
    spike[-1][6:9] = [10.7, 10.0, 10.2]
    variants = {
        "non-numeric": _csv(good[:5]) + "a,b,c,d,e,f,g,h,i\n" + _csv(good[5:]),
        "nan": _csv(good[:7]) + "nan," * 8 + "nan\n" + _csv(good[8:]),
        "8 columns": _csv([r[:8] for r in good]),
        "too short": _csv(good[:10]),
        "millimetres": _csv(_motion_rows(scale=1000.0)),
        "1e300": _csv(_motion_rows(scale=1e300)),
        "empty": "",
        "binary": "\x00\x01\x02garbage\xff",
        "ragged": _csv(good[:20]) + "1,2,3\n" + _csv(good[20:]),
    }
    cases = []
    for name, text in variants.items():
        ws = _ws_text(**{"synthetic: A, seed: 0, at_s: 3.0": "file: motion.csv, at_s: 3.0"})
        files = {"ws.yaml": ws, "motion.csv": text}
        for args in (["validate", WS], ["check", WS], ["plan", WS, *FAST_PLAN], ["predict", WS]):
            cases.append(Case(f"{args[0]} motion {name}", args, files, fragments=(WS, "human.motion.file", "motion.csv")))
        cases.append(Case(f"predict --motion {name}", ["predict", "--motion", "{dir}/motion.csv"], files,
                          fragments=("{dir}/motion.csv",)))
    spiked = {"motion.csv": _csv(spike)}
    cases.append(Case("predict a spike in the last frame", ["predict", "--motion", "{dir}/motion.csv"], spiked,
                      expect=(0, 2)))
    return cases


def _b64(data: bytes) -> str:
    return base64.b64encode(data).decode()


def _npy(array) -> str:
    import numpy as np

    buf = io.BytesIO()
    np.save(buf, array, allow_pickle=True)
    return _b64(buf.getvalue())


class _RunsCode:
    """Unpickling this would run a shell command: a loader that runs pickles would create the marker file."""

    def __init__(self, marker: str):
        self.marker = marker

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


def npy_and_model_files() -> list[Case]:
    """Binary inputs: .npy motions of the wrong kind and predictor model files that are not one."""
    import numpy as np

    motion = np.array(_motion_rows())
    npys = {"complex": motion.astype(complex) + 1j, "objects": np.array([{"a": 1}] * 60, dtype=object),
            "booleans": motion > 0.5, "one row": motion[:1], "1-D": motion[:, 0], "strings": motion.astype(str),
            "4-D": motion.reshape(100, 1, 3, 3)}
    cases = []
    for name, array in npys.items():
        ws = _ws_text(**{"synthetic: A, seed: 0, at_s: 3.0": "file: motion.npy, at_s: 3.0"})
        bins = {"motion.npy": _npy(array)}
        cases.append(Case(f"predict --motion .npy {name}", ["predict", "--motion", "{dir}/motion.npy"], binary=bins,
                          fragments=("{dir}/motion.npy",)))
        cases.append(Case(f"plan .npy motion {name}", ["plan", WS, *FAST_PLAN], {"ws.yaml": ws}, binary=bins,
                          fragments=(WS, "human.motion.file", "motion.npy")))
    import torch

    buf = io.BytesIO()
    torch.save({"x": torch.zeros(2)}, buf)
    models = {"random bytes": os.urandom(2000), "empty": b"", "text": b"not a model\n",
              "a pickle that runs code": pickle.dumps(_RunsCode("/tmp/hrcplan-fuzz-pickle-ran")),
              "an unrelated torch file": buf.getvalue()}
    for name, data in models.items():
        cases.append(Case(f"predict --model {name}", ["predict", str(DISASSEMBLY), "--model", "{dir}/m"],
                          binary={"m/model.pt": _b64(data)}, fragments=("{dir}/m",)))
    cases.append(Case("predict --model a folder without one", ["predict", str(DISASSEMBLY), "--model", "{dir}"],
                      fragments=("{dir}",)))
    cases.append(Case("predict --model absent", ["predict", str(DISASSEMBLY), "--model", "{dir}/none"],
                      fragments=("{dir}/none",)))
    return cases


def cli_values() -> list[Case]:
    """Command-line values: joint vectors, seeds, sample counts, times, rates, lengths, output paths."""
    cases = []
    plan = ["plan", str(DISASSEMBLY), *FAST_PLAN]
    for q in ("nan,0,0,0,0,0", "inf,0,0,0,0,0", "100,0,0,0,0,0", "1,2", "a,b,c,d,e,f", "", ",,,", "1e400,0,0,0,0,0",
              "0x10,0,0,0,0,0", "1_0,0,0,0,0,0"):
        for cmd in ("check", "build-graph"):
            cases.append(Case(f"{cmd} --q {q!r}", [cmd, str(DISASSEMBLY), "--q", q], fragments=("--q",)))
    for seed in ("-1", "100000000000000000000000", "1.5", "x"):
        cases.append(Case(f"plan --seed {seed}", [*plan, "--seed", seed], fragments=("--seed",)))
        cases.append(Case(f"plan graph --seed {seed}", ["plan", str(DISASSEMBLY), "--seed", seed], fragments=("--seed",)))
        cases.append(Case(f"build-graph --seed {seed}", ["build-graph", str(DISASSEMBLY), "--with-prediction", "--seed",
                                                         seed], fragments=("--seed",)))
        cases.append(Case(f"predict --seed {seed}", ["predict", str(DISASSEMBLY), "--seed", seed], fragments=("--seed",)))
        cases.append(Case(f"compare --seed {seed}", ["compare", str(DISASSEMBLY), "--seed", seed], fragments=("--seed",)))
        cases.append(Case(f"simulate --seed {seed}", ["simulate", str(DISASSEMBLY), "--motion", "A", "--seed", seed],
                          fragments=("--seed",)))
    for k in ("0", "1", "-3", "100000", "x"):
        cases.append(Case(f"plan --samples {k}", [*plan, "--with-prediction", "--samples", k], fragments=("--samples",)))
        cases.append(Case(f"build-graph --samples {k}", ["build-graph", str(DISASSEMBLY), "--with-prediction",
                                                         "--samples", k], fragments=("--samples",)))
        cases.append(Case(f"predict -k {k}", ["predict", str(DISASSEMBLY), "-k", k], fragments=("--samples",),
                          expect=(0,) if k == "1" else (2,)))
    for t in ("0", "-1", "nan", "inf", "1e9", "x"):
        cases.append(Case(f"plan --time-limit {t}", ["plan", str(DISASSEMBLY), "--time-limit", t],
                          fragments=("--time-limit",)))
        cases.append(Case(f"compare --time-limit {t}", ["compare", str(DISASSEMBLY), "--time-limit", t],
                          fragments=("--time-limit",)))
    for v in ("nan", "inf", "-inf", "-1", "1e9"):
        cases.append(Case(f"plan --cost-threshold {v}", [*plan, "--cost-threshold", v], fragments=("--cost-threshold",)))
    motion = {"motion.csv": _csv(_motion_rows())}
    for at in ("nan", "inf", "-inf", "-1", "0", "1e9"):
        cases.append(Case(f"predict --at {at}", ["predict", "--motion", "{dir}/motion.csv", "--at", at], motion,
                          fragments=("--at",)))
    for rate in ("0", "-1", "nan", "inf", "1e-6", "1e9"):
        cases.append(Case(f"predict --rate {rate}", ["predict", "--motion", "{dir}/motion.csv", "--rate", rate], motion,
                          fragments=("--rate",)))
    for length in ("1e300", "nan", "inf", "0", "5"):
        for opt in ("--forearm", "--upper-arm"):
            cases.append(Case(f"predict {opt} {length}", ["predict", str(DISASSEMBLY), opt, length], fragments=(opt,)))
    for cols in ("1,2,3", "a,b,c,d,e,f,g,h,i", "0,1,2,3,4,5,6,7,99", "-1,1,2,3,4,5,6,7,8"):
        cases.append(Case(f"predict --columns {cols}", ["predict", "--motion", "{dir}/motion.csv", "--columns", cols],
                          motion, fragments=("columns",)))
    for n in ("-1", "0", "1000000000"):
        cases.append(Case(f"compare --scenarios {n}", ["compare", str(DISASSEMBLY), "--scenarios", n],
                          fragments=("--scenarios",)))
        cases.append(Case(f"compare --workers {n}", ["compare", str(DISASSEMBLY), "--workers", n],
                          fragments=("--workers",)))
        cases.append(Case(f"simulate --trials {n}", ["simulate", str(DISASSEMBLY), "--motion", "A", "--trials", n],
                          fragments=("--trials",)))
    for opt, v in (("--max-velocity", "0"), ("--max-velocity", "nan"), ("--max-acceleration", "-1"),
                   ("--horizon", "inf"), ("--horizon", "1e9"), ("--planning-latency", "-1"),
                   ("--planning-latency", "nan"), ("--cases", "everything"), ("--motion", "C")):
        cases.append(Case(f"simulate {opt} {v}", ["simulate", str(DISASSEMBLY), "--motion", "A", opt, v]
                          if opt != "--motion" else ["simulate", str(DISASSEMBLY), "--motion", v], fragments=(opt,)))
    for planner in ("nope", "", "../x"):
        cases.append(Case(f"plan --planner {planner!r}", ["plan", str(DISASSEMBLY), "--planner", planner],
                          fragments=("--planner",)))
    cases += output_paths()
    return cases


OUTPUT_OPTIONS = [
    (["plan", str(DISASSEMBLY), *FAST_PLAN], "--out"),
    (["build-graph", str(DISASSEMBLY)], "--npz"),
    (["compare", str(DISASSEMBLY), "--planners", "rrtconnect", "--reference", "rrtconnect", "--scenarios", "1"],
     "--jsonl"),
    (["compare", str(DISASSEMBLY), "--planners", "rrtconnect", "--reference", "rrtconnect", "--scenarios", "1"], "--db"),
    (["compare", str(DISASSEMBLY), "--planners", "rrtconnect", "--reference", "rrtconnect", "--scenarios", "1"],
     "--plot"),
    (["predict", str(DISASSEMBLY)], "--plot"),
    (["dataset", "motions", "--per-kind", "1"], "--out"),
]


def output_paths() -> list[Case]:
    """Output options pointed at places no file can go: '', a folder, a device, /proc, a read-only folder."""
    places = {"empty": "", "a folder": "{dir}", "/dev/full": "/dev/full", "/proc": "/proc/hrcplan-x",
              "read-only folder": "{dir}/ro/out.x", "under a file": "{dir}/ws.yaml/out.x"}
    cases = []
    for args, opt in OUTPUT_OPTIONS:
        for name, where in places.items():
            cases.append(Case(f"{args[0]} {opt} {name}", [*args, opt, where], {"ws.yaml": "x: 1\n", "ro/.keep": ""},
                              fragments=(opt,)))
    return cases


@functools.lru_cache(maxsize=1)
def _all_cases() -> tuple[Case, ...]:
    return tuple(workspace_mutations() + yaml_structure() + robot_files() + motion_files() + npy_and_model_files()
                 + cli_values())


def all_cases() -> list[Case]:
    """Every generated case (built once per process)."""
    return list(_all_cases())


# --- running ------------------------------------------------------------------------------------------

def _read_only(folder: Path) -> bool:
    """Whether ``folder`` refuses a new file here (root writes into a mode-555 folder; chattr +i, where
    the file system has it, stops root too)."""
    try:
        (folder / ".probe").touch()
    except OSError:
        return True
    (folder / ".probe").unlink()
    return False


def _materialise(case: Case, folder: Path) -> tuple[list[str], tuple[str, ...]]:
    folder.mkdir(parents=True, exist_ok=True)
    for name, text in case.files.items():
        p = folder / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(text.encode("utf-8", "surrogateescape") if "\xff" not in text else text.encode("latin-1"))
    for name, data in case.binary.items():
        p = folder / name
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(base64.b64decode(data))
    ro = folder / "ro"
    if ro.is_dir():  # read-only, and immutable where chattr works (root writes into a mode-555 folder)
        ro.chmod(0o555)
        if shutil.which("chattr"):
            subprocess.run(["chattr", "+i", str(ro)], capture_output=True)
        if not _read_only(ro):  # nothing here can make a folder read-only for this user: writing is right
            case.expect = (0, 2)
    fill = lambda s: s.replace("{dir}", str(folder))  # noqa: E731
    return [fill(a) for a in case.args], tuple(fill(f) for f in case.fragments)


def _release(folder: Path) -> None:
    """Undo the immutable flag so that the folder can be removed."""
    if (folder / "ro").is_dir() and shutil.which("chattr"):
        subprocess.run(["chattr", "-i", str(folder / "ro")], capture_output=True)


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES))
    os.nice(5)


def _verdict(case: Case, code: int, stdout: str, stderr: str, fragments, cpu_s: float) -> str | None:
    """None if the run behaved, else what went wrong."""
    if "Traceback" in stderr or code == 3:
        return f"traceback or internal error: {stderr.strip()[-400:]}"
    if code not in case.expect:
        return f"exit {code}, expected {case.expect}: {stderr.strip()[-300:]}"
    if cpu_s > CPU_LIMIT_S:
        return f"{cpu_s:.1f} s of CPU"
    if code == 2:
        lines = [ln for ln in stderr.splitlines() if ln.strip()]
        if len(lines) != 1 or not lines[0].startswith("hrcplan: error: "):
            return f"not one error line: {stderr[-300:]!r}"
        missing = [f for f in fragments if f not in lines[0]]
        if missing:
            return f"error line lacks {missing}: {lines[0][:300]}"
        if stdout.strip():
            return f"stdout not empty on an error: {stdout[:100]!r}"
    return None


def run_batch(cases: list[Case], folder: Path) -> list[dict]:
    """Run ``cases`` in this process through the typer app (the same entry point as the console script)."""
    from typer.testing import CliRunner

    from hrcplan.cli import app

    runner = CliRunner()
    out = []
    for i, case in enumerate(cases):
        args, fragments = _materialise(case, folder / f"c{i}")
        t0 = time.process_time()
        res = runner.invoke(app, args, input=case.stdin)
        cpu = time.process_time() - t0
        _release(folder / f"c{i}")
        if res.exception is not None and not isinstance(res.exception, SystemExit):
            stderr = f"Traceback (escaped the CLI): {type(res.exception).__name__}: {res.exception}"
        else:
            stderr = res.stderr
        out.append({"name": case.name, "cpu_s": cpu, "code": res.exit_code,
                    "problem": _verdict(case, res.exit_code, res.stdout, stderr, fragments, cpu)})
    out.append({"name": "peak rss", "rss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss})
    return out


def _spawn_batch(cases: list[Case], folder: Path) -> subprocess.Popen:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "cases.json").write_text(json.dumps([asdict(c) for c in cases]))
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(ROOT / "tests")}
    return subprocess.Popen([sys.executable, __file__, str(folder)], env=env, preexec_fn=_limit_memory,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


if __name__ == "__main__":  # one batch: python test_fuzz.py FOLDER (FOLDER/cases.json -> FOLDER/results.json)
    where = Path(sys.argv[1])
    batch = [Case(**{**c, "expect": tuple(c["expect"]), "fragments": tuple(c["fragments"])})
             for c in json.loads((where / "cases.json").read_text())]
    (where / "results.json").write_text(json.dumps(run_batch(batch, where)))
    sys.exit(0)


def test_there_are_at_least_500_cases_across_the_commands():
    cases = all_cases()
    commands = {c.args[0] for c in cases}
    assert len(cases) >= 500
    assert {"validate", "check", "plan", "build-graph", "predict", "compare", "simulate"} <= commands


def test_generated_bad_input_is_one_line_exit_2_within_limits(tmp_path):
    cases = all_cases()
    procs = [_spawn_batch(cases[b::BATCHES], tmp_path / f"batch{b}") for b in range(BATCHES)]
    results, failures = [], []
    for b, proc in enumerate(procs):
        try:
            _, err = proc.communicate(timeout=WALL_TIMEOUT_S * 4)
        except subprocess.TimeoutExpired:
            proc.kill()
            pytest.fail(f"batch {b} did not finish")
        assert proc.returncode == 0, err[-2000:]
        results += json.loads((tmp_path / f"batch{b}" / "results.json").read_text())
    peaks = [r["rss_kb"] for r in results if r["name"] == "peak rss"]
    failures = [f"{r['name']}: {r['problem']}" for r in results if r.get("problem")]
    assert not failures, f"{len(failures)} of {len(cases)} cases misbehaved:\n" + "\n".join(failures[:60])
    assert max(peaks) * 1024 < MEMORY_LIMIT_BYTES
    assert not Path("/tmp/hrcplan-fuzz-pickle-ran").exists(), "a pickled payload ran"


# The heaviest reproducers, each in its own `hrcplan` process: a bounded read, bounded YAML, bounded work.
SUBPROCESS_CASES = ["/dev/zero", "billion laughs", "nesting 5000", "5000-digit int", "10000 obstacles",
                    "limits 1e6", "resolution 1e-9 rad", "plan --samples 100000", "predict -k 100000",
                    "build-graph --samples 100000", "forearm 1e300", "plan --out /dev/full"]


def _by_name(name: str, cases: list[Case]) -> Case:
    for case in cases:
        if case.name == name or case.name.split(" ", 1)[-1] == name:
            return case
    raise KeyError(name)


def _run_limited(args: list[str], stdin: str | None) -> tuple[int, str, str, float]:
    """Run ``args`` under the memory limit and the wall timeout: exit code, stdout, stderr and the
    child's own CPU seconds (from wait4, so several may run side by side)."""
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=out, stderr=err, preexec_fn=_limit_memory,
                                env={**os.environ, "OMP_NUM_THREADS": "1"})
        proc.stdin.write((stdin or "").encode())
        proc.stdin.close()
        timer = threading.Timer(WALL_TIMEOUT_S, proc.kill)
        timer.start()
        _, status, usage = os.wait4(proc.pid, 0)
        timer.cancel()
        proc.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        return proc.returncode, out.read().decode(errors="replace"), err.read().decode(errors="replace"), \
            usage.ru_utime + usage.ru_stime


@pytest.fixture(scope="module")
def reproducer_runs(tmp_path_factory) -> dict[str, str | None]:
    """Every SUBPROCESS_CASES case run in its own process, two at a time: name -> problem or None."""
    cases = all_cases()

    def run(name: str) -> str | None:
        case = _by_name(name, cases)
        folder = tmp_path_factory.mktemp("repro")
        args, fragments = _materialise(case, folder)
        try:
            code, out, err, cpu = _run_limited([*HRCPLAN, *args], case.stdin)
        finally:
            _release(folder)
        return _verdict(case, code, out, err, fragments, cpu)

    with ThreadPoolExecutor(2) as pool:
        return dict(zip(SUBPROCESS_CASES, pool.map(run, SUBPROCESS_CASES)))


@pytest.mark.parametrize("name", SUBPROCESS_CASES)
def test_reproducer_in_its_own_process(reproducer_runs, name):
    assert reproducer_runs[name] is None, reproducer_runs[name]
