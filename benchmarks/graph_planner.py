"""The graph planner beside its ablation, RRT, RRT-Connect, BFMT* and RRT* on workspaces held out
from its training, measured side by side in one run.

    python benchmarks/graph_planner.py [--scenarios 20] [--time-limit 5] [--seed 0] [--oracle-time S]
                                       [--person [--person-scene union]]
                                       [--weights FOLDER] [--baseline-weights FOLDER] [--previous-planner]
                                       [--only WORKSPACE...] [--card MODEL_CARD.md]
    python benchmarks/graph_planner.py --merge OUTPUT.json... [--card MODEL_CARD.md]

A long run (a query no planner solves costs every planner's time limit, RRT* ten times it: about
80 s) can be split per workspace (``--only``) and the outputs
merged into one table (``--merge``: outputs of one kind, with or without the person, one person
scene, oracle filter, seed and time limit, on different queries; anything else is refused); ``--first-scenario`` extends an earlier
run of a workspace to more ``--scenarios`` (the first ones are the same pairs).

Built on the experiment harness (:mod:`hrcplan.experiments.harness`). For each seeded start/goal
pair whose straight line is blocked (:func:`hrcplan.scenarios.scenarios` with ``detour``; the easy
ones say nothing) in each held-out workspace:

- ``graph``: the graph planner (shipped weights, or --weights) first: it is the reference;
- ``graph_straight``: the ablation, the same planner with the network replaced by the straight
  step (same number of candidates, same random sampling, same repair);
- ``graph_straight_noise``: the same, but only the straight step and the same random candidates
  around it (the network's other hypotheses not replaced by more random ones);
- ``graph_baseline`` (with --baseline-weights): the same planner with other weights (e.g. the
  ones shipped before), so new weights are compared with the old on the same queries in one run;
- ``graph_previous`` (with --previous-planner): the same weights in the planner as it was before
  its branches followed a side, waited and joined at any two nodes (:data:`PREVIOUS_PHASE`);
- BFMT* stopped at +10 % of graph's EE path length (the paper's rule, ``harness.ThresholdRule``),
  RRT and RRT-Connect at their first solution, RRT* given ten times graph's planning time;
- ``rrtconnect_shortcut``: RRT-Connect's path given one pass of the graph planner's random shortcuts
  at the planning resolution (the same number of attempts, then contraction), its time RRT-Connect's
  plus the shortcutting's; no contraction before and no second pass where the core's finer check
  rejects a shortcut (that fails the run), so it is *not* the graph's post-processing;
- ``rrtconnect_same_post``: RRT-Connect's path given exactly the graph planner's post-processing
  (:func:`graph_post_rrtconnect`): the same shortcutting for both, the EE comparison the issue asks for.

With --person every held-out workspace gets a person across the workstation (seeded, motion A or
B) and the checker the arm now and the shipped predictor's 5 Monte Carlo samples at each step up to
2 s ahead, each sample its own capsules with the arm's radii plus the safety margin (the paper's
uncertainty-aware prediction); ``--person-scene union`` widens each step's samples to the calibrated
95 % radius instead (as ``plan --with-prediction``). ``--oracle-time S`` keeps only the blocked pairs
(in their seeded order) that RRT-Connect, with its own seed, solves in S s, and counts the dropped.
Prints success (graph and ablation: neural-only, i.e. every step of the path from the proposer, the
network or in the ablation the straight step; "with random candidates", the old measure that let
random steps count; and with repair), median planning time and
median EE path length per planner, and the ratios the issue asks about (stderr). A query is
*solvable* when some planner of the run found a valid path for it; the rates are over all queries,
and neural-only is also given over the solvable ones (``neural_only_solvable_rate``), with the count
of queries no planner solved (none are dropped); the JSON document
(schema hrcplan.bench.graph_planner/1) goes to stdout. Every path is validated by the core.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
from rich.table import Table

from hrcplan import planning, workspace
from hrcplan.errors import InputError
from hrcplan.experiments import harness
from hrcplan.io import console, emit_json
from hrcplan.paths import contract, shortcut
from hrcplan.scenarios import scenarios
from hrcplan.scene import load_scene
from hrcplan.workspace import MAX_TIME_LIMIT_S
from hrcplan_gnn.datasets import HELD_OUT  # never in training: `dataset paths` refuses them
from hrcplan_gnn.numpy_net import load as load_net
from hrcplan_gnn.planner import GraphPlanner

PLANNERS = ("graph", "graph_straight", "graph_straight_noise", "bfmt", "rrt", "rrtconnect")
ORACLE_DRAWS = 3  # with --oracle-time: blocked pairs drawn per query wanted, tried in order


def median(values) -> float:
    values = [v for v in values if v == v]
    return float(np.median(values)) if values else float("nan")


PERSON_SCENES = ("samples", "union")


def person_arm(ws, seed: int, kind: str = "samples"):
    """A seeded person across the workstation and their arm now and predicted (K = 5): ``samples``
    the 5 Monte Carlo samples as they are (the arm's radii plus its safety margin, as the paper's
    uncertainty-aware prediction: several possible poses per step), ``union`` each step's samples
    widened to the calibrated 95 % radius (what ``plan --with-prediction`` checks)."""
    from hrcplan.collision import HumanArm
    from hrcplan_gnn.datasets import person_arm as arm_of, random_person

    rng = np.random.default_rng(seed)
    arm = arm_of(random_person(rng), predicted=True, seed=int(rng.integers(1 << 30)))
    return arm if kind == "union" else HumanArm(arm.joints, arm.radii, arm.margin, arm.times_s)


def person_checker(ws, arm, kind: str):
    """The checker of ``ws`` with ``arm``: ``samples`` checks every sample's own capsules (not
    their merged envelope, which would widen them again), ``union`` the calibrated envelope."""
    checker = load_scene(ws, human=None, check_task=False, threads=1).checker
    return checker.with_human(arm, merge_samples=kind == "union") if arm is not None else checker


def solvable_pairs(checker, candidates, count: int, oracle_time_s: float, seed: int, resolution: float):
    """The first ``count`` of ``candidates`` (start/goal pairs, in order) that the oracle (RRT-Connect,
    its own seed per pair, ``oracle_time_s``) solves with a path the core validates, and how many
    candidates it tried before it had them. ``oracle_time_s`` 0: every candidate, none tried."""
    if oracle_time_s <= 0:
        return candidates[:count], 0
    oracle, kept, tried = planning.get_planner("rrtconnect"), [], 0
    for k, (start, goal) in enumerate(candidates):
        if len(kept) == count:
            break
        tried += 1
        problem = planning.PlanningProblem(checker, start, goal, oracle_time_s, seed + 7919 * (k + 1), None, resolution)
        if harness.solve_safely(lambda: oracle, problem).success:
            kept.append((start, goal))
    return kept, tried


def _post_processed(run: harness.Run, checker, seed: int, resolution: float, post) -> dict:
    """RRT-Connect's path given ``post(path, validity, fine, rng) -> (path, still bad)``, timed on top of
    its planning time and re-validated by the core (at its ``fine`` resolution)."""
    out = run.outcome
    if not out.success:
        return {"success": False, "planning_time_s": out.result.planning_time_s, "ee_path_length_m": float("nan")}
    problem = planning.PlanningProblem(checker, out.result.path[0], out.result.path[-1], 1.0, seed, None, resolution)
    fine = planning.validation_resolution(problem)
    t = time.perf_counter()
    path, bad = post(out.result.path, planning.Validity(checker), fine, np.random.default_rng(seed))
    elapsed = out.result.planning_time_s + time.perf_counter() - t
    ok = not bad and planning.validate_result(problem, planning.PlanResult(path, True, elapsed)).valid
    length = planning.ee_path_length(checker.robot, path, fine) if ok else float("nan")
    return {"success": ok, "planning_time_s": elapsed, "ee_path_length_m": length}


def shortcut_rrtconnect(run: harness.Run, checker, seed: int, graph: GraphPlanner, resolution: float) -> dict:
    """RRT-Connect's path shortcut once as the graph planner shortcuts its own, re-validated."""
    return _post_processed(run, checker, seed, resolution, lambda path, validity, fine, rng: (
        shortcut(path, validity, resolution, rng, graph.shortcut_attempts), False))


