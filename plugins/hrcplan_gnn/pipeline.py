"""The graph planner's workflows, each one library call for its command.

* :func:`workspace_graph` — the workspace graph of a workspace file (``build-graph``).
* :func:`expert_workspaces` / :func:`expert_dataset` — the workspaces to plan expert paths in, and
  the expert-path dataset planned in them (``dataset paths``).
* :func:`train_planner` — train the GCN by imitation of expert paths and save it with its training
  record: command, seed, data files with their hashes, settings, metrics (``train planner``).
* :func:`rank_planner` — train its score head on the outcomes of its hypotheses
  (``train planner-ranking``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hrcplan.errors import InputError
from hrcplan.io import atomic_save
from hrcplan.workspace import Workspace


def workspace_graph(path: Path, config: np.ndarray | None = None, with_prediction: bool = False, samples: int = 5,
                    seed: int = 0, npz: Path | None = None) -> dict:
    """The ``hrcplan.graph/1`` document of the workspace graph at ``path``: the robot at ``config``
    (dof,) rad (default: the task's start, inside the joint limits) heading for the task's goal,
    among the obstacles, with the person's arm now (and, ``with_prediction``, the shipped predictor's
    ``samples`` Monte Carlo samples, dropout seed ``seed``). ``npz``: also write H (N, 6) and A (N, N)."""
    from hrcplan import workspace as wsmod
    from hrcplan.scene import current_arm, load_scene, predicted_arm
    from hrcplan_gnn.graph import build_graph, graph_arm

    ws = wsmod.load(path)
    arm = predicted_arm(ws, samples, seed) if with_prediction else current_arm(ws)
    scene = load_scene(ws, human=arm, check_task=False)
    g = build_graph(scene.robot, scene.configuration(config), scene.goal, ws.obstacles, graph_arm(arm))
    if npz is not None:
        atomic_save(npz, lambda tmp: np.savez(tmp, H=g.h, A=g.a, kinds=np.array(g.kinds)))
    return g.to_json()


def expert_workspaces(files: list[Path] | None = None, random: int = 0, disassembly: int = 0,
                      seed: int = 0) -> list[Workspace]:
    """The workspace files, then ``random`` random workspaces and ``disassembly`` variations of the
    disassembly layout (with a person), the two families interleaved so that a run stopped early
    has planned both alike. Each family draws from its own generator seeded by ``seed``."""
    from hrcplan import workspace as wsmod
    from hrcplan_gnn.datasets import disassembly_workspace, random_workspace

    from hrcplan_gnn.datasets import HELD_OUT

    wss = []
    for p in files or []:
        ws = wsmod.load(p)
        if any(h in Path(p).stem or h in ws.name for h in HELD_OUT):
            raise InputError(f"workspace {ws.name!r} is held out from training (the graph planner's benchmark "
                             f"measures on {', '.join(HELD_OUT)})", p, "--workspaces")
        wss.append(ws)
    rng_random, rng_disassembly = np.random.default_rng([seed, 0]), np.random.default_rng([seed, 1])
    randoms = [random_workspace(rng_random, i) for i in range(random)]
    layouts = [disassembly_workspace(rng_disassembly, i) for i in range(disassembly)]
    wss += [ws for i in range(max(random, disassembly)) for ws in (randoms[i:i + 1] + layouts[i:i + 1])]
    if not wss:
        raise InputError("give --workspaces files or --random N", key="--workspaces")
    return wss


def expert_dataset(workspaces: list[Workspace], out: Path, settings, workers: int = 1,
                   command: str | None = None) -> dict:
    """Plan the expert paths of ``workspaces`` into ``out`` (see
    :func:`hrcplan_gnn.datasets.make_dataset`; ``settings`` a ``DatasetSettings``), recording the
    workspaces' names and the ``command`` that made the file; return the ``hrcplan.dataset.paths/1``
    summary."""
    from hrcplan_gnn.datasets import make_dataset

    return make_dataset(workspaces, out, settings, workers,
                        meta={"workspaces": [w.name for w in workspaces], "command": command})


def data_record(path: Path) -> dict:
    """What a model card says of one expert-path file: name, size, hash and the command that made it."""
    from hrcplan.learning import file_record
    from hrcplan_gnn.datasets import load_expert_data

    d = load_expert_data(path)
    record = file_record(path)
    return {"file": record["file"], "paths": len(d.paths), "scenes": len(d.scenes), "sha256": record["sha256"],
            "command": d.meta.get("command")}


def train_planner(data: list[Path], out: Path, settings, command: str, init: str | None = None,
                  threads: int = 2) -> dict:
    """Train the graph planner on the expert-path files ``data`` (or fine-tune ``init``: ``"shipped"``
    or a checkpoint folder) with ``settings`` (a ``TrainSettings``) on ``threads`` torch CPU threads;
    save it to ``out`` with its training record (``command``, seed, data files and hashes, settings,
    metrics) and model card; return the ``hrcplan.train.planner/1`` document."""
    from dataclasses import replace

    from hrcplan.robot import load_robot
    from hrcplan_gnn import training
    from hrcplan_gnn.datasets import STEP_RAD, load_expert_files
    from hrcplan_gnn.planner import shipped_dir

    settings = replace(settings, threads=threads)  # the fit loop sets torch's threads
    expert = load_expert_files(data)
    step = float(expert.meta.get("settings", {}).get("step_rad", STEP_RAD))
    net, init_record = None, None
    if init is not None:
        from hrcplan.learning import file_record

        folder = shipped_dir() if init == "shipped" else Path(init)
        net, init_meta = training.load(folder)
        init_record = {"init": init, **file_record(folder / training.CHECKPOINT if folder.is_dir() else folder),
                       "made by": init_meta.get("command")}
    if settings.hypotheses is None:  # recorded as trained: the init network's number, else the default
        settings = replace(settings, hypotheses=net.config.hypotheses if net is not None else training.DEFAULT_HYPOTHESES)
    resolution = float(expert.meta.get("settings", {}).get("resolution_rad", 0.02))
    result = training.train(expert, load_robot(), settings, step, init=net, resolution_rad=resolution)
    meta = {"command": command, "seed": settings.seed, "init": init_record,
            "data": [data_record(d) for d in data], "settings": settings.__dict__, "metrics": result.metrics}
    path = training.save(result.net, out, meta)
    return {"schema": "hrcplan.train.planner/1", "out": str(path), **result.metrics, "history": result.history}


def rank_planner(data: list[Path], out: Path, init: str, settings, command: str, samples: int = 60000,
                 val_samples: int = 20000) -> dict:
    """Train the score head of the network ``init`` (``"shipped"`` or a checkpoint folder) on outcome
    labels (:mod:`hrcplan_gnn.ranking`) of up to ``samples`` training and ``val_samples`` validation
    states drawn from the expert-path files ``data``, split by workspace as the network's imitation
    training split them; save the network to ``out`` with both training records and the model card;
    return the ``hrcplan.train.planner_ranking/1`` document."""
    import torch
    from hrcplan.io import progress_bar
    from hrcplan.robot import load_robot
    from hrcplan_gnn import ranking, training
    from hrcplan_gnn.datasets import load_expert_files
    from hrcplan_gnn.planner import shipped_dir

    net, meta = training.load(shipped_dir() if init == "shipped" else init)
    if "metrics" not in meta or "settings" not in meta:
        raise InputError("the network to rank has no imitation-training record (train it with `hrcplan train "
                         "planner` first)", key="--init")
    expert = load_expert_files(data)
    resolution = float(expert.meta.get("settings", {}).get("resolution_rad", 0.02))
    imitation = meta["settings"]
    train_ids, val_ids = training.split_by_workspace(expert, imitation.get("val_fraction", 0.1),
                                                     imitation.get("seed", 0))
    robot = load_robot()
    rng = np.random.default_rng(settings.seed)

    def drawn(ids, count: int, seed: int):
        s = training.build_samples(expert, robot, ids, imitation.get("later_goals", 1), seed)
        pick = np.sort(rng.permutation(len(s))[:count])
        return s.subset(pick)

    tr, va = drawn(train_ids, samples, settings.seed), drawn(val_ids, val_samples, settings.seed + 1)
    if len(tr) == 0:
        raise InputError("the expert-path files hold no training samples", key="--data")
    checkers = ranking.scene_checkers(robot, expert.scenes, np.concatenate([tr.scene, va.scene]))
    torch.set_num_threads(settings.threads)  # the labels' network calls; the fit sets it again
    with progress_bar("outcome labels") as progress:
        task = progress.add_task("", total=len(tr) + len(va))
        step = lambda n: progress.update(task, advance=n)  # noqa: E731
        labels_tr = ranking.label_outcomes(net, tr, checkers, resolution, step)
        labels_va = ranking.label_outcomes(net, va, checkers, resolution, step)
    result = ranking.train_ranking(net, labels_tr, labels_va, settings)
    metrics = {"train_states": len(tr), "val_states": len(va), "train_scenes": len(train_ids),
               "val_scenes": len(val_ids), "resolution_rad": resolution, "epochs_run": len(result["history"]),
               "best_epoch": result["best_epoch"], "train_time_s": result["seconds"],
               "before": result["before"], "after": result["after"]}
    record = {"command": command, "seed": settings.seed, "init": str(init), "settings": settings.__dict__,
              "data": [data_record(d) for d in data], "metrics": metrics}
    path = training.save(net, out, {**meta, "ranking": record})
    return {"schema": "hrcplan.train.planner-ranking/1", "out": str(path), **metrics, "history": result["history"]}
