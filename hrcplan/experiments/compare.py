"""The planner comparison of the paper's Table I: every planner on the same seeded scenarios and checker.

It is built on the one experiment harness (:mod:`hrcplan.experiments.harness`). A *scenario* is a
seeded collision-free start/goal pair of a workspace (:mod:`hrcplan.scenarios`); a *run* is one planner on one scenario, a JSON row keyed
``workspace/seed/scenario/planner``; a *task* is one scenario with all its planners, so tasks are
independent and run in parallel (:mod:`hrcplan.parallel`).

The paper's rule (:class:`~hrcplan.experiments.harness.ThresholdRule`): the reference planner (a
setting, the graph planner by default) runs first in a scenario; RRT* and BFMT* get a cost
threshold of ``threshold_factor`` (1.1: +10 %) times its end-effector path length there, or none
(they plan to the time limit) when the reference is not compared or failed; RRT stops at its first
solution. A run succeeds only if the core validated its path (:func:`hrcplan.planning.solve`); a
planner that crashes is a failed run with its message, and the comparison goes on. Path length (m) and planning time (s) statistics are over the
successful runs; std is the population standard deviation.

Outputs besides the summary: JSON Lines of the runs (appended and flushed as tasks finish, so a
killed run resumes), an sqlite database in OMPL's benchmark schema (what
``ompl_benchmark_statistics.py`` writes and Planner Arena reads) and box plots.
"""

from __future__ import annotations

import json
import platform
import socket
import sqlite3
import time
from contextlib import closing
from dataclasses import dataclass
from datetime import datetime
from functools import lru_cache
from pathlib import Path

import numpy as np

from hrcplan import __version__, planning, settings
from hrcplan import workspace as wsmod
from hrcplan.errors import InputError
from hrcplan.experiments import harness
from hrcplan.scenarios import scenarios
from hrcplan.io import atomic_save, atomic_write_bytes, console, to_json
from hrcplan.parallel import map_tasks
from hrcplan.scene import Scene, load_scene

SUMMARY_SCHEMA = "hrcplan.compare/1"
ROW_SCHEMA = "hrcplan.compare.run/1"
CHECKER_THREADS = 1  # one core per task: parallelism is across scenarios, and a motion is a small batch
LABELS = {"graph": "Graph Planner", "rrt": "RRT", "rrtstar": "RRT*", "bfmt": "BFMT*", "rrtconnect": "RRT-Connect"}
# Table I of the paper: (mean, std) of path length (m) and planning time (s), success rate.
PAPER = {
    "rrt": {"path_length_m": (1.695, 0.725), "planning_time_s": (0.335, 0.650), "success_rate": 0.935},
    "rrtstar": {"path_length_m": (1.078, 0.138), "planning_time_s": (3.700, 2.421), "success_rate": 0.702},
    "bfmt": {"path_length_m": (1.082, 0.137), "planning_time_s": (0.541, 0.148), "success_rate": 0.911},
    "graph": {"path_length_m": (1.023, 0.130), "planning_time_s": (0.197, 0.053), "success_rate": 0.881},
}


