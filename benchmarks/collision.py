"""Collision-check throughput: the single-call loop vs the batched call, and what exact answers
cost over hulls alone, side by side in one run.

    python benchmarks/collision.py [--n 20000] [--workspace workspaces/disassembly.yaml] [--motions 2000]

Prints configurations per second for: Pinocchio's narrow phase called per configuration from
Python (stop at first contact), the batched tree broad phase on 1 thread and on every thread,
and the arm as K x M predicted capsules (merged per step, the default, and each sample apart);
then the ratios. Then, on every shipped static workspace (1 thread): the exact checker (hulls,
then the meshes of configurations whose hulls collide) against hulls alone, on random
configurations (``valid_batch``) and on a planner's work, straight motions of at most 0.3 rad per
joint from valid configurations (``motion_valid`` at 0.02 rad); the best of three alternating
rounds; and how many configurations the two disagree on (hull-colliding, mesh-free). Then where
the exact checker's time goes on the random configurations: the share whose hulls collide, whose
witnesses (each mesh's largest triangles) settle them, that need the meshes, and the cost of a
pass of each geometry over them (us per configuration) beside the plain order hulls -> meshes.
The goal (issue 15) is an exact / hull ratio >= 0.8 on the static workspaces.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from hrcplan import workspace
from hrcplan.collision import CollisionChecker, HumanArm
from hrcplan.experiments.harness import shipped_workspaces
from hrcplan.scene import load_scene

ROOT = Path(__file__).resolve().parents[1]


def rate(fn, qs: np.ndarray) -> float:
    t = time.perf_counter()
    fn(qs)
    return len(qs) / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--workspace", default=str(ROOT / "workspaces" / "disassembly.yaml"))
    ap.add_argument("--motions", type=int, default=2000, help="motions per static workspace")
    args = ap.parse_args()
    scene = load_scene(workspace.load(args.workspace))
    checker = scene.checker
    rng = np.random.default_rng(0)
    qs = rng.uniform(scene.robot.lower / 2, scene.robot.upper / 2, (args.n, scene.robot.dof))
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
        b1 = rate(one.collides_batch, qset)
        bn = rate(checker.collides_batch, qset)
        bp = rate(predicted.collides_batch, qset)
        be = rate(exact.collides_batch, qset)
        rows.append((label, len(qset), loop, b1, bn, bp, be))
    print(f"workspace {Path(args.workspace).name}: {checker.num_pairs} pairs with the current arm; 5 samples x 10 "
          f"predicted steps: {predicted.num_pairs} pairs merged per step, {exact.num_pairs} each sample apart; "
          f"{checker.threads} threads")
    print(f"{'configurations':>15} {'n':>6} {'loop/s':>10} {'batch 1T/s':>11} {'batch/s':>10} "
          f"{'5x10 merged/s':>14} {'5x10 apart/s':>13} {'batch/loop':>11} {'1T/loop':>8}")
    for label, n, loop, b1, bn, bp, be in rows:
        print(f"{label:>15} {n:>6} {loop:>10.0f} {b1:>11.0f} {bn:>10.0f} {bp:>14.0f} {be:>13.0f} "
              f"{bn / loop:>10.1f}x {b1 / loop:>7.1f}x")
    exact_cost(args.n // 4, args.motions)


def best_rate(fn, items, rounds: int = 3) -> float:
    return max(rate(fn, items) for _ in range(rounds))


def exact_cost(n: int, motions: int) -> None:
    """Exact (hulls, then meshes) against hulls alone on the static workspaces, 1 thread."""
    print(f"\nexact vs hulls alone, 1 thread: {n} random configurations and {motions} motions per workspace")
    print(f"{'workspace':>22} {'hull cfg/s':>11} {'exact cfg/s':>12} {'ratio':>6} {'hull mot/s':>11} "
          f"{'exact mot/s':>12} {'ratio':>6} {'hull-only hits':>15}")
    totals, profiles = np.zeros(4), []
    for path in shipped_workspaces("static"):
        ws = workspace.load(path)
        scene = load_scene(ws, check_task=False, threads=1)
        exact = scene.checker
        hulls = CollisionChecker(scene.robot, ws.obstacles, exact.human, threads=1, exact=False)
        rng = np.random.default_rng(0)
        qs = rng.uniform(scene.robot.lower, scene.robot.upper, (n, scene.robot.dof))
        starts = qs[exact.valid_batch(qs)][:motions]
        ends = starts + rng.uniform(-0.3, 0.3, starts.shape)
        pairs = list(zip(starts, ends))

        def motion_rate(checker):
            return lambda ps: [checker.motion_valid(a, b, 0.02) for a, b in ps]

        cfg = [0.0, 0.0]
        mot = [0.0, 0.0]
        for _ in range(3):  # alternate, so that a busy moment of the machine hits both
            cfg = [max(cfg[0], rate(hulls.valid_batch, qs)), max(cfg[1], rate(exact.valid_batch, qs))]
            mot = [max(mot[0], rate(motion_rate(hulls), pairs)), max(mot[1], rate(motion_rate(exact), pairs))]
        only_hull = int((exact.valid_batch(qs) & ~hulls.valid_batch(qs)).sum())
        totals += [len(qs) / cfg[0], len(qs) / cfg[1], len(pairs) / mot[0], len(pairs) / mot[1]]
        print(f"{ws.name:>22} {cfg[0]:>11.0f} {cfg[1]:>12.0f} {cfg[1] / cfg[0]:>6.2f} {mot[0]:>11.0f} "
              f"{mot[1]:>12.0f} {mot[1] / mot[0]:>6.2f} {only_hull:>15}")
        profiles.append(profile(exact, qs))
    print(f"all static workspaces: exact throughput / hull throughput = {totals[0] / totals[1]:.2f} "
          f"(configurations), {totals[2] / totals[3]:.2f} (motions)")
    p = np.mean(profiles, axis=0)
    print(f"\nwhere the time goes on random configurations (mean over the workspaces, 1 thread): hulls collide "
          f"{p[0]:.0%}, witnesses settle {p[1]:.0%}, meshes needed {p[2]:.1%} (of which {p[3]:.0%} collide)\n"
          f"pass over all, us/configuration: hulls {p[4]:.2f}, witnesses {p[5]:.2f}, meshes {p[6]:.2f}; a mesh "
          f"confirmation costs {p[7]:.1f} us per configuration whose hulls collide ({p[8]:.1f} us where witnesses "
          f"miss)\nplain order hulls -> meshes: ratio {p[4] / (p[4] + p[0] * p[7]):.2f}; witnesses first, hulls "
          f"of the rest, meshes where both are unsure: ratio {p[4] / (p[5] + (1 - p[1]) * p[4] + p[2] * p[8]):.2f}")


def profile(checker: CollisionChecker, qs: np.ndarray) -> list[float]:
    """Shares of ``qs`` whose hulls collide, that witnesses settle, that need meshes (and of those the
    colliding share); us per configuration of one pass of hulls, witnesses, meshes over all of
    ``qs``, of meshes over the hull-colliding ones and over the unsettled ones."""
    def pass_us(pool, q):
        return 1e6 / max(rate(lambda x: checker._collides(pool, x), q) for _ in range(3)) if len(q) else 0.0

    hull = checker._collides(checker.pool, qs)
    witness = checker._collides(checker.witness_pool, qs)
    unsure = hull & ~witness
    mesh_unsure = checker._collides(checker.mesh_pool, qs[unsure])
    return [hull.mean(), witness.mean(), unsure.mean(), mesh_unsure.mean() if len(mesh_unsure) else 0.0,
            pass_us(checker.pool, qs), pass_us(checker.witness_pool, qs), pass_us(checker.mesh_pool, qs),
            pass_us(checker.mesh_pool, qs[hull]), pass_us(checker.mesh_pool, qs[unsure])]


if __name__ == "__main__":
    main()
