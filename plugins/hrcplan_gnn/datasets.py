"""Expert paths for the graph planner: random scenes, an OMPL oracle, shards that resume.

A *scene* is a workspace's obstacles and, in some scenes, a person's arm: at its current pose, or
now plus the shipped predictor's Monte Carlo samples. Workspaces are random primitives around the
UR5 (:func:`random_workspace`) or variations of the paper's disassembly layout with a person
(:func:`disassembly_workspace`). For each scene, random collision-free start/goal pairs are
planned by the oracle: RRT-Connect through the planner registry, then random shortcutting and
lazy contraction, ``oracle_runs`` times with different seeds, and the shortest in joint space is
kept, so the same query gets the same side of an obstacle rather than a random one (consistent
labels). Paths are validated by the core and resampled to steps of at most ``step_rad`` in any
joint: the one-step targets of the imitation loss (paper Eq. 7).

Work is split into one shard per workspace (``OUT.parts/shard_NAME.npz``, written atomically, seeded
by the workspace's name) and
run with :func:`hrcplan.parallel.map_tasks`; a rerun skips the shards already there, so an
interrupted run resumes. The shards are merged
into one ``.npz``: ``scenes`` (JSON), ``path_scene`` (P,), ``path_offsets`` (P + 1,) and
``waypoints`` (sum L, dof) rad.
"""

from __future__ import annotations

import json
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hrcplan.collision import CollisionChecker, HumanArm
from hrcplan.scenarios import random_pair
from hrcplan.io import atomic_save, progress_bar
from hrcplan.parallel import map_tasks
from hrcplan.paths import resample, shortcut
from hrcplan.planning import PlanningProblem, get_planner, joint_path_length, solve
from hrcplan.robot import load_robot
from hrcplan.workspace import HumanSpec, MotionSource, Obstacle, Pose, Workspace

ORACLE = "rrtconnect"
HELD_OUT = ("03_boxes", "07_pipes", "11_corner")  # static workspaces never trained on: the benchmark's
STEP_RAD = 0.3
WORKSTATION = Obstacle(name="workstation", type="box", size=[1.8, 1.6, 0.04], pose=Pose(xyz=(0.3, 0.0, -0.02)))


@dataclass(frozen=True)
class DatasetSettings:
    per_workspace: int = 20
    seed: int = 0
    human_fraction: float = 0.5  # share of problems with a person (current or predicted, half each)
    straight_fraction: float = 0.2  # share of pairs kept whose straight motion is already free
    oracle_time_s: float = 2.0
    oracle_runs: int = 3  # the shortest of this many shortcut oracle paths is the label
    shortcut_attempts: int = 60
    step_rad: float = STEP_RAD
    resolution_rad: float = 0.02


def random_workspace(rng: np.random.Generator, index: int) -> Workspace:
    """A workspace of 2-6 random primitives around the UR5 on the workstation (m, rad)."""
    obstacles = [WORKSTATION]
    for i in range(int(rng.integers(2, 7))):
        kind = str(rng.choice(["box", "box", "sphere", "cylinder", "capsule"]))
        radius = float(rng.uniform(0.3, 0.75))
        angle = float(rng.uniform(-np.pi, np.pi))
        xyz = (radius * np.cos(angle), radius * np.sin(angle), float(rng.uniform(0.05, 0.7)))
        rpy = tuple(float(v) for v in rng.uniform(-0.4, 0.4, 3) * (kind != "sphere"))
        size = {"box": list(rng.uniform(0.05, 0.35, 3)), "sphere": [rng.uniform(0.04, 0.12)],
                "cylinder": [rng.uniform(0.03, 0.08), rng.uniform(0.2, 0.8)],
                "capsule": [rng.uniform(0.03, 0.08), rng.uniform(0.2, 0.8)]}[kind]
        obstacles.append(Obstacle(name=f"{kind}_{i}", type=kind, size=[float(v) for v in size],
                                  pose=Pose(xyz=xyz, rpy=rpy)))
    zero = [0.0] * 6
    return Workspace(name=f"random_{index:05d}", obstacles=obstacles, task={"start": zero, "goal": zero})