def graph_post_rrtconnect(run: harness.Run, checker, seed: int, graph: GraphPlanner, resolution: float) -> dict:
    """RRT-Connect's path given exactly the graph planner's post-processing: the contraction its repair
    makes, then :meth:`GraphPlanner.shorten` (shortcuts at the planning resolution and, where the core's
    finer check rejects them, again at that resolution), re-validated by the core."""
    return _post_processed(run, checker, seed, resolution, lambda path, validity, fine, rng: graph.shorten(
        contract(path, validity, resolution), validity, resolution, fine, rng))


PREVIOUS_PHASE = {"follow": 0, "wait": False, "join": False}  # --previous-planner: the neural phase before them
LABELS = {"graph": "graph (with repair)",
          "graph_previous": "graph without following a side, waiting and joining the branches (--previous-planner)",
          "graph_straight": "ablation: straight step, same candidates and sampling",
          "graph_straight_noise": "ablation: straight step and the same random candidates only",
          "graph_baseline": "graph with the baseline weights (--baseline-weights)",
          "bfmt": "BFMT* (stopped at +10 % of graph's EE length)", "rrt": "RRT", "rrtconnect": "RRT-Connect",
          "rrtstar": "RRT* (10x graph's time)",
          "rrtconnect_shortcut": "RRT-Connect + one shortcut pass at the planning resolution (graph's attempts)",
          "rrtconnect_same_post": "RRT-Connect + graph's post-processing (contraction, shortcut, fine re-shortcut)"}


