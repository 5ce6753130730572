"""DAgger-style rounds for the graph planner: the planner's own hard states, labelled by the oracle.

Expert paths teach the network the states on the expert's way; at run time the planner visits its
own states, and where it gets stuck the network has never seen an answer. A round:

1. in training scenes of an expert-path file (never its validation workspaces, which are split off
   by name as :func:`hrcplan_gnn.training.split_by_workspace` does; the benchmark's held-out
   workspaces are refused by ``dataset paths`` and so are in no such file), random start/goal pairs
   whose straight line is blocked are planned by the graph planner's neural phase with the weights
   of this round (:func:`hrcplan_gnn.planner.neural_bidirectional`, the candidates and retry of
   planning);
2. every state where a branch could not take a network step (it took a random one, or none) is
   recorded with its target, the other branch's tip; with ``circling``, also every state from which
   the network's step landed within ``CIRCLE_RAD`` of an earlier node of its own branch (the tips
   circling in a local minimum: valid steps that go nowhere, so no random step is ever taken there);
3. up to ``per_query`` of them per query are labelled by the oracle as expert paths are
   (:func:`hrcplan_gnn.datasets.best_expert_path`: the shortest of several shortcut RRT-Connect
   paths from the state to its target), resampled to the network's step.

The result is an expert-path file like ``dataset paths`` writes (the scene records copied), so
``train planner --data expert.npz --data dagger.npz`` aggregates. The work is split into shards of
``SCENES_PER_SHARD`` scenes (``OUT.parts/dagger_NNNN.npz``, atomic), run with
:func:`hrcplan.parallel.map_tasks`; a rerun skips the shards already written, and since the scenes
are drawn as a prefix of one seeded permutation, a rerun with more ``scenes`` extends the round.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hrcplan.io import atomic_save

SCENES_PER_SHARD = 10
CIRCLE_RAD = 0.15  # a step landing this close (largest joint difference) to an earlier node of its branch circles


@dataclass(frozen=True)
class DaggerSettings:
    queries: int = 2  # blocked start/goal pairs per scene
    per_query: int = 3  # stuck states labelled per query
    planner_time_s: float = 2.0  # the neural phase's time limit per query
    seed: int = 0
    circling: bool = False  # also record the states whose network step circles (see the module)


def stuck_states(net, robot, checker, record: dict, start: np.ndarray, goal: np.ndarray, time_s: float,
                 seed: int, resolution_rad: float, circling: bool = False) -> list[tuple[np.ndarray, np.ndarray]]:
    """The (state, target) pairs (dof,) rad where the graph planner's neural phase, planning
    ``start`` -> ``goal`` in the scene ``record`` with ``net`` (motions checked at ``resolution_rad``),
    could not take a network step, or (``circling``) took one that circles (:func:`circles`)."""
    from hrcplan.planning import PlanningProblem
    from hrcplan_gnn.datasets import scene_from_record
    from hrcplan_gnn.deadline import Deadline, TimedValidity
    from hrcplan_gnn.graph import graph_arm, scene_graph
    from hrcplan_gnn.planner import GraphPlanner, _Proposals, neural_bidirectional

    defaults = GraphPlanner()
    obstacles, arm = scene_from_record(record)
    problem = PlanningProblem(checker, start, goal, time_s, seed, resolution_rad=resolution_rad)
    deadline = Deadline(time_s)
    proposals = _Proposals(net, scene_graph(robot.dof, obstacles, graph_arm(arm)), robot, "network",
                           defaults.perturbations, np.random.default_rng(seed))
    found = []

    def observe(tips, targets, taken, branches):
        found.extend((tips[b].copy(), targets[b].copy()) for b, t in enumerate(taken)
                     if t != "proposer" or (circling and circles(branches[b])))

    stats = {"rejected_states": 0, "rejected_motions": 0, "proposer_steps": 0, "random_steps": 0}
    neural_bidirectional(proposals, TimedValidity(problem.validity, deadline), start, goal, problem.resolution_rad,
                         defaults.max_iters, deadline, stats, defaults.budget, observe,
                         **defaults.phase_options)
    return found


def circles(branch: list[np.ndarray]) -> bool:
    """Whether the branch's newest node lies within ``CIRCLE_RAD`` (largest joint difference) of one of
    its nodes before the one it grew from."""
    return len(branch) > 2 and bool((np.abs(np.asarray(branch[:-2]) - branch[-1]).max(1) < CIRCLE_RAD).any())


def _shard_job(args) -> tuple[int, int]:
    import torch

    torch.set_num_threads(1)
    from hrcplan.collision import CollisionChecker
    from hrcplan.paths import resample
    from hrcplan.planning import get_planner
    from hrcplan.robot import load_robot
    from hrcplan.scenarios import random_pair
    from hrcplan_gnn.datasets import ORACLE, _pack, best_expert_path, scene_from_record
    from hrcplan_gnn.numpy_net import load as load_net

    index, records, weights, settings, expert_settings, shard = args
    net, _ = load_net(weights)
    robot = load_robot()
    oracle = get_planner(ORACLE)
    scenes, path_scene, paths = [], [], []
    for record in records:
        rng = np.random.default_rng([settings.seed, zlib.crc32(record["workspace"].encode()), index, len(scenes)])
        obstacles, arm = scene_from_record(record)
        checker = CollisionChecker(robot, obstacles, arm, threads=1)
        scenes.append(record)
        for _ in range(settings.queries):
            pair = next((p for p in (random_pair(checker, rng) for _ in range(5))
                         if p is not None and not checker.motion_valid(*p, expert_settings.resolution_rad)), None)
            if pair is None:
                continue
            found = stuck_states(net, robot, checker, record, *pair, settings.planner_time_s,
                                 int(rng.integers(1 << 30)), expert_settings.resolution_rad, settings.circling)
            for k in rng.permutation(len(found))[:settings.per_query]:
                q, target = found[k]
                path = best_expert_path(oracle, checker, (q, target), expert_settings, rng)
                if path is not None:
                    path_scene.append(len(scenes) - 1)
                    paths.append(resample(path, expert_settings.step_rad))
    data = _pack(scenes, path_scene, paths, {"dagger_shard": index})
    atomic_save(shard, lambda tmp: np.savez_compressed(tmp, **data))
    return index, len(paths)


def dagger_round(data: list[Path], weights: Path, out: Path, scenes: int, settings: DaggerSettings,
                 workers: int = 1, command: str | None = None) -> dict:
    """One DAgger round (see the module): ``scenes`` training scenes drawn (seeded) from the
    expert-path files ``data``, planned with the weights ``weights`` (folder or model.pt), labelled
    by the oracle into ``out``; returns the ``hrcplan.dataset.dagger/1`` summary."""
    from hrcplan.errors import InputError
    from hrcplan.learning import file_record
    from hrcplan_gnn.datasets import DatasetSettings, _pack, load_expert_files, run_shards
    from hrcplan_gnn.numpy_net import load as load_net
    from hrcplan_gnn.training import split_by_workspace

    _, meta = load_net(weights)
    imitation = meta.get("settings", {})
    expert = load_expert_files(data)
    train_ids, _ = split_by_workspace(expert, imitation.get("val_fraction", 0.1), imitation.get("seed", 0))
    if not len(train_ids):
        raise InputError("the expert-path files hold no training scenes", key="--data")
    expert_settings = DatasetSettings(**{k: v for k, v in expert.meta.get("settings", {}).items()
                                         if k in DatasetSettings.__dataclass_fields__})
    chosen = np.random.default_rng(settings.seed).permutation(train_ids)[:scenes]  # N scenes: a prefix of N + 1's
    records = [expert.scenes[int(k)] for k in chosen]
    parts = out.with_name(out.name + ".parts")
    parts.mkdir(parents=True, exist_ok=True)
    weights_file = Path(weights) / "model.pt" if Path(weights).is_dir() else Path(weights)
    chunks = [records[i:i + SCENES_PER_SHARD] for i in range(0, len(records), SCENES_PER_SHARD)]
    shards = [parts / f"dagger_{i:04d}.npz" for i in range(len(chunks))]
    jobs = [(i, chunks[i], str(weights_file), settings, expert_settings, shards[i])
            for i in range(len(chunks)) if not shards[i].exists()]
    merged = run_shards(_shard_job, jobs, shards, "dagger", workers)
    doc_meta = {"command": command, "dagger": settings.__dict__, "weights": file_record(weights_file),
                "settings": expert_settings.__dict__, "workspaces": sorted({r["workspace"] for r in records})}
    packed = _pack(merged.scenes, merged.path_scene, merged.paths, doc_meta)
    atomic_save(out, lambda tmp: np.savez_compressed(tmp, **packed))
    return {"schema": "hrcplan.dataset.dagger/1", "out": str(out), "scenes": len(merged.scenes),
            "resumed_shards": len(chunks) - len(jobs), "paths": len(merged.paths),
            "waypoints": int(sum(len(p) for p in merged.paths))}