@dataclass(frozen=True)
class CompareSettings:
    """What to compare. ``time_limit_s`` None: each workspace's ``planning.time_limit_s``."""

    planners: tuple[str, ...] = settings.COMPARE_PLANNERS
    scenarios: int = 10
    seed: int = 0
    time_limit_s: float | None = None
    reference: str = settings.REFERENCE_PLANNER
    threshold_factor: float = 1.1
    threshold_planners: tuple[str, ...] = settings.THRESHOLD_PLANNERS
    planner_weights: str | None = None  # trained weights for the planners that take them (the graph planner)

    def __post_init__(self) -> None:
        if not self.planners:
            raise InputError("give at least one planner", key="--planners")
        if len(set(self.planners)) != len(self.planners):
            raise InputError(f"a planner is named twice: {','.join(self.planners)}", key="--planners")
        known = planning.discover()
        for name in self.planners:
            if name not in known:
                raise InputError(f"unknown planner {name!r}; known: {', '.join(known) or 'none'}", key="--planners")
        planning.check_weights(self.planner_weights, self.planners)
        if self.scenarios < 1:
            raise InputError(f"must be >= 1, got {self.scenarios}", key="--scenarios")
        if self.seed < 0:
            raise InputError(f"must be >= 0, got {self.seed}", key="--seed")
        if self.time_limit_s is not None and not self.time_limit_s > 0:
            raise InputError(f"must be > 0 s, got {self.time_limit_s:g}", key="--time-limit")
        if not self.threshold_factor > 0:
            raise InputError(f"must be > 0, got {self.threshold_factor:g}", key="threshold_factor")

    @property
    def rule(self) -> harness.ThresholdRule:
        return harness.ThresholdRule(self.reference, self.threshold_factor, self.threshold_planners)

    @property
    def thresholded(self) -> bool:
        """Whether the reference runs, so RRT* and BFMT* get its length as their threshold."""
        return self.reference in self.planners

    def order(self) -> tuple[str, ...]:
        """The planners in the order a scenario runs them: the reference first."""
        return self.rule.order(self.planners)


@dataclass(frozen=True)
class Task:
    """One scenario of one workspace and the planners still to run on it (the reference first)."""

    workspace: str
    file: str
    text: str  # the workspace YAML, so that a worker on another machine needs no file
    scenario: int
    start: tuple[float, ...]
    goal: tuple[float, ...]
    seed: int
    time_limit_s: float
    resolution_rad: float
    planners: tuple[str, ...]
    reference_length_m: float | None  # of a reference run already done (resumed), else None
    settings: CompareSettings


def run_key(workspace: str, seed: int, scenario: int, planner: str) -> str:
    return f"{workspace}/{seed}/{scenario}/{planner}"


# --- workspaces and tasks -----------------------------------------------------------------------------
def load_workspaces(files: list[Path] | None) -> list[tuple[Path, str, wsmod.Workspace]]:
    """(file, YAML text, workspace) of each file (``-``: standard input), by default the shipped static
    workspaces; names must differ."""
    if not files:
        files = harness.shipped_workspaces("static")
        if not files:
            raise InputError("no workspace files given and none shipped with hrcplan", key="WS.yaml")
    loaded, names = [], set()
    for path in files:
        text, name = wsmod.read_text(path)  # read once: "-" is standard input
        ws = wsmod.parse(text, name)
        if ws.name in names:
            raise InputError(f"workspace name {ws.name!r} given twice", name, "name")
        names.add(ws.name)
        loaded.append((Path(name), text, ws))
    return loaded


def make_tasks(workspaces: list[tuple[Path, str, wsmod.Workspace]], settings: CompareSettings,
               done: dict[str, dict]) -> list[Task]:
    """The tasks of every scenario with a run not in ``done`` (rows by key); the scenarios of a
    workspace depend only on the seed and the workspace's name, not on the other workspaces."""
    tasks = []
    for path, text, ws in workspaces:
        scene = _scene(str(path), text)
        pairs = scenarios(scene.checker, settings.scenarios, harness.scenario_seed(settings.seed, ws.name))
        limit = settings.time_limit_s or ws.planning.time_limit_s
        for k, (start, goal) in enumerate(pairs):
            keys = {p: run_key(ws.name, settings.seed, k, p) for p in settings.order()}
            todo = tuple(p for p, key in keys.items() if key not in done)
            if not todo:
                continue
            ref = done.get(keys.get(settings.reference, ""))
            ref_len = ref["ee_path_length_m"] if ref and ref["success"] else None
            tasks.append(Task(ws.name, str(path), text, k, tuple(start), tuple(goal),
                              harness.scenario_seed(settings.seed, ws.name, k), limit, ws.planning.resolution_rad,
                              todo, ref_len, settings))
    return tasks