def write_card_section(args, summary: dict, ratios: dict, queries: set, filtered: dict) -> None:
    """Put this run's table into the model card, replacing the section of an earlier run of the
    same kind (static or with the person)."""
    from hrcplan.io import atomic_write_text

    title = "## Planning benchmark" + (", static" + (", queries the oracle solves" if args.oracle_time > 0 else "")
                                       if not args.person else
                                       ", with the person's arm (now + 5 predicted samples)"
                                       + (", widened to the calibrated radius" if args.person_scene == "union" else ""))
    merged = getattr(args, "commands", None)
    command = (f"`python benchmarks/graph_planner.py --scenarios {args.scenarios} --time-limit {args.time_limit:g} "
               f"--seed {args.seed}{query_flags(args)}"
               f"{' --previous-planner' if 'graph_previous' in summary else ''}`")
    if merged and len(merged) == 1:
        command = f"`python benchmarks/graph_planner.py {merged[0]}` (the table from its output, `--merge`)"
    elif merged:
        command = ("runs of `python benchmarks/graph_planner.py` one after the other (`" + "`; `".join(merged)
                   + "`) merged with `--merge`")
    lines = [title, "", f"{command}: held-out workspaces "
             f"{', '.join(HELD_OUT)} (never in the training data), start/goal pairs whose straight line is "
             f"blocked, {'planners side by side on each query' if merged and len(merged) > 1 else 'one run, planners side by side'}.", "",
             "| planner | runs | success | neural-only (proposer steps only) | neural-only of solvable queries "
             "| with random candidates (old measure) | median time (s) | median EE length (m) |",
             "|---|---|---|---|---|---|---|---|"]
    for name, s in summary.items():
        no = f"{s['neural_only_rate']:.1%}" if "neural_only_rate" in s else ""
        ns = f"{s['neural_only_solvable_rate']:.1%}" if "neural_only_solvable_rate" in s else ""
        nr = f"{s['neural_only_with_random_rate']:.1%}" if "neural_only_with_random_rate" in s else ""
        lines.append(f"| {LABELS[name]} | {s['runs']} | {s['success_rate']:.1%} | {no} | {ns} | {nr} | "
                     f"{s['median_planning_time_s']:.3f} | {s['median_ee_path_length_m']:.3f} |")
    per = ", ".join(f"{w} {n}" for w, n in sorted(Counter(w for w, _ in queries).items()))
    lines += ["", f"{ratios['queries']} queries ({per}), {ratios['unsolved_by_any_planner']} solved by no planner of the run "
              "(counted as failures in every rate; solvable = solved by some planner of the run)."
              + (f" Queries kept: blocked pairs in order that RRT-Connect (its own seed) solves in {args.oracle_time:g} s; "
                 + ", ".join(f"{w} {f['unsolved_by_oracle']} of {f['tried']} tried dropped"
                             for w, f in sorted(filtered.items())) + "." if args.oracle_time > 0 else ""), "",
              "Ratios: " + "; ".join(f"{k} {v:.3f}" for k, v in ratios.items()), ""]
    card = Path(args.card)
    text = card.read_text()
    if title + "\n" in text:  # the whole line: the samples title is the start of the union one
        head, rest = text.split(title + "\n", 1)
        tail = rest[rest.find("\n## "):] if "\n## " in rest else ""
        text = head.rstrip("\n") + "\n\n" + "\n".join(lines) + tail
    else:
        text = text.rstrip("\n") + "\n\n" + "\n".join(lines)
    atomic_write_text(card, text)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenarios", type=int, default=20, help="per workspace")
    ap.add_argument("--time-limit", type=float, default=5.0, help="s per query")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--person", action="store_true", help="a person's arm now and predicted in every scene")
    ap.add_argument("--person-scene", choices=PERSON_SCENES, default=None,
                    help="with --person: the 5 Monte Carlo samples as they are (the paper's), or each step's "
                         "samples widened to the calibrated 95 %% radius (plan --with-prediction's)")
    ap.add_argument("--oracle-time", type=float, default=0.0,
                    help="keep only queries RRT-Connect (its own seed) solves in this many s (0: keep all)")
    ap.add_argument("--weights", default=None, help="graph-planner checkpoint folder (default: shipped)")
    ap.add_argument("--baseline-weights", default=None,
                    help="also run the graph planner with these weights (e.g. the previously shipped ones)")
    ap.add_argument("--previous-planner", action="store_true",
                    help="also run the planner without following a side, waiting and joining the branches "
                    "(same weights)")
    ap.add_argument("--card", default=None, help="model card (Markdown) to write this run's table into")
    ap.add_argument("--only", nargs="*", default=list(HELD_OUT), help="run these held-out workspaces only")
    ap.add_argument("--first-scenario", type=int, default=0,
                    help="skip the scenarios before this one (extend an earlier run to more --scenarios; merge them)")
    ap.add_argument("--merge", nargs="+", default=None,
                    help="summarise the runs of these earlier outputs (e.g. one per workspace) instead of running")
    args = ap.parse_args()
    unknown = sorted(set(args.only) - set(HELD_OUT))
    if unknown or not args.only:
        ap.error(f"--only: {', '.join(unknown) or 'no workspace'}; the held-out workspaces are {', '.join(HELD_OUT)}")
    if not 0 < args.time_limit <= MAX_TIME_LIMIT_S / 10:
        ap.error(f"--time-limit: {args.time_limit:g}: must be in (0, {MAX_TIME_LIMIT_S / 10:g}] s (RRT* gets ten times it)")
    if not 0 <= args.oracle_time <= MAX_TIME_LIMIT_S:
        ap.error(f"--oracle-time: {args.oracle_time:g}: must be in [0, {MAX_TIME_LIMIT_S:g}] s (0: keep every query)")
    if args.person_scene and not args.person:
        ap.error("--person-scene: only with --person")
    args.person_scene = args.person_scene or "samples"
    for key, folder in (("--weights", args.weights), ("--baseline-weights", args.baseline_weights)):
        if folder is None:
            continue
        try:  # the planners load lazily, and a run's crash is a failed run: a wrong folder would be 0 %
            load_net(folder)
        except InputError as exc:
            ap.error(f"{key}: {exc}")
    if args.card and not Path(args.card).is_file():
        ap.error(f"--card: {args.card}: no such file")
    if args.merge:
        return report(args, *merged(ap, args))
    report(args, *run_all(args))


