"""Collision-check throughput: the single-call loop vs the batched call, side by side in one run.

    python benchmarks/collision.py [--n 20000] [--workspace workspaces/disassembly.yaml]

Prints configurations per second for: Pinocchio's narrow phase called per configuration from
Python (stop at first contact), the batched tree broad phase on 1 thread and on every thread,
and the arm as K x M predicted capsules (merged per step, the default, and each sample apart);
then the ratios.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from hrcplan import workspace
from hrcplan.collision import CollisionChecker, HumanArm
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


if __name__ == "__main__":
    main()
