"""Collision-check throughput: the single-call loop vs the batched call, and what exact answers
cost over hulls alone, side by side in one run.

    python benchmarks/collision.py [--n 20000] [--workspace workspaces/disassembly.yaml] [--motions 2000]

Prints configurations per second for: Pinocchio's narrow phase called per configuration from
Python (stop at first contact), the batched tree broad phase on 1 thread and on every thread,
and the arm as K x M predicted capsules (merged per step, the default, and each sample apart);
then the ratios. Then, on every shipped static workspace (1 thread): the exact checker (hulls,
then the meshes of configurations whose hulls collide) against hulls alone, on random
configurations (``valid_batch``) and on a planner's work, straight motions of at most 0.3 rad per
joint from valid configurations (``motion_valid`` at 0.02 rad); the best of five alternating
rounds; and how many configurations the two disagree on (hull-colliding, mesh-free). Then where
the time goes on the random configurations (us per configuration): a hull pass split into forward
kinematics, placements and broad phase, and narrow phase; and the exact checker's stages in the
order it gives random configurations (witnesses, the mesh's largest triangles, on all; hulls of
the rest; meshes where both are unsure), with the share each settles.
The goal (issue 15) is an exact / hull ratio >= 0.8 on the static workspaces.
"""

from __future__ import annotations

import argparse
import os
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
        for _ in range(5):  # alternate, so that a busy moment of the machine hits both
            cfg = [max(cfg[0], rate(hulls.valid_batch, qs)), max(cfg[1], rate(exact.valid_batch, qs))]
            mot = [max(mot[0], rate(motion_rate(hulls), pairs)), max(mot[1], rate(motion_rate(exact), pairs))]
        only_hull = int((exact.valid_batch(qs) & ~hulls.valid_batch(qs)).sum())
        totals += [len(qs) / cfg[0], len(qs) / cfg[1], len(pairs) / mot[0], len(pairs) / mot[1]]
        print(f"{ws.name:>22} {cfg[0]:>11.0f} {cfg[1]:>12.0f} {cfg[1] / cfg[0]:>6.2f} {mot[0]:>11.0f} "
              f"{mot[1]:>12.0f} {mot[1] / mot[0]:>6.2f} {only_hull:>15}")
        profiles.append(profile(exact, qs))
    print(f"all static workspaces: exact throughput / hull throughput = {totals[0] / totals[1]:.2f} "
          f"(configurations), {totals[2] / totals[3]:.2f} (motions); load average {os.getloadavg()[0]:.2f} "
          f"on {os.cpu_count()} CPUs")
    p = np.mean(profiles, axis=0)
    print(f"\nwhere the time goes on random configurations (mean over the workspaces, 1 thread, us per configuration "
          f"of the batch):\n  one hull pass {p[0]:.2f} = forward kinematics {p[1]:.2f} + placements and broad phase "
          f"(AABB trees, no pair tested) {p[2] - p[1]:.2f} + narrow phase {p[0] - p[2]:.2f}\n"
          f"  exact: witnesses on all {p[3]:.2f}, settling {p[4]:.0%}; hulls of the rest {p[5]:.2f}, leaving "
          f"{p[6]:.1%} unsure; meshes of those {p[7]:.2f}\n  sum {p[3] + p[5] + p[7]:.2f} against {p[0]:.2f}: "
          f"ratio {p[0] / (p[3] + p[5] + p[7]):.2f}")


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
    no_pairs = checker.geom.clone()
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