def merged(ap: argparse.ArgumentParser, args) -> tuple[list[dict], dict]:
    """The runs of the ``--merge`` outputs, which must be runs of one kind (with or without the
    person, the same person scene and oracle filter, one seed and time limit) on different queries,
    and their oracle filter counts; ``args`` takes their settings, for the
    table and the card (the scenario count: the largest, as ``--first-scenario`` extends a run)."""
    import json

    docs = []
    for name in args.merge:
        try:
            doc = json.loads(open(name).read())
        except (OSError, ValueError) as exc:
            ap.error(f"--merge: {name}: {exc.strerror if isinstance(exc, OSError) else 'not JSON'}")
        if not isinstance(doc, dict) or doc.get("schema") != "hrcplan.bench.graph_planner/1" \
                or not isinstance(doc.get("runs"), list):
            ap.error(f"--merge: {name}: not a hrcplan.bench.graph_planner/1 document with runs")
        docs.append(doc)
    old = {"person_scene": lambda doc: "union" if doc.get("person") else None,  # outputs before these keys
           "oracle_time_s": lambda doc: 0.0}
    for key in ("person", "seed", "time_limit_s", "person_scene", "oracle_time_s"):
        values = {doc[key] if key in doc else old[key](doc) if key in old else getattr(args, key.removesuffix("_s"))
                  for doc in docs}
        if len(values) > 1:
            ap.error(f"--merge: the outputs differ in {key} ({', '.join(map(str, sorted(values, key=str)))})")
        if key == "person" and args.person and values != {True}:
            ap.error("--merge: --person given, but the outputs were run without the person")
        setattr(args, key.removesuffix("_s"), values.pop())
    rows = [r for doc in docs for r in doc["runs"]]
    queries = [(r["workspace"], r["scenario"]) for r in rows if r["planner"] == "graph"]
    if len(set(queries)) < len(queries):
        ap.error("--merge: a query is in more than one output (merge runs of different workspaces)")
    args.scenarios = max(doc.get("scenarios", args.scenarios) for doc in docs)
    settings = f"--time-limit {args.time_limit:g} --seed {args.seed}{query_flags(args)}"
    args.commands = [c for doc in docs for c in doc.get("commands") or  # outputs before commands were recorded
                     [f"--scenarios {doc.get('scenarios', 20)} {settings} --only "
                      + " ".join(sorted({r["workspace"].removeprefix("static_") for r in doc["runs"]}))]]
    filtered = {}
    for doc in docs:  # an extended run (--first-scenario) tried the earlier run's pairs again: the largest counts
        for ws, f in (doc.get("oracle_filter") or {}).items():
            filtered[ws] = max(filtered.get(ws, f), f, key=lambda x: x["tried"])
    return rows, filtered


