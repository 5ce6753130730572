"""Collision-check throughput: the single-call loop vs the batched call, and what exact answers
cost over hulls alone, side by side in one run.

    python benchmarks/collision.py [--n 20000] [--workspace workspaces/disassembly.yaml] [--motions 2000]
                                   [--sections throughput,exact,singles,planners,person] [--singles 1000]
                                   [--planners rrt,rrtconnect,rrtstar,bfmt,graph] [--scenarios 2]

Prints (``throughput``) configurations per second for: ``in_collision`` called per configuration
from Python (stop at first contact), the batched tree broad phase on 1 thread and on every thread,
and the arm as K x M predicted capsules (merged per step, the default, and each sample apart);
then the ratios. Then (``exact``), on every shipped static workspace (1 thread): the exact checker (hulls,
then the meshes of configurations whose hulls collide) against hulls alone, on random
configurations (``valid_batch``) and on a planner's work, straight motions of at most 0.3 rad per
joint from valid configurations (``motion_valid`` at 0.02 rad); the best of five alternating
rounds; and how many configurations the two disagree on (hull-colliding, mesh-free). Then where
the time goes on the random configurations (us per configuration): a hull pass split into forward
kinematics, placements and broad phase, and narrow phase; and the exact checker's stages in the
order it gives random configurations (witnesses, the mesh's largest triangles, on all; hulls of
the rest; meshes where both are unsure), with the share each settles.
Then where exactness costs what a planner pays (``singles``): one configuration per call
(``in_collision`` and ``is_valid``, as OMPL's state validity checker asks), uniform random in the
limits, exact against hulls alone, on every static workspace. Then (``planners``) each planner
end to end on the same queries and seeds, with the exact checker and with the same checker
hulls-only: the planner's own time (RRT* runs for a fixed ``--rrtstar-time``, so its measure is
iterations done in that time), and, since the two checkers' answers differ on a few
configurations and a planner's search then goes elsewhere, the checks the planner made with the
exact checker (the core's validation of its path included) replayed on both: that ratio is the
checker's cost on that planner's own work, free of the search's divergence.
Then (``person``), on every static workspace with a seeded person and the arm now and predicted
(K = 5, 2 s ahead, as ``benchmarks/graph_planner.py --person --person-scene union`` sets it), 1 thread: the checker's
yes/no checks, which skip the arm capsules inside other ones, against the same checks with every
capsule (random configurations and planner-like motions, best of three alternating rounds), and
that both answer the same.
The goal (issue 15) is an exact / hull ratio >= 0.8 on the static workspaces. Tables go to
stderr, a JSON document (schema hrcplan.bench.collision/1) to stdout.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

from hrcplan import planning, workspace
from hrcplan.collision import HUMAN_PREFIX, CollisionChecker, HumanArm, witness_model
from hrcplan.experiments.harness import scenario_seed, shipped_workspaces
from hrcplan.io import emit_json
from hrcplan.scenarios import scenarios
from hrcplan.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]
SECTIONS = ("throughput", "exact", "singles", "planners", "person")
CHECKS = ("is_valid", "valid_batch", "all_valid", "motion_valid", "first_invalid")  # what a planner may ask


def say(*lines: str) -> None:
    print(*lines, sep="\n", file=sys.stderr)


def rate(fn, qs) -> float:
    t = time.perf_counter()
    fn(qs)
    return len(qs) / (time.perf_counter() - t)


def load_average() -> float:
    return os.getloadavg()[0]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--workspace", default=str(ROOT / "workspaces" / "disassembly.yaml"))
    ap.add_argument("--motions", type=int, default=2000, help="motions per static workspace")
    ap.add_argument("--sections", default=",".join(SECTIONS), help=f"any of {','.join(SECTIONS)}")
    ap.add_argument("--singles", type=int, default=1000, help="single calls per static workspace")
    ap.add_argument("--planners", default="rrt,rrtconnect,rrtstar,bfmt,graph")
    ap.add_argument("--scenarios", type=int, default=2, help="queries per static workspace")
    ap.add_argument("--time-limit", type=float, default=5.0, help="s per query")
    ap.add_argument("--rrtstar-time", type=float, default=0.5, help="s per RRT* query (it runs to the limit)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    sections = args.sections.split(",")
    unknown = set(sections) - set(SECTIONS)
    if unknown:
        ap.error(f"--sections: unknown {', '.join(sorted(unknown))}; known: {', '.join(SECTIONS)}")
    doc = {"schema": "hrcplan.bench.collision/1", "cpus": os.cpu_count(), "load_average_1min_before": load_average()}
    if "throughput" in sections:
        doc["throughput"] = throughput(args.workspace, args.n)
    if "exact" in sections:
        doc["exact"] = exact_cost(args.n // 4, args.motions)
    if "singles" in sections:
        doc["singles"] = singles(args.singles)
    if "planners" in sections:
        doc["planners"] = planners(args.planners.split(","), args.scenarios, args.time_limit, args.rrtstar_time,
                                   args.seed)
    if "person" in sections:
        doc["person"] = person(args.n // 4, args.motions // 4, args.seed)
    doc["load_average_1min_after"] = load_average()
    say(f"load average (1 min) {doc['load_average_1min_before']:.2f} before, {doc['load_average_1min_after']:.2f} "
        f"after, on {os.cpu_count()} CPUs")
    emit_json(doc)


def throughput(path: str, n: int) -> dict:
    """The single-call loop against the batched call on 1 and every thread, with the arm as K x M
    predicted capsules (merged per step, and each sample apart), on ``path``: configurations/s."""
    scene = load_scene(workspace.load(path))
    checker = scene.checker
    rng = np.random.default_rng(0)
    qs = rng.uniform(scene.robot.lower / 2, scene.robot.upper / 2, (n, scene.robot.dof))
    free = qs[~checker.collides_batch(qs)]  # free configurations cost the most: every pair is tested
    one = CollisionChecker(scene.robot, scene.workspace.obstacles, checker.human, threads=1)
    arm = checker.human
    rng_arm = np.random.default_rng(1)
    samples = np.repeat(np.repeat(arm.joints, 5, 0), 10, 1) + rng_arm.normal(0.0, 0.01, (5, 10, 3, 3))
    predicted = checker.with_human(HumanArm(samples, arm.radii, arm.margin))  # merged: one envelope per step
    exact = checker.with_human(HumanArm(samples, arm.radii, arm.margin), merge_samples=False)

    rows = []
    for label, qset in (("random", qs), ("collision-free", free)):
        n_loop = min(len(qset), 3000)
        loop = rate(lambda q: [checker.in_collision(x) for x in q], qset[:n_loop])
        rows.append({"configurations": label, "n": len(qset), "loop_per_s": loop,
                     "batch_1_thread_per_s": rate(one.collides_batch, qset),
                     "batch_per_s": rate(checker.collides_batch, qset),
                     "predicted_merged_per_s": rate(predicted.collides_batch, qset),
                     "predicted_apart_per_s": rate(exact.collides_batch, qset)})
    say(f"workspace {Path(path).name}: {checker.num_pairs} pairs with the current arm; 5 samples x 10 "
        f"predicted steps: {predicted.num_pairs} pairs merged per step, {exact.num_pairs} each sample apart; "
        f"{checker.threads} threads",
        f"{'configurations':>15} {'n':>6} {'loop/s':>10} {'batch 1T/s':>11} {'batch/s':>10} "
        f"{'5x10 merged/s':>14} {'5x10 apart/s':>13} {'batch/loop':>11} {'1T/loop':>8}")
    for r in rows:
        say(f"{r['configurations']:>15} {r['n']:>6} {r['loop_per_s']:>10.0f} {r['batch_1_thread_per_s']:>11.0f} "
            f"{r['batch_per_s']:>10.0f} {r['predicted_merged_per_s']:>14.0f} {r['predicted_apart_per_s']:>13.0f} "
            f"{r['batch_per_s'] / r['loop_per_s']:>10.1f}x {r['batch_1_thread_per_s'] / r['loop_per_s']:>7.1f}x")
    return {"workspace": Path(path).name, "threads": checker.threads, "rows": rows}


def static_checkers(path: Path) -> tuple[CollisionChecker, CollisionChecker, workspace.Workspace]:
    """The exact checker of a static workspace (1 thread), the same checker hulls-only, and the workspace."""
    ws = workspace.load(path)
    scene = load_scene(ws, check_task=False, threads=1)
    hulls = CollisionChecker(scene.robot, ws.obstacles, scene.checker.human, threads=1, exact=False)
    return scene.checker, hulls, ws


def exact_cost(n: int, motions: int) -> dict:
    """Exact (hulls, then meshes) against hulls alone on the static workspaces, 1 thread."""
    say(f"\nexact vs hulls alone, 1 thread: {n} random configurations and {motions} motions per workspace",
        f"{'workspace':>22} {'hull cfg/s':>11} {'exact cfg/s':>12} {'ratio':>6} {'hull mot/s':>11} "
        f"{'exact mot/s':>12} {'ratio':>6} {'hull-only hits':>15}")
    totals, profiles, rows = np.zeros(4), [], []
    for path in shipped_workspaces("static"):
        exact, hulls, ws = static_checkers(path)
        name = ws.name
        rng = np.random.default_rng(0)
        qs = rng.uniform(exact.robot.lower, exact.robot.upper, (n, exact.robot.dof))
        starts = qs[exact.valid_batch(qs)][:motions]
        ends = starts + rng.uniform(-0.3, 0.3, starts.shape)
        pairs = list(zip(starts, ends))

        def motion_rate(checker):
            return lambda ps: [checker.motion_valid(a, b, 0.02) for a, b in ps]

        cfg = [0.0, 0.0]
        mot = [0.0, 0.0]
        for _ in range(5):  # alternate, so that a busy moment of the machine hits both
            cfg = [max(cfg[0], rate(hulls.valid_batch, qs)), max(cfg[1], rate(exact.valid_batch, qs))]
            mot = [max(mot[0], rate(motion_rate(hulls), pairs)), max(mot[1], rate(motion_rate(exact), pairs))]
        only_hull = int((exact.valid_batch(qs) & ~hulls.valid_batch(qs)).sum())
        totals += [len(qs) / cfg[0], len(qs) / cfg[1], len(pairs) / mot[0], len(pairs) / mot[1]]
        rows.append({"workspace": name, "hull_configurations_per_s": cfg[0], "exact_configurations_per_s": cfg[1],
                     "hull_motions_per_s": mot[0], "exact_motions_per_s": mot[1], "hull_only_collisions": only_hull})
        say(f"{name:>22} {cfg[0]:>11.0f} {cfg[1]:>12.0f} {cfg[1] / cfg[0]:>6.2f} {mot[0]:>11.0f} "
            f"{mot[1]:>12.0f} {mot[1] / mot[0]:>6.2f} {only_hull:>15}")
        profiles.append(profile(exact, qs))
    ratios = {"configurations": totals[0] / totals[1], "motions": totals[2] / totals[3]}
    say(f"all static workspaces: exact throughput / hull throughput = {ratios['configurations']:.2f} "
        f"(configurations), {ratios['motions']:.2f} (motions)")
    p = np.mean(profiles, axis=0)
    say(f"\nwhere the time goes on random configurations (mean over the workspaces, 1 thread, us per configuration "
        f"of the batch):\n  one hull pass {p[0]:.2f} = forward kinematics {p[1]:.2f} + placements and broad phase "
        f"(AABB trees, no pair tested) {p[2] - p[1]:.2f} + narrow phase {p[0] - p[2]:.2f}\n"
        f"  exact: witnesses on all {p[3]:.2f}, settling {p[4]:.0%}; hulls of the rest {p[5]:.2f}, leaving "
        f"{p[6]:.1%} unsure; meshes of those {p[7]:.2f}\n  sum {p[3] + p[5] + p[7]:.2f} against {p[0]:.2f}: "
        f"ratio {p[0] / (p[3] + p[5] + p[7]):.2f}")
    keys = ("hull_pass", "kinematics", "kinematics_and_broad_phase", "witnesses", "witness_share", "hulls_of_rest",
            "unsure_share", "meshes_of_unsure")
    return {"configurations": n, "motions": motions, "rows": rows, "ratios": ratios,
            "profile_us": dict(zip(keys, map(float, p)))}


def every_capsule(checker: CollisionChecker) -> CollisionChecker:
    """``checker`` whose yes/no checks test every arm capsule, covered ones too (the reference)."""
    full = checker.with_human(checker.human)  # a new checker, with every setting of ``checker``
    full.checked_geom, full.checked_mesh_geom = full.geom, full.mesh_geom
    full.witness_geom = full._build_geometry(witness_model(full.robot.mesh_model))
    return full


def person(n: int, motions: int, seed: int) -> dict:
    """Yes/no checks with the covered arm capsules skipped against every capsule, with the person's
    arm now and predicted on every static workspace, 1 thread."""
    from hrcplan_gnn.datasets import person_arm, random_person

    say(f"\nthe person's arm now and predicted (K = 5, 2 s), 1 thread: covered capsules skipped vs every capsule, "
        f"{n} random configurations and {motions} motions per workspace",
        f"{'workspace':>22} {'capsules':>9} {'checked':>8} {'all cfg/s':>10} {'skip cfg/s':>11} {'ratio':>6} "
        f"{'all mot/s':>10} {'skip mot/s':>11} {'ratio':>6} {'differ':>7}")
    rows, totals = [], np.zeros(4)
    for path in shipped_workspaces("static"):
        ws = workspace.load(path)
        rng = np.random.default_rng(scenario_seed(seed, ws.name))
        arm = person_arm(random_person(rng), predicted=True, seed=int(rng.integers(1 << 30)))
        skip = load_scene(ws, human=arm, check_task=False, threads=1).checker
        full = every_capsule(skip)
        qs = rng.uniform(skip.robot.lower, skip.robot.upper, (n, skip.robot.dof))
        flags = full.valid_batch(qs)
        differ = int((flags != skip.valid_batch(qs)).sum())
        starts = qs[flags][:motions]
        pairs = list(zip(starts, starts + rng.uniform(-0.3, 0.3, starts.shape)))
        answers = [[c.motion_valid(a, b, 0.02) for a, b in pairs] for c in (full, skip)]
        differ += sum(x != y for x, y in zip(*answers))
        cfg, mot = [0.0, 0.0], [0.0, 0.0] if pairs else [float("nan")] * 2  # no free start: no motions
        for _ in range(3):  # alternate, so that a busy moment of the machine hits both
            for i, c in enumerate((full, skip)):
                cfg[i] = max(cfg[i], rate(c.valid_batch, qs))
                if pairs:
                    mot[i] = max(mot[i], rate(lambda ps: [c.motion_valid(a, b, 0.02) for a, b in ps], pairs))
        capsules, checked = (sum(go.name.startswith(HUMAN_PREFIX) for go in c.checked_geom.geometryObjects)
                             for c in (full, skip))
        rows.append({"workspace": ws.name, "arm_capsules": capsules, "arm_capsules_checked": checked,
                     "every_capsule_configurations_per_s": cfg[0], "configurations_per_s": cfg[1],
                     "every_capsule_motions_per_s": mot[0], "motions_per_s": mot[1], "motions": len(pairs),
                     "answers_differ": differ})
        totals += [n / cfg[0], n / cfg[1]] + ([len(pairs) / mot[0], len(pairs) / mot[1]] if pairs else [0, 0])
        say(f"{ws.name:>22} {capsules:>9} {checked:>8} {cfg[0]:>10.0f} {cfg[1]:>11.0f} {cfg[1] / cfg[0]:>6.2f} "
            f"{mot[0]:>10.0f} {mot[1]:>11.0f} {mot[1] / mot[0]:>6.2f} {differ:>7}")
    ratios = {"configurations": totals[0] / totals[1], "motions": totals[2] / totals[3]}
    say(f"all static workspaces: throughput skipping covered capsules / with every capsule = "
        f"{ratios['configurations']:.2f} (configurations), {ratios['motions']:.2f} (motions); "
        f"answers that differ: {sum(r['answers_differ'] for r in rows)}")
    return {"configurations": n, "rows": rows, "ratios": ratios}


def singles(n: int) -> dict:
    """One configuration per call, exact against hulls alone, on ``n`` uniform random configurations
    per static workspace (1 thread, best of three alternating rounds): calls/s."""
    say(f"\nsingle calls (a planner's state checks), 1 thread: {n} uniform random configurations per workspace",
        f"{'workspace':>22} {'hull-colliding':>15} {'in_collision hull/s':>20} {'exact/s':>8} {'ratio':>6} "
        f"{'is_valid hull/s':>16} {'exact/s':>8} {'ratio':>6}")
    rows, totals = [], np.zeros(4)
    for path in shipped_workspaces("static"):
        exact, hulls, ws = static_checkers(path)
        qs = np.random.default_rng(0).uniform(exact.robot.lower, exact.robot.upper, (n, exact.robot.dof))
        best = np.zeros(4)
        for _ in range(3):  # alternate, so that a busy moment of the machine hits both
            for i, fn in enumerate((hulls.in_collision, exact.in_collision, hulls.is_valid, exact.is_valid)):
                best[i] = max(best[i], rate(lambda q: [fn(x) for x in q], qs))
        agree = [exact.in_collision(q) == exact.check(q).in_collision for q in qs[:200]]
        assert all(agree), f"{ws.name}: in_collision and check disagree"
        share = float(np.mean([hulls.in_collision(q) for q in qs]))
        totals += n / best
        rows.append({"workspace": ws.name, "hull_colliding_share": share, "in_collision_hull_per_s": best[0],
                     "in_collision_exact_per_s": best[1], "is_valid_hull_per_s": best[2],
                     "is_valid_exact_per_s": best[3]})
        say(f"{ws.name:>22} {share:>15.0%} {best[0]:>20.0f} {best[1]:>8.0f} {best[1] / best[0]:>6.2f} "
            f"{best[2]:>16.0f} {best[3]:>8.0f} {best[3] / best[2]:>6.2f}")
    ratios = {"in_collision": totals[0] / totals[1], "is_valid": totals[2] / totals[3]}
    say(f"all static workspaces: exact / hull calls per second = {ratios['in_collision']:.2f} (in_collision), "
        f"{ratios['is_valid']:.2f} (is_valid)")
    return {"configurations": n, "rows": rows, "ratios": ratios}


class Recorder:
    """A checker that answers as ``checker`` does and records every check a planner asks of it
    (through the problem's validity, and the core's validation of the path)."""

    def __init__(self, checker: CollisionChecker):
        self.checker, self.calls = checker, []

    def __getattr__(self, name: str):
        attr = getattr(self.checker, name)
        if name not in CHECKS:
            return attr

        def recorded(*args):
            self.calls.append((name, args))
            return attr(*args)

        return recorded


def replay(checker: CollisionChecker, calls: list) -> dict[str, float]:
    """Seconds ``checker`` spends on the recorded ``calls``, per kind of check."""
    spent = dict.fromkeys(CHECKS, 0.0)
    for name, args in calls:
        t = time.perf_counter()
        getattr(checker, name)(*args)
        spent[name] += time.perf_counter() - t
    return spent


def planners(names: list[str], count: int, time_limit_s: float, rrtstar_time_s: float, seed: int) -> dict:
    """Each planner on ``count`` blocked queries per static workspace (drawn valid for the hulls, so
    valid for both checkers), with the exact checker and with hulls alone, same seeds; then the
    checks of the exact run replayed on both (best of two alternating rounds)."""
    say(f"\nplanners end to end, 1 thread: {count} blocked queries per static workspace, same seeds; "
        f"RRT* for {rrtstar_time_s:g} s, the others up to {time_limit_s:g} s")
    found = {name: planning.get_planner(name) for name in names}
    runs = []
    for path in shipped_workspaces("static"):
        exact, hulls, ws = static_checkers(path)
        queries = scenarios(hulls, count, scenario_seed(seed, ws.name), detour=True)
        for k, (start, goal) in enumerate(queries):
            for name, planner in found.items():
                limit = rrtstar_time_s if name == "rrtstar" else time_limit_s
                run = {"workspace": ws.name, "query": k, "planner": name}
                for label, checker in (("hull", hulls), ("exact", exact)):
                    recorder = Recorder(checker)
                    problem = planning.PlanningProblem(recorder, start, goal, limit, scenario_seed(seed, ws.name, k),
                                                       None, ws.planning.resolution_rad)
                    outcome = planning.solve(planner, problem)
                    run[label] = {"planning_time_s": outcome.result.planning_time_s, "success": outcome.success,
                                  "iterations": outcome.result.stats.get("iterations"), "checks": len(recorder.calls)}
                    calls = recorder.calls
                spent = [replay(hulls, calls), replay(exact, calls)]
                again = [replay(hulls, calls), replay(exact, calls)]
                run["replay_s"] = {label: {kind: min(a[kind], b[kind]) for kind in CHECKS}
                                   for label, a, b in zip(("hull", "exact"), spent, again)}
                runs.append(run)
    return summarize(names, runs)


def summarize(names: list[str], runs: list[dict]) -> dict:
    """Per planner: success, the sums of planning time (or RRT*'s iterations) with hulls and exact,
    and of the replayed checks per kind, and their ratios; prints a table."""
    say(f"{'planner':>11} {'runs':>5} {'ok hull':>8} {'ok exact':>9} {'hull s':>8} {'exact s':>8} {'ratio':>6} "
        f"{'replay hull s':>14} {'exact s':>8} {'ratio':>6}  replayed exact s by check (ratio)")
    summary = []
    for name in names:
        mine = [r for r in runs if r["planner"] == name]
        row = {"planner": name, "runs": len(mine)}
        for label in ("hull", "exact"):
            row[f"success_{label}"] = sum(r[label]["success"] for r in mine)
            row[f"planning_time_{label}_s"] = sum(r[label]["planning_time_s"] for r in mine)
            row[f"iterations_{label}"] = sum(r[label]["iterations"] or 0 for r in mine)
            row[f"replay_{label}_s"] = {kind: sum(r["replay_s"][label][kind] for r in mine) for kind in CHECKS}
        fixed_time = name == "rrtstar"
        # the throughput ratio exact / hull: time ratio, or RRT*'s iterations in the same time
        row["ratio"] = (row["iterations_exact"] / max(row["iterations_hull"], 1) if fixed_time
                        else row["planning_time_hull_s"] / row["planning_time_exact_s"])
        hull_s, exact_s = sum(row["replay_hull_s"].values()), sum(row["replay_exact_s"].values())
        row["replay_ratio"] = hull_s / exact_s
        summary.append(row)
        measure = (f"{row['iterations_hull']:>8} {row['iterations_exact']:>8}" if fixed_time else
                   f"{row['planning_time_hull_s']:>8.2f} {row['planning_time_exact_s']:>8.2f}")
        kinds = ", ".join(f"{kind} {row['replay_exact_s'][kind]:.2f} ({row['replay_hull_s'][kind] / row['replay_exact_s'][kind]:.2f})"
                          for kind in CHECKS if row["replay_exact_s"][kind] > 0)
        say(f"{name:>11} {len(mine):>5} {row['success_hull']:>8} {row['success_exact']:>9} {measure} "
            f"{row['ratio']:>6.2f} {hull_s:>14.2f} {exact_s:>8.2f} {row['replay_ratio']:>6.2f}  {kinds}")
    say("(ratio: hull time / exact time, for RRT* exact iterations / hull iterations in the same time; "
        "replay: the exact run's checks timed on both)")
    return {"summary": summary, "runs": runs}


def profile(checker: CollisionChecker, qs: np.ndarray) -> list[float]:
    """Us per configuration of ``qs`` (best of three) of: one hull pass; the forward kinematics
    alone (a pool without geometry); kinematics, placements and broad phase without a pair to test;
    the exact checker's stages on random configurations (witnesses on all, hulls of the rest,
    meshes of the configurations whose hulls collide and whose witnesses do not), with the shares
    of ``qs`` the witnesses settle and that are left unsure."""
    import pinocchio as pin

    def pass_us(fn, q):
        return 1e6 * min(timed(fn, q) for _ in range(3)) / len(qs) if len(q) else 0.0

    def timed(fn, q):
        t = time.perf_counter()
        fn(q)
        return time.perf_counter() - t

    def pool_pass(pool):
        return lambda q: pin.computeCollisionsInParallel(1, pool, np.asfortranarray(q.T), True)

    model = checker.robot.model
    no_pairs = checker.checked_geom.clone()
    no_pairs.removeAllCollisionPairs()
    kinematics_only = pin.TreeBroadPhaseManagerPool_DynamicAABBTreeCollisionManager(model, pin.GeometryModel(), 1)
    broad_only = pin.TreeBroadPhaseManagerPool_DynamicAABBTreeCollisionManager(model, no_pairs, 1)
    settled = checker._collides(checker.witness_pool, qs)
    rest = qs[~settled]
    unsure = rest[checker._collides(checker.pool, rest)]
    return [pass_us(pool_pass(checker.pool), qs), pass_us(pool_pass(kinematics_only), qs),
            pass_us(pool_pass(broad_only), qs), pass_us(pool_pass(checker.witness_pool), qs), settled.mean(),
            pass_us(pool_pass(checker.pool), rest), len(unsure) / len(qs),
            pass_us(pool_pass(checker.mesh_pool), unsure)]


if __name__ == "__main__":
    main()