@lru_cache(maxsize=32)
def _scene(file: str, text: str) -> Scene:
    return load_scene(wsmod.parse(text, file), check_task=False, threads=CHECKER_THREADS)


@lru_cache(maxsize=None)
def _planner(name: str, weights: str | None = None) -> planning.Planner:
    """One per process, so models load once; ``weights`` go to the planners that take them."""
    takes = weights is not None and planning.discover()[name].takes_weights
    return planning.get_planner(name, weights if takes else None)


def run_task(task: Task) -> list[dict]:
    """Run the task's planners on its scenario (the reference first); one row per run."""
    scene = _scene(task.file, task.text)
    weights = task.settings.planner_weights
    get = _planner if weights is None else (lambda name: _planner(name, weights))
    runs = harness.run_scenario(task.planners, get, scene.checker,
                                np.array(task.start), np.array(task.goal), task.time_limit_s, task.seed,
                                task.resolution_rad, task.settings.rule, task.reference_length_m)
    return [_row(task, run) for run in runs]


def _row(task: Task, run: harness.Run) -> dict:
    return {"schema": ROW_SCHEMA, "key": run_key(task.workspace, task.settings.seed, task.scenario, run.planner),
            "workspace": task.workspace, "scenario": task.scenario, "seed": task.seed,
            "start": list(task.start), "goal": list(task.goal), "time_limit_s": task.time_limit_s, **run.fields()}


# --- JSON Lines -------------------------------------------------------------------------------------
def read_runs(path: Path) -> dict[str, dict]:
    """The rows of a JSON Lines file by key. A truncated last line (a killed run) is dropped and
    the file rewritten without it; a bad line before the last is an InputError."""
    if not path.exists():
        return {}
    data = path.read_bytes()
    lines = data.split(b"\n")
    rows, good = {}, []
    for i, line in enumerate(lines):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
            key = row["key"]
        except (ValueError, TypeError, KeyError):
            if i == len(lines) - 1:  # no newline after it: cut short by a kill
                break
            raise InputError("not a compare run row (JSON with a key)", path, line=i + 1) from None
        rows.setdefault(key, row)
        good.append(line)
    clean = b"".join(line + b"\n" for line in good)
    if clean != data:
        atomic_write_bytes(path, clean)
    return rows


# --- running ----------------------------------------------------------------------------------------
@dataclass
class CompareResult:
    """The runs of a comparison in task order (``resumed`` of them read back from the JSONL file)."""

    settings: CompareSettings
    workspaces: list[str]
    rows: list[dict]
    resumed: int
    wall_time_s: float
    time_limits_s: dict[str, float]  # by workspace