# The paper's disassembly layout (workspaces/disassembly.yaml) in the robot's base frame: the file puts
# the base 0.2 m toward the person, here the scene moves 0.2 m instead (a graph is in the world frame).
_DISASSEMBLY_PARTS = {  # name: (size m, centre m)
    "table_a": ((0.30, 0.25, 0.06), (0.48, -0.05, 0.03)),
    "toolbox_b": ((0.25, 0.18, 0.14), (0.55, 0.35, 0.07)),
    "desktop_c": ((0.30, 0.20, 0.30), (0.42, -0.40, 0.15)),
}


def disassembly_workspace(rng: np.random.Generator, index: int) -> Workspace:
    """A variation of the paper's disassembly scene: the table, tool box and desktop moved by up to
    8 cm, resized by up to 25 % and turned by up to 0.3 rad, and a person across the workstation
    doing motion A or B (m, rad)."""
    obstacles = [Obstacle(name="workstation", type="box", size=[1.8, 1.6, 0.04], pose=Pose(xyz=(0.35, 0.0, -0.02)))]
    for name, (size, centre) in _DISASSEMBLY_PARTS.items():
        s = np.asarray(size) * rng.uniform(0.75, 1.25, 3)
        xy = np.asarray(centre[:2]) + rng.uniform(-0.08, 0.08, 2)
        obstacles.append(Obstacle(name=name, type="box", size=[float(v) for v in s],
                                  pose=Pose(xyz=(float(xy[0]), float(xy[1]), float(s[2] / 2)),
                                            rpy=(0.0, 0.0, float(rng.uniform(-0.3, 0.3))))))
    person = HumanSpec(shoulder=(float(rng.uniform(0.7, 0.8)), float(rng.uniform(-0.1, 0.1)),
                                 float(rng.uniform(0.4, 0.5))),
                       motion=MotionSource(synthetic=str(rng.choice(["A", "B"])), seed=int(rng.integers(1 << 30)),
                                           at_s=float(rng.uniform(2.0, 7.0))))
    zero = [0.0] * 6
    return Workspace(name=f"disassembly_{index:05d}", obstacles=obstacles, human=person,
                     task={"start": zero, "goal": zero})


def random_person(rng: np.random.Generator) -> HumanSpec:
    """A person across the workstation doing motion A or B, observed up to a random moment."""
    shoulder = (float(rng.uniform(0.85, 1.0)), float(rng.uniform(-0.25, 0.25)), float(rng.uniform(0.4, 0.5)))
    motion = MotionSource(synthetic=str(rng.choice(["A", "B"])), seed=int(rng.integers(1 << 30)),
                          at_s=float(rng.uniform(2.0, 7.0)))
    return HumanSpec(shoulder=shoulder, motion=motion)


def person_arm(person: HumanSpec, predicted: bool, seed: int) -> HumanArm:
    """The person's arm now, or now and predicted (K = 5) as :func:`hrcplan.scene.predicted_arm` gives it."""
    from hrcplan.scene import current_arm, predicted_arm

    ws = Workspace(human=person, task={"start": [0.0] * 6, "goal": [0.0] * 6})
    return predicted_arm(ws, seed=seed) if predicted else current_arm(ws)


def scene_record(ws: Workspace, arm: HumanArm | None) -> dict:
    """A scene as JSON: obstacles and the arm (joints (K, M, 3, 3), radii, margin, times)."""
    doc = {"workspace": ws.name, "obstacles": [o.model_dump(mode="json") for o in ws.obstacles], "arm": None}
    if arm is not None:
        doc["arm"] = {"joints": arm.joints.tolist(), "radii": list(arm.radii), "margin": arm.margin,
                      "times_s": arm.times_s.tolist()}
    return doc