def query_flags(args) -> str:
    """The options that define the queries and the scene, as a command line gives them."""
    return ((f" --person --person-scene {args.person_scene}" if args.person else "")
            + (f" --oracle-time {args.oracle_time:g}" if args.oracle_time > 0 else ""))


def run_all(args) -> tuple[list[dict], dict]:
    """Every planner on every scenario of the chosen held-out workspaces: one row per run, and per
    workspace how many blocked pairs the oracle tried and found no path for (see :func:`solvable_pairs`)."""
    graph = GraphPlanner(args.weights)
    planners = {"graph": graph, "graph_straight": GraphPlanner(args.weights, proposer="straight"),
                "graph_straight_noise": GraphPlanner(args.weights, proposer="straight", match_candidates=False),
                **{n: planning.get_planner(n) for n in ("bfmt", "rrt", "rrtconnect", "rrtstar")}}
    names = PLANNERS
    if args.baseline_weights:
        planners["graph_baseline"] = GraphPlanner(args.baseline_weights)
        names = names[:3] + ("graph_baseline",) + names[3:]
    if args.previous_planner:
        planners["graph_previous"] = GraphPlanner(args.weights, **PREVIOUS_PHASE)
        names = names[:3] + ("graph_previous",) + names[3:]
    rule = harness.ThresholdRule("graph", 1.1, ("bfmt",))
    rows, filtered = [], {}
    paths = [p for p in harness.shipped_workspaces("static") if p.stem in HELD_OUT and p.stem in args.only]
    for ws_path in paths:
        ws = workspace.load(ws_path)
        arm = person_arm(ws, harness.scenario_seed(args.seed, ws.name), args.person_scene) if args.person else None
        checker, res = person_checker(ws, arm, args.person_scene), ws.planning.resolution_rad
        wanted = args.scenarios * (ORACLE_DRAWS if args.oracle_time > 0 else 1)
        drawn = scenarios(checker, wanted, harness.scenario_seed(args.seed, ws.name), detour=True, resolution_rad=res)
        pairs, tried = solvable_pairs(checker, drawn, args.scenarios, args.oracle_time,
                                      harness.scenario_seed(args.seed, ws.name), res)
        if args.oracle_time > 0:
            filtered[ws.name] = {"tried": tried, "unsolved_by_oracle": tried - len(pairs)}
        console.print(f"{ws.name}: {len(pairs)} of {args.scenarios} start/goal pairs found"
                      f"{f' ({tried - len(pairs)} of {tried} tried dropped: the oracle found no path)' if tried else ''}"
                      f"{'' if len(pairs) == args.scenarios else ' (the free space is too small for more)' if len(drawn) < wanted else f' (all {wanted} pairs drawn were tried)'}",
                      highlight=False)
        for k, (start, goal) in enumerate(pairs):
            if k < args.first_scenario:
                continue
            seed = harness.scenario_seed(args.seed, ws.name, k)
            runs = {r.planner: r for r in harness.run_scenario(names, planners.__getitem__, checker, start, goal,
                                                                args.time_limit, seed, res, rule)}
            g = runs["graph"].outcome
            (star,) = harness.run_scenario(["rrtstar"], planners.__getitem__, checker, start, goal,
                                           max(0.05, 10 * g.result.planning_time_s), seed, res, rule)
            runs["rrtstar"] = star
            base = {"workspace": ws.name, "scenario": k}
            for name, run in runs.items():
                rows.append({**base, "planner": name, **run.fields()})
            rows.append({**base, "planner": "rrtconnect_shortcut",
                         **shortcut_rrtconnect(runs["rrtconnect"], checker, seed, graph, res)})
            rows.append({**base, "planner": "rrtconnect_same_post",
                         **graph_post_rrtconnect(runs["rrtconnect"], checker, seed, graph, res)})
            console.print(f"{ws.name} #{k}: " + " ".join(
                f"{n} {'ok' if r.outcome.success else 'FAIL'}{'*' if r.outcome.result.stats.get('neural_only') else ''}"
                f" {r.outcome.result.planning_time_s:.3f}s" for n, r in runs.items()), highlight=False)
    return rows, filtered