def compare(workspaces: list[tuple[Path, str, wsmod.Workspace]], settings: CompareSettings, workers: int = 1,
            executor: str = "processes", ray_address: str | None = None, jsonl: Path | None = None,
            resume: bool = False) -> CompareResult:
    """Run every planner on every scenario; rows go to ``jsonl`` as tasks finish (``resume``: keep
    the rows already there and run only the others). A progress bar on stderr."""
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    if resume and jsonl is None:
        raise InputError("--resume needs --jsonl FILE", key="--resume")
    t0 = time.perf_counter()
    done = read_runs(jsonl) if resume else {}
    tasks = make_tasks(workspaces, settings, done)
    keys = [run_key(ws.name, settings.seed, k, p) for _, _, ws in workspaces for k in range(settings.scenarios)
            for p in settings.order()]
    resumed = {k: done[k] for k in keys if k in done}
    limits = {ws.name: settings.time_limit_s or ws.planning.time_limit_s for _, _, ws in workspaces}
    for key, row in resumed.items():  # a row made with another time limit measures another thing
        if row.get("time_limit_s") != limits[row.get("workspace")]:
            raise InputError(f"run {key} was made with a time limit of {row.get('time_limit_s')} s, this run asks "
                             f"{limits[row.get('workspace')]:g} s; resume with the same settings or use another "
                             "file", jsonl, "--resume")
    fresh: list[dict] = []
    columns = [TextColumn("compare"), BarColumn(), MofNCompleteColumn(), TextColumn("runs, {task.fields[ok]} ok"),
               TimeRemainingColumn()]
    results = map_tasks(run_task, tasks, workers, executor, ray_address)
    sink = open(jsonl, "ab" if resume else "wb") if jsonl is not None else None
    try:
        with Progress(*columns, console=console) as progress, closing(results):
            total = len(resumed) + sum(len(t.planners) for t in tasks)
            ok = sum(r["success"] for r in resumed.values())
            bar = progress.add_task("", total=total, completed=len(resumed), ok=ok)
            for _, rows in results:
                if sink is not None:
                    sink.write("".join(to_json(r) + "\n" for r in rows).encode())
                    sink.flush()
                fresh += rows
                ok += sum(r["success"] for r in rows)
                progress.update(bar, advance=len(rows), ok=ok)
    finally:
        if sink is not None:
            sink.close()
    by_key = {**resumed, **{r["key"]: r for r in fresh}}
    ordered = [by_key[k] for k in keys if k in by_key]
    return CompareResult(settings, [ws.name for _, _, ws in workspaces], ordered, len(resumed),
                         time.perf_counter() - t0, limits)


def run_comparison(files: list[Path] | None, settings: CompareSettings, workers: int = 1,
                   executor: str = "processes", ray_address: str | None = None, jsonl: Path | None = None,
                   resume: bool = False, db: Path | None = None, plot_file: Path | None = None,
                   paper: bool = False) -> tuple[CompareResult, dict]:
    """``hrcplan compare``: load the workspace files (default: the shipped static ones), run
    :func:`compare`, and return its result with its ``hrcplan.compare/1`` summary (``paper``: the
    paper's Table I figures beside); also write the OMPL benchmark database ``db`` and the box plots
    ``plot_file`` if given."""
    result = compare(load_workspaces(files), settings, workers, executor, ray_address, jsonl, resume)
    summary = summarize(result, paper)
    if db is not None:
        write_db(db, result)
    if plot_file is not None:
        plot(plot_file, result)
    return result, summary


# --- summary and table ------------------------------------------------------------------------------
def _stats(values: list[float]) -> dict:
    a = np.asarray(values, dtype=float)
    if not len(a):
        return {"mean": None, "std": None, "median": None}
    return {"mean": float(a.mean()), "std": float(a.std()), "median": float(np.median(a))}


def summarize(result: CompareResult, paper: bool = False) -> dict:
    """The ``hrcplan.compare/1`` document: per planner runs, successes, success rate, and mean, std
    and median of path length (m) and planning time (s) over the successful runs."""
    s = result.settings
    per = {}
    for name in s.planners:
        rows = [r for r in result.rows if r["planner"] == name]
        ok = [r for r in rows if r["success"]]
        per[name] = {"runs": len(rows), "successes": len(ok), "success_rate": len(ok) / len(rows) if rows else None,
                     "path_length_m": _stats([r["ee_path_length_m"] for r in ok]),
                     "planning_time_s": _stats([r["planning_time_s"] for r in ok]),
                     "cost_threshold": name in s.threshold_planners and s.thresholded}
        if per[name]["cost_threshold"]:
            per[name]["threshold_met"] = sum(bool(r["threshold_met"]) for r in rows)
    doc = {"schema": SUMMARY_SCHEMA, "seed": s.seed, "scenarios_per_workspace": s.scenarios,
           "workspaces": result.workspaces, "time_limit_s": s.time_limit_s, "reference": s.reference,
           "threshold_factor": s.threshold_factor, "runs": len(result.rows), "resumed_runs": result.resumed,
           "wall_time_s": result.wall_time_s, "planner_weights": s.planner_weights, "planners": per}
    if paper:
        doc["paper"] = {name: {"path_length_m": {"mean": p["path_length_m"][0], "std": p["path_length_m"][1]},
                               "planning_time_s": {"mean": p["planning_time_s"][0], "std": p["planning_time_s"][1]},
                               "success_rate": p["success_rate"]} for name, p in PAPER.items()}
    return doc