def scene_from_record(doc: dict) -> tuple[list[Obstacle], HumanArm | None]:
    obstacles = [Obstacle(**o) for o in doc["obstacles"]]
    a = doc["arm"]
    arm = None if a is None else HumanArm(np.array(a["joints"]), tuple(a["radii"]), a["margin"], np.array(a["times_s"]))
    return obstacles, arm


def expert_paths(ws: Workspace, settings: DatasetSettings, seed: int | list[int]) -> tuple[list[dict], list[int], list[np.ndarray]]:
    """Plan ``settings.per_workspace`` expert paths in scenes of ``ws``: (scenes, scene of each path, paths)."""
    rng = np.random.default_rng(seed)
    robot = load_robot(ws.robot, ws.path)
    oracle = get_planner(ORACLE)
    base = CollisionChecker(robot, ws.obstacles)
    scenes, arms, path_scene, paths = [], {}, [], []
    for _ in range(5 * settings.per_workspace):
        if len(paths) == settings.per_workspace:
            break
        variant = "none"
        if rng.random() < settings.human_fraction:
            variant = "predicted" if rng.random() < 0.5 else "current"
        if variant not in arms:
            arm = None
            if variant != "none":
                person = ws.human or random_person(rng)
                arm = person_arm(person, variant == "predicted", int(rng.integers(1 << 30)))
            arms[variant] = (len(scenes), base.with_human(arm) if arm is not None else base)
            scenes.append(scene_record(ws, arm))
        scene_index, checker = arms[variant]
        pair = random_pair(checker, rng)
        if pair is None:
            continue
        if checker.motion_valid(*pair, settings.resolution_rad) and rng.random() >= settings.straight_fraction:
            continue  # mostly keep problems that need a detour: those teach the planner
        path = best_expert_path(oracle, checker, pair, settings, rng)
        if path is None:
            continue
        path_scene.append(scene_index)
        paths.append(resample(path, settings.step_rad))
    return scenes, path_scene, paths


def best_expert_path(oracle, checker: CollisionChecker, pair: tuple[np.ndarray, np.ndarray],
                     settings: DatasetSettings, rng: np.random.Generator) -> np.ndarray | None:
    """The shortest (joint space, rad) of ``settings.oracle_runs`` validated, shortcut oracle paths
    for ``pair``, (L, dof) rad; None if the oracle found none."""
    best, best_len = None, np.inf
    for _ in range(settings.oracle_runs):
        problem = PlanningProblem(checker, pair[0], pair[1], settings.oracle_time_s,
                                  int(rng.integers(1 << 30)), resolution_rad=settings.resolution_rad)
        outcome = solve(oracle, problem)
        if not outcome.success:
            continue
        path = shortcut(outcome.result.path, checker, settings.resolution_rad, rng, settings.shortcut_attempts)
        length = joint_path_length(path)
        if length < best_len:
            best, best_len = path, length
    return best


def _pack(scenes: list[dict], path_scene: list[int], paths: list[np.ndarray], meta: dict) -> dict:
    lengths = [len(p) for p in paths]
    return {"scenes": np.array(json.dumps(scenes)), "meta": np.array(json.dumps(meta)),
            "path_scene": np.asarray(path_scene, dtype=np.int64),
            "path_offsets": np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64),
            "waypoints": np.vstack(paths) if paths else np.zeros((0, 6))}


def _shard_job(args) -> tuple[int, int]:
    import torch

    torch.set_num_threads(1)  # the predictor is tiny: threads only contend with the other workers
    index, ws_json, settings, shard = args
    ws = Workspace.model_validate_json(ws_json)
    scenes, path_scene, paths = expert_paths(ws, settings, [settings.seed, zlib.crc32(ws.name.encode())])
    data = _pack(scenes, path_scene, paths, {"workspace": ws.name})
    atomic_save(shard, lambda tmp: np.savez_compressed(tmp, **data))
    return index, len(paths)


