"""Planning queries: the ``hrcplan.plan/1`` document, and many queries planned in one process.

A shell pipeline over many queries would pay the start-up (imports, robot and hull loading) per
query; ``hrcplan plan --queries FILE.jsonl`` pays it once. Each line of the file is one JSON
object::

    {"workspace": "workspaces/static/01_shelf.yaml", "planner": "rrtconnect", "seed": 3}
    {"workspace": "ws.yaml", "start": [...], "goal": [...], "time_limit_s": 2.0, "human": "none"}

``workspace`` (relative to the query file's folder) is required; the rest default to the
workspace's task and planning settings (``planner`` to the default planner, ``human`` to the arm at
its current pose). Every line is checked (and every workspace loaded) before the first plan, so a
bad line is one error naming the file, line and key, and no result is written.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, ValidationError

from hrcplan import planning
from hrcplan.errors import InputError
from hrcplan.workspace import MAX_JOINTS, MAX_SEED, MAX_TIME_LIMIT_S

PLAN_SCHEMA = "hrcplan.plan/1"
MAX_QUERY_FILE_BYTES = 16_000_000
MAX_QUERIES = 100_000


def plan_document(name: str, seed: int, outcome: planning.Outcome) -> dict:
    """The ``hrcplan.plan/1`` document of one planning run."""
    return {"schema": PLAN_SCHEMA, "planner": name, **outcome.fields(), "path": outcome.result.path, "seed": seed}


class Query(BaseModel):
    """One line of a query file (units: rad, s, m)."""

    model_config = ConfigDict(extra="forbid", allow_inf_nan=False, frozen=True)

    workspace: Path
    planner: str | None = None
    seed: int | None = Field(None, ge=0, le=MAX_SEED, strict=True)
    time_limit_s: float | None = Field(None, gt=0, le=MAX_TIME_LIMIT_S)
    cost_threshold_m: float | None = Field(None, gt=0, le=1e3)
    start: list[float] | None = Field(None, max_length=MAX_JOINTS)
    goal: list[float] | None = Field(None, max_length=MAX_JOINTS)
    human: Literal["current", "none"] = "current"


@dataclass(frozen=True)
class _Prepared:
    query: Query
    line: int
    scene: object  # hrcplan.scene.Scene
    start: np.ndarray
    goal: np.ndarray


def read_queries(path: Path) -> list[tuple[int, Query]]:
    """(line number, query) of every query of a JSON Lines file (blank lines skipped; workspace paths
    resolved against the file's folder); an InputError names the line and key."""
    try:
        with open(path, "rb") as f:
            data = f.read(MAX_QUERY_FILE_BYTES + 1)
    except OSError as exc:
        raise InputError(f"cannot read the query file: {exc.strerror}", path) from None
    if len(data) > MAX_QUERY_FILE_BYTES:
        raise InputError(f"larger than {MAX_QUERY_FILE_BYTES} bytes", path)
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError("not UTF-8 text", path) from None
    queries = []
    for n, line in enumerate(text.splitlines(), start=1):
        if not line.strip():
            continue
        try:
            query = Query.model_validate(json.loads(line))
        except json.JSONDecodeError as exc:
            raise InputError(f"not JSON: {exc.msg}", path, line=n) from None
        except ValidationError as exc:
            err = exc.errors()[0]
            key = ".".join(str(p) for p in err["loc"]) or None
            raise InputError(err["msg"], path, key, n) from None
        folder = Path(path).parent
        workspace = query.workspace if query.workspace.is_absolute() else folder / query.workspace
        queries.append((n, query.model_copy(update={"workspace": workspace})))
    if not queries:
        raise InputError("no queries in the file", path)
    if len(queries) > MAX_QUERIES:
        raise InputError(f"at most {MAX_QUERIES} queries in one file, got {len(queries)}", path)
    return queries


def _prepare(path: Path, numbered: list[tuple[int, Query]]) -> list[_Prepared]:
    from hrcplan import workspace as wsmod
    from hrcplan.scene import load_scene

    scenes, prepared = {}, []
    for n, q in numbered:
        key = (q.workspace, q.human)
        if key not in scenes:
            scenes[key] = load_scene(wsmod.load(q.workspace), human=q.human, check_task=False)
        scene = scenes[key]
        ends = []
        for name, given in (("start", q.start), ("goal", q.goal)):
            config = np.asarray(given if given is not None else getattr(scene, name), float)
            if len(config) != scene.robot.dof:
                raise InputError(f"expected {scene.robot.dof} joint values, got {len(config)}", path, name, n)
            if not scene.checker.is_valid(config):
                raise InputError("configuration outside the joint limits or in collision", path, name, n)
            ends.append(config)
        planning.get_planner(q.planner or planning.DEFAULT_PLANNER)  # an unknown name fails before any plan
        prepared.append(_Prepared(q, n, scene, *ends))
    return prepared


def run_queries(path: Path, progress: bool = True) -> Iterator[dict]:
    """Plan every query of the file at ``path`` in this process; yield one ``hrcplan.plan/1``
    document per query (with its ``line``), in file order. Workspaces, robots and planners load
    once. A progress bar on stderr unless ``progress`` is False."""
    from hrcplan.io import progress_bar

    prepared = _prepare(Path(path), read_queries(Path(path)))
    # stdout stays the JSON stream: rich would otherwise send it through the (stderr) console on a terminal
    with progress_bar("plan", "queries", enabled=progress, redirect_stdout=False) as bar:
        task = bar.add_task("", total=len(prepared))
        for doc in _plan_each(prepared):
            yield doc
            bar.advance(task)


def _plan_each(prepared: list[_Prepared]) -> Iterator[dict]:
    planners: dict[str, planning.Planner] = {}
    for p in prepared:
        q, settings = p.query, p.scene.workspace.planning
        name = q.planner or planning.DEFAULT_PLANNER
        planner = planners.setdefault(name, planning.get_planner(name))
        seed = settings.seed if q.seed is None else q.seed
        problem = planning.PlanningProblem(p.scene.checker, p.start, p.goal,
                                           settings.time_limit_s if q.time_limit_s is None else q.time_limit_s,
                                           seed, q.cost_threshold_m, settings.resolution_rad)
        doc = plan_document(name, seed, planning.solve(planner, problem))
        yield {**doc, "line": p.line, "workspace": str(q.workspace)}