def label(name: str, settings: CompareSettings) -> str:
    """The paper's row name: RRT*(+-10%) when the threshold applies."""
    text = LABELS.get(name, name)
    if name in settings.threshold_planners and settings.thresholded:
        text += f"(±{(settings.threshold_factor - 1) * 100:.0f}%)"
    return text


def table(summary: dict, settings: CompareSettings, paper: bool = False):
    """Table I's shape as a rich Table: mean ± std of path length and planning time, success rate;
    with ``paper`` the paper's figures in a row under ours."""
    from rich.table import Table

    def pm(stats: dict) -> str:
        return "-" if stats["mean"] is None else f"{stats['mean']:.3f} ± {stats['std']:.3f}"

    def pct(rate: float | None) -> str:
        return "-" if rate is None else f"{100 * rate:.1f}%"

    n = len(summary["workspaces"])
    out = Table(title=f"Planners: {summary['scenarios_per_workspace']} scenarios x {n} workspace{'s' * (n != 1)}, "
                      f"seed {summary['seed']}")
    out.add_column("Planner")
    for head in ("Path length (m)", "Planning time (s)", "Success rate"):
        out.add_column(head, justify="right")
    for name in settings.planners:
        p = summary["planners"][name]
        out.add_row(label(name, settings), pm(p["path_length_m"]), pm(p["planning_time_s"]),
                    f"{pct(p['success_rate'])} ({p['successes']}/{p['runs']})")
        ref = summary["paper"].get(name) if paper else None
        if ref:
            out.add_row("  paper", pm(ref["path_length_m"]), pm(ref["planning_time_s"]), pct(ref["success_rate"]),
                        style="dim")
    return out


# --- OMPL benchmark database ------------------------------------------------------------------------
# The tables of OMPL's scripts/ompl_benchmark_statistics.py (what Planner Arena reads): one experiment
# per workspace, one planner config per planner, one runs row per run; no progress or enum data.
OMPL_SCHEMA = """
CREATE TABLE experiments (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512), totaltime REAL,
    timelimit REAL, memorylimit REAL, runcount INTEGER, version VARCHAR(128), hostname VARCHAR(1024),
    cpuinfo TEXT, date DATETIME, seed VARCHAR(24), setup TEXT);
CREATE TABLE plannerConfigs (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512) NOT NULL, settings TEXT);
CREATE TABLE enums (name VARCHAR(512), value INTEGER, description TEXT, PRIMARY KEY (name, value));
CREATE TABLE runs (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER,
    time REAL, solved BOOLEAN, correct_solution BOOLEAN, approximate_solution BOOLEAN,
    solution_length REAL, solution_segments INTEGER, ee_path_length REAL, cost_threshold REAL,
    threshold_met BOOLEAN, run_key TEXT,
    FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
    FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);
CREATE TABLE progress (runid INTEGER, time REAL, PRIMARY KEY (runid, time),
    FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);
CREATE VIEW bestPlannerConfigsPerExperiment AS
    SELECT plannerid, experimentid, MIN(avg_solved) AS avg_solved, avg_total_time FROM (
        SELECT plannerid, plannerConfigs.name AS plannerName, experimentid, AVG(solved) AS avg_solved,
               AVG(time) AS avg_total_time
        FROM runs JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid GROUP BY plannerid, experimentid)
    GROUP BY plannerName, experimentid ORDER BY avg_solved DESC, avg_total_time ASC;
CREATE VIEW bestPlannerConfigs AS
    SELECT plannerid, MIN(avg_solved) AS avg_solved, avg_total_time FROM (
        SELECT plannerid, plannerConfigs.name AS plannerName, AVG(solved) AS avg_solved,
               AVG(time) AS avg_total_time
        FROM runs JOIN plannerConfigs ON plannerConfigs.id = runs.plannerid GROUP BY plannerid)
    GROUP BY plannerName ORDER BY avg_solved DESC, avg_total_time ASC;
"""