def report(args, rows: list[dict], filtered: dict) -> None:
    """The table and ratios (stderr), the card section (with --card) and the JSON document (stdout)."""
    if not rows:
        console.print("no query: the chosen workspaces gave no start/goal pair", highlight=False)
        raise SystemExit(1)
    names = [n for n in list(PLANNERS[:3]) + ["graph_previous", "graph_baseline"] + list(PLANNERS[3:])
             + ["rrtstar", "rrtconnect_shortcut", "rrtconnect_same_post"] if any(x["planner"] == n for x in rows)]
    solved = {(x["workspace"], x["scenario"]) for x in rows if x["success"]}
    queries = {(x["workspace"], x["scenario"]) for x in rows}
    summary = {}
    table = Table("planner", "runs", "success", "neural-only", "of solvable", "with random", "median time (s)", "median EE length (m)",
                  title=f"held-out {', '.join(HELD_OUT)}" + (" with the person's arm (now + 5 predicted)" if args.person
                                                              else ""))
    for name in names:
        r = [x for x in rows if x["planner"] == name]
        ok = [x for x in r if x["success"]]
        s = {"runs": len(r), "success_rate": len(ok) / max(1, len(r)),
             "median_planning_time_s": median([x["planning_time_s"] for x in ok]),
             "median_ee_path_length_m": median([x["ee_path_length_m"] for x in ok])}
        if name.startswith("graph"):
            neural = sum(bool(x["success"] and x["stats"].get("neural_only")) for x in r)
            s["neural_only_rate"] = neural / max(1, len(r))
            s["neural_only_solvable_rate"] = neural / max(1, sum((x["workspace"], x["scenario"]) in solved for x in r))
            s["neural_only_with_random_rate"] = sum(bool(x["success"] and x["stats"].get("neural_only_with_random"))
                                                    for x in r) / max(1, len(r))
            s["mean_random_steps"] = float(np.mean([x["stats"].get("random_steps", 0) for x in r])) if r else 0.0
            s["mean_proposer_steps"] = float(np.mean([x["stats"].get("proposer_steps", 0) for x in r])) if r else 0.0
            s["median_fallback_time_s"] = median([x["stats"].get("fallback_time_s", 0.0) for x in r])
            s["mean_candidates"] = float(np.mean([x["stats"].get("candidates", 0) for x in r])) if r else 0.0
            s["mean_network_calls"] = float(np.mean([x["stats"].get("network_calls", 0) for x in r])) if r else 0.0
        summary[name] = s
        table.add_row(name, str(s["runs"]), f"{s['success_rate']:.1%}",
                      f"{s['neural_only_rate']:.1%}" if "neural_only_rate" in s else "",
                      f"{s['neural_only_solvable_rate']:.1%}" if "neural_only_rate" in s else "",
                      f"{s['neural_only_with_random_rate']:.1%}" if "neural_only_with_random_rate" in s else "",
                      f"{s['median_planning_time_s']:.3f}", f"{s['median_ee_path_length_m']:.3f}")
    console.print(table)
    console.print(f"{len(queries)} queries, {len(queries) - len(solved)} solved by no planner of the run", highlight=False)
    g = summary["graph"]
    ratios = {
        "queries": len(queries), "unsolved_by_any_planner": len(queries) - len(solved),
        "neural_only_minus_ablation_points": 100 * (g["neural_only_rate"] - summary["graph_straight"]["neural_only_rate"]),
        "neural_only_minus_noise_ablation_points":
            100 * (g["neural_only_rate"] - summary["graph_straight_noise"]["neural_only_rate"]),
        "with_random_minus_ablation_points":
            100 * (g["neural_only_with_random_rate"] - summary["graph_straight"]["neural_only_with_random_rate"]),
        "with_random_minus_noise_ablation_points":
            100 * (g["neural_only_with_random_rate"] - summary["graph_straight_noise"]["neural_only_with_random_rate"]),
        **({"neural_only_minus_previous_planner_points":
            100 * (g["neural_only_rate"] - summary["graph_previous"]["neural_only_rate"]),
            "with_random_minus_previous_planner_points":
            100 * (g["neural_only_with_random_rate"] - summary["graph_previous"]["neural_only_with_random_rate"])}
           if "graph_previous" in summary else {}),
        **({"neural_only_minus_baseline_weights_points":
            100 * (g["neural_only_rate"] - summary["graph_baseline"]["neural_only_rate"]),
            "with_random_minus_baseline_weights_points":
            100 * (g["neural_only_with_random_rate"] - summary["graph_baseline"]["neural_only_with_random_rate"])}
           if "graph_baseline" in summary else {}),
        "time_vs_rrt": g["median_planning_time_s"] / summary["rrt"]["median_planning_time_s"],
        "time_vs_bfmt": g["median_planning_time_s"] / summary["bfmt"]["median_planning_time_s"],
        "ee_vs_rrtstar_10x_time": g["median_ee_path_length_m"] / summary["rrtstar"]["median_ee_path_length_m"],
        "ee_vs_rrtconnect_shortcut": g["median_ee_path_length_m"] / summary["rrtconnect_shortcut"]["median_ee_path_length_m"],
        **({"ee_vs_rrtconnect_same_post":
            g["median_ee_path_length_m"] / summary["rrtconnect_same_post"]["median_ee_path_length_m"]}
           if "rrtconnect_same_post" in summary else {}),  # outputs before the row have no such runs
    }
    # paired: the same scenarios solved by both
    by = {(x["workspace"], x["scenario"], x["planner"]): x for x in rows}
    pairs = [(by[(w, k, "graph")], by[(w, k, o)]) for (w, k, p) in by if p == "graph"
             for o in ("rrtstar", "rrtconnect_shortcut", "rrtconnect_same_post") if (w, k, o) in by]
    for other in ("rrtstar", "rrtconnect_shortcut", "rrtconnect_same_post")[:2 + ("rrtconnect_same_post" in summary)]:
        both = [(a["ee_path_length_m"], b["ee_path_length_m"]) for a, b in pairs
                if b["planner"] == other and a["success"] and b["success"]]
        ratios[f"paired_median_ee_ratio_vs_{other}"] = median([a / b for a, b in both])
    for key, value in ratios.items():
        console.print(f"{key}: {value:.3f}", highlight=False)
    if args.card:
        write_card_section(args, summary, ratios, queries, filtered)
    emit_json({"schema": "hrcplan.bench.graph_planner/1", "person": args.person,
               "person_scene": args.person_scene if args.person else None, "oracle_time_s": args.oracle_time,
               "oracle_filter": filtered, "seed": args.seed,
               "time_limit_s": args.time_limit, "scenarios": args.scenarios, "held_out": list(HELD_OUT),
               "commands": getattr(args, "commands", None) or [" ".join(sys.argv[1:])],
               "summary": summary, "ratios": ratios, "runs": rows})


if __name__ == "__main__":
    main()