@dataclass
class ExpertData:
    """Loaded expert paths: scenes (JSON records), the scene of each path, the paths (L, dof) rad, and
    (several files loaded as one) the file each scene came from, ``scene_file`` (scenes,)."""

    scenes: list[dict]
    path_scene: np.ndarray
    paths: list[np.ndarray]
    meta: dict
    scene_file: np.ndarray | None = None


def load_expert_data(path: str | Path) -> ExpertData:
    from hrcplan.errors import InputError

    try:
        with np.load(path) as z:
            scenes = json.loads(str(z["scenes"]))
            offsets, wp = z["path_offsets"], z["waypoints"]
            paths = [wp[a:b] for a, b in zip(offsets[:-1], offsets[1:])]
            return ExpertData(scenes, z["path_scene"], paths, json.loads(str(z["meta"])))
    except FileNotFoundError:
        raise InputError("expert-path file not found", path) from None
    except (KeyError, ValueError, OSError) as exc:
        raise InputError(f"not an expert-path file: {exc}".splitlines()[0], path) from None


def load_expert_files(paths: list[Path]) -> ExpertData:
    """Several expert-path files (or shards) as one: scene indices renumbered, meta of the first."""
    parts = [load_expert_data(p) for p in paths]
    scenes, path_scene, paths_out, scene_file = [], [], [], []
    for k, d in enumerate(parts):
        path_scene += [int(s) + len(scenes) for s in d.path_scene]
        scenes += d.scenes
        paths_out += d.paths
        scene_file += [k] * len(d.scenes)
    return ExpertData(scenes, np.asarray(path_scene, dtype=np.int64), paths_out, parts[0].meta if parts else {},
                      np.asarray(scene_file, dtype=np.int64))


def run_shards(job, jobs: list, shards: list[Path], label: str, workers: int) -> ExpertData:
    """Run the ``jobs`` of the shards not yet written (``job(args)`` writes one shard and returns
    (index, paths written)) in ``workers`` processes, with a progress bar ``label`` over all
    ``shards``; then every shard loaded as one (:func:`load_expert_files`)."""
    with progress_bar(label, "{task.fields[paths]} paths") as progress:
        task = progress.add_task("", total=len(shards), completed=len(shards) - len(jobs), paths=0)
        total = 0
        for _, (_, count) in map_tasks(job, jobs, workers):
            total += count
            progress.update(task, advance=1, paths=total)
    return load_expert_files(shards)


def make_dataset(workspaces: list[Workspace], out: Path, settings: DatasetSettings, workers: int = 1,
                 meta: dict | None = None) -> dict:
    """Plan expert paths in every workspace (one shard each, in ``workers`` processes), resuming
    from the shards already written, and merge them into ``out``. Returns a summary."""
    parts = out.with_name(out.name + ".parts")
    parts.mkdir(parents=True, exist_ok=True)
    names = [ws.name for ws in workspaces]
    if len(set(names)) != len(names):
        from hrcplan.errors import InputError

        raise InputError("workspace names must be unique (they name the shards)", key="--workspaces")
    shards = [parts / f"shard_{name}.npz" for name in names]
    jobs = [(i, ws.model_dump_json(), settings, shards[i]) for i, ws in enumerate(workspaces) if not shards[i].exists()]
    done_before = len(workspaces) - len(jobs)
    merged = run_shards(_shard_job, jobs, shards, "expert paths", workers)
    scenes, paths = merged.scenes, merged.paths
    data = _pack(scenes, merged.path_scene, paths, {**(meta or {}), "settings": settings.__dict__})
    atomic_save(out, lambda tmp: np.savez_compressed(tmp, **data))
    return {"schema": "hrcplan.dataset.paths/1", "out": str(out), "workspaces": len(workspaces),
            "resumed_shards": done_before, "scenes": len(scenes), "paths": len(paths),
            "waypoints": int(sum(len(p) for p in paths))}