def write_db(path: Path, result: CompareResult) -> None:
    """The runs as an OMPL benchmark database (sqlite), written atomically."""
    s = result.settings

    def build(tmp: str) -> None:
        with closing(sqlite3.connect(tmp)) as db:
            db.executescript(OMPL_SCHEMA)
            planners = {}
            for name in s.planners:
                config = f"reference={s.reference};threshold_factor={s.threshold_factor:g};" \
                         f"cost_threshold={int(name in s.threshold_planners and s.thresholded)};"
                planners[name] = db.execute("INSERT INTO plannerConfigs (name, settings) VALUES (?, ?)",
                                            (name, config)).lastrowid
            date = datetime.now().strftime("%Y-%m-%d %H:%M:%S")
            for ws in result.workspaces:
                rows = [r for r in result.rows if r["workspace"] == ws]
                setup = json.dumps({"workspace": ws, "scenarios": s.scenarios, "planners": list(s.planners),
                                    "reference": s.reference, "threshold_factor": s.threshold_factor})
                exp = db.execute(
                    "INSERT INTO experiments (name, totaltime, timelimit, memorylimit, runcount, version, hostname,"
                    " cpuinfo, date, seed, setup) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                    (ws, sum(r["planning_time_s"] for r in rows), result.time_limits_s[ws], 0.0,
                     len({r["scenario"] for r in rows}), f"hrcplan {__version__}", socket.gethostname(),
                     platform.processor() or platform.machine(), date, str(s.seed), setup)).lastrowid
                db.executemany(
                    "INSERT INTO runs (experimentid, plannerid, time, solved, correct_solution, approximate_solution,"
                    " solution_length, solution_segments, ee_path_length, cost_threshold, threshold_met, run_key)"
                    " VALUES (?, ?, ?, ?, ?, 0, ?, ?, ?, ?, ?, ?)",
                    [(exp, planners[r["planner"]], r["planning_time_s"], r["success"], r["validated"],
                      _finite(r["joint_path_length_rad"]), max(r["waypoints"] - 1, 0), _finite(r["ee_path_length_m"]),
                      r["cost_threshold_m"], r["threshold_met"], r["key"]) for r in rows])
            db.commit()

    atomic_save(path, build)


def _finite(x: float | None) -> float | None:
    return None if x is None or not np.isfinite(x) else float(x)


# --- plot -------------------------------------------------------------------------------------------
def plot(path: Path, result: CompareResult) -> None:
    """Box plots of planning time (s) and EE path length (m) per planner over the successful runs (PNG, atomic)."""
    from matplotlib.figure import Figure

    s = result.settings
    fig = Figure(figsize=(4 + 1.2 * len(s.planners), 4.2), layout="constrained")
    for ax, key, unit in zip(fig.subplots(1, 2), ("planning_time_s", "ee_path_length_m"),
                             ("planning time (s)", "path length (m)")):
        data = [[r[key] for r in result.rows if r["planner"] == p and r["success"]] or [np.nan] for p in s.planners]
        ax.boxplot(data, tick_labels=[label(p, s) for p in s.planners])
        ax.set_ylabel(unit)
        ax.tick_params(axis="x", labelrotation=25)
        ax.grid(axis="y", alpha=0.4)
    fig.suptitle(f"{s.scenarios} scenarios x {len(result.workspaces)} workspaces, seed {s.seed}")
    atomic_save(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
