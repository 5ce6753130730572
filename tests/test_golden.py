"""Golden tests: the JSON of `plan` (three static workspaces, every built-in planner, fixed seeds),
`predict` and `build-graph` must stay what tests/golden/*.json recorded.

Timings and other run-dependent keys are left out; floats compare to a relative tolerance. When a
behaviour change is intended (new weights, a better planner), regenerate the files and commit them
with the change that explains them:

    python -m pytest tests/test_golden.py --regen-golden
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from conftest import WORKSPACES

GOLDEN = Path(__file__).resolve().parent / "golden"
ROOT = str(GOLDEN.parents[1])
PLAN_WORKSPACES = ("01_shelf", "05_window", "09_passage")
PLANNERS = ("graph", "rrt", "rrtstar", "bfmt", "rrtconnect")
# Timings vary from run to run; so do the counters of work done before a time check.
VOLATILE = {"planning_time_s", "wall_time_s", "inference_time_s", "time_s", "fallback_time_s"}
REL_TOL, ABS_TOL = 1e-6, 1e-9

# A generous cost threshold stops RRT* and BFMT* at their first solution, and a time limit far above
# the few CPU seconds any case needs keeps the (wall-clock) limit from stopping a planner on a loaded
# machine (load 16 on 2 cores gives a process a tenth of a core: 2 s of work take 20 s), so that no run
# depends on how much the machine did before the time limit.
TIME_LIMIT_S = 120
CASES = {f"plan_{ws}_{p}": ("plan", str(WORKSPACES / "static" / f"{ws}.yaml"), "--planner", p, "--seed", "3",
                            "--time-limit", str(TIME_LIMIT_S), "--cost-threshold", "100")
         for ws in PLAN_WORKSPACES for p in PLANNERS}
CASES["predict_disassembly"] = ("predict", str(WORKSPACES / "disassembly.yaml"), "--samples", "3", "--seed", "4")
CASES["build_graph_disassembly"] = ("build-graph", str(WORKSPACES / "disassembly.yaml"), "--with-prediction",
                                    "--samples", "3", "--seed", "4")


def stable(doc):
    """``doc`` without the volatile keys (at any depth), paths inside the checkout made relative to it."""
    if isinstance(doc, dict):
        return {k: stable(v) for k, v in doc.items() if k not in VOLATILE}
    if isinstance(doc, list):
        return [stable(v) for v in doc]
    if isinstance(doc, str) and doc.startswith(ROOT + "/"):
        return doc[len(ROOT) + 1:]
    return doc


def differences(got, want, where: str = "") -> list[str]:
    """Where ``got`` and ``want`` differ (numbers to the tolerance); empty when they agree."""
    if isinstance(want, dict) and isinstance(got, dict):
        if set(got) != set(want):
            return [f"{where}: keys {sorted(set(got) ^ set(want))} added or missing"]
        return [d for k in want for d in differences(got[k], want[k], f"{where}.{k}")]
    if isinstance(want, list) and isinstance(got, list):
        if len(got) != len(want):
            return [f"{where}: length {len(got)} != {len(want)}"]
        return [d for i, (g, w) in enumerate(zip(got, want)) for d in differences(g, w, f"{where}[{i}]")]
    numbers = (int, float)
    if isinstance(want, numbers) and isinstance(got, numbers) and not isinstance(want, bool) \
            and not isinstance(got, bool):
        return [] if math.isclose(got, want, rel_tol=REL_TOL, abs_tol=ABS_TOL) else [f"{where}: {got} != {want}"]
    return [] if got == want else [f"{where}: {got!r} != {want!r}"]


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden(name, cli, request):
    run = cli(*CASES[name])
    assert run.code in (0, 1), run.stderr
    got = stable(run.json())
    assert not got.get("stats", {}).get("time_limit_reached"), \
        f"{name}: the time limit stopped the planner (a machine too loaded for a {TIME_LIMIT_S} s limit?)"
    file = GOLDEN / f"{name}.json"
    if request.config.getoption("--regen-golden"):
        file.write_text(json.dumps(got, indent=1, sort_keys=True) + "\n")
        return
    assert file.exists(), f"no golden file {file.name}: run pytest tests/test_golden.py --regen-golden"
    diff = differences(got, json.loads(file.read_text()))
    assert not diff, f"{name} differs from its golden file:\n" + "\n".join(diff[:10])
