"""Start-up: process wall time of a few `hrcplan` calls, side by side in one run.

    python benchmarks/startup.py [--repeats 5] [--workspace workspaces/static/01_shelf.yaml]

Runs each command ``--repeats`` times as a fresh process, interleaved (so that a busy moment of
the machine hits every command alike), and prints the median and the best wall time (s):
``python -c pass`` (the interpreter alone), importing the third-party modules a classical plan
needs (numpy, Pinocchio, Coal, pydantic, PyYAML, typer, OMPL: the floor no change to hrcplan goes
below), the same with the parts of them loaded on first use that the CLI needs (pydantic's models,
rich's console, the entry-point scan), ``import hrcplan.cli``, ``hrcplan --version`` (the CLI's imports),
``hrcplan plan WS --planner rrtconnect`` (a classical plan: no torch) and ``--planner graph``
(torch and the network), and the batch form: N queries of one JSON Lines file in one process
(``plan --queries``), per query; then the ratios to the classical plan and the load average
before and after (the machine is shared: absolute times follow its load, ratios less so). The
goals (issue 15) are <= 0.6 s for the classical plan and <= 1.5 s for the graph plan on this machine.

The graph planner runs its network in NumPy (``hrcplan_gnn.numpy_net``), so no call here imports
torch. The package's bytecode is compiled first, as ``pip install`` does for a wheel
(``--no-compile`` skips it: where PYTHONDONTWRITEBYTECODE is set and nothing is compiled, every
call compiles about 35 modules from source, ~0.1 s).
"""

from __future__ import annotations

import argparse
import compileall
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# the third-party modules a classical plan cannot do without: no change to hrcplan goes below this
FLOOR = "import numpy, pinocchio, coal, pydantic, yaml, typer, ompl.base, ompl.geometric"
# ... with the parts they load only on first use that hrcplan.cli uses: pydantic's models, rich's
# console, the entry-point scan (``import pydantic`` and ``import typer`` alone load little)
LOADED_FLOOR = (FLOOR + "; from pydantic import BaseModel, Field; import rich.console, importlib.metadata; "
                "importlib.metadata.entry_points(group='hrcplan.commands')")


def wall(cmd: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--queries", type=int, default=20, help="queries in the batch file")
    ap.add_argument("--workspace", default=str(ROOT / "workspaces" / "static" / "01_shelf.yaml"))
    ap.add_argument("--no-compile", action="store_true", help="leave the package's bytecode as it is")
    args = ap.parse_args()
    if not args.no_compile:
        for folder in ("hrcplan", "plugins"):
            compileall.compile_dir(ROOT / folder, quiet=1)
    load_before = os.getloadavg()
    hrcplan = shutil.which("hrcplan") or str(Path(sys.executable).parent / "hrcplan")
    with tempfile.TemporaryDirectory() as tmp:
        batch = Path(tmp) / "queries.jsonl"
        batch.write_text("".join(json.dumps({"workspace": args.workspace, "planner": "rrtconnect", "seed": k}) + "\n"
                                 for k in range(args.queries)))
        commands = {
            "python -c pass": [sys.executable, "-c", "pass"],
            "import plan's dependencies": [sys.executable, "-c", FLOOR],
            "... with their lazy parts": [sys.executable, "-c", LOADED_FLOOR],
            "import hrcplan.cli": [sys.executable, "-c", "import hrcplan.cli"],
            "hrcplan --version": [hrcplan, "--version"],
            "plan --planner rrtconnect": [hrcplan, "plan", args.workspace, "--planner", "rrtconnect"],
            "plan --planner graph": [hrcplan, "plan", args.workspace, "--planner", "graph"],
            f"plan --queries ({args.queries})": [hrcplan, "plan", "--queries", str(batch)],
        }
        times = {name: [] for name in commands}
        for _ in range(args.repeats):
            for name, cmd in commands.items():
                times[name].append(wall(cmd))
    print(f"{'command':>28} {'median s':>9} {'best s':>8}", file=sys.stderr)
    doc = {"schema": "hrcplan.bench.startup/1", "repeats": args.repeats, "queries": args.queries, "commands": {}}
    for name, ts in times.items():
        doc["commands"][name] = {"median_s": statistics.median(ts), "best_s": min(ts)}
        print(f"{name:>28} {statistics.median(ts):>9.3f} {min(ts):>8.3f}", file=sys.stderr)
    per_query = doc["commands"][f"plan --queries ({args.queries})"]["median_s"] / args.queries
    print(f"batch: {per_query:.3f} s per query against {doc['commands']['plan --planner rrtconnect']['median_s']:.3f} s "
          "for one process per query", file=sys.stderr)
    doc["batch_per_query_s"] = per_query
    classical = doc["commands"]["plan --planner rrtconnect"]["median_s"]
    doc["graph_over_rrtconnect"] = doc["commands"]["plan --planner graph"]["median_s"] / classical
    floor = doc["commands"]["import plan's dependencies"]["median_s"]
    doc["rrtconnect_over_dependencies"] = classical / floor
    print(f"rrtconnect / importing its dependencies: {doc['rrtconnect_over_dependencies']:.2f} "
          f"({classical - floor:.3f} s above that floor)", file=sys.stderr)
    loaded = doc["commands"]["... with their lazy parts"]["median_s"]
    doc["cli_above_loaded_floor_s"] = doc["commands"]["import hrcplan.cli"]["median_s"] - loaded
    print(f"import hrcplan.cli: {doc['cli_above_loaded_floor_s']:.3f} s above the dependencies with their lazy parts "
          f"({loaded - floor:.3f} s above the plain imports)", file=sys.stderr)
    doc["load_average_1min"] = {"before": load_before[0], "after": os.getloadavg()[0]}
    print(f"graph / rrtconnect: {doc['graph_over_rrtconnect']:.2f}; load average (1 min) {load_before[0]:.2f} "
          f"before, {doc['load_average_1min']['after']:.2f} after, on {os.cpu_count()} CPUs", file=sys.stderr)
    print(json.dumps(doc))


if __name__ == "__main__":
    main()
