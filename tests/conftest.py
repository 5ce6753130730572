"""Shared fixtures: the shipped workspaces and a CLI runner that calls the real typer app."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from hrcplan.cli import app

ROOT = Path(__file__).resolve().parents[1]
WORKSPACES = ROOT / "workspaces"
DISASSEMBLY = WORKSPACES / "disassembly.yaml"
STATIC = sorted((WORKSPACES / "static").glob("*.yaml"))
FIXTURES = Path(__file__).resolve().parent / "fixtures"


def swinging_arms(n: int, seed: int, rest_first: bool = False) -> list[np.ndarray]:
    """Tiny, learnable arm motions for training tests: the wrist circling a spot (0.3-0.5 Hz, 8-15 cm),
    8 s per trajectory at 25 Hz; with ``rest_first`` it rests for 1-4 s before it starts circling."""
    from hrcplan.human import motions

    rng = np.random.default_rng(seed)
    t = np.arange(200) * motions.DT_S
    out = []
    for _ in range(n):
        centre = np.array([0.35, -0.1, -0.3]) + rng.normal(0, 0.03, 3)
        f, r, phase = rng.uniform(0.3, 0.5), rng.uniform(0.08, 0.15), rng.uniform(0, 2 * np.pi)
        tt = np.maximum(t - rng.uniform(1.0, 4.0), 0.0) if rest_first else t
        wrist = centre + r * np.stack([np.cos(2 * np.pi * f * tt + phase), np.sin(2 * np.pi * f * tt + phase),
                                       np.zeros_like(t)], -1)
        shoulder = np.zeros((len(t), 3)) + [0.0, 0.0, 1.4]
        out.append(motions.arm_ik(shoulder, shoulder + wrist, 0.3, 0.27))
    return out


def tiny_expert_paths(directory: Path, seed: int):
    """Tiny graph-planner training data made here: expert paths of 3 random workspaces (3 each, no
    person) in ``directory``/paths.npz. Returns (file, data, robot, samples, the scenes' checkers)."""
    from hrcplan.robot import load_robot
    from hrcplan_gnn import ranking, training
    from hrcplan_gnn.datasets import DatasetSettings, load_expert_data, make_dataset, random_workspace

    out = directory / "paths.npz"
    rng = np.random.default_rng(seed)
    make_dataset([random_workspace(rng, i) for i in range(3)], out,
                 DatasetSettings(per_workspace=3, human_fraction=0.0, oracle_time_s=1.0, shortcut_attempts=20))
    data, robot = load_expert_data(out), load_robot()
    samples = training.build_samples(data, robot)
    return out, data, robot, samples, ranking.scene_checkers(robot, data.scenes, samples.scene)


class Run:
    def __init__(self, result):
        self.result = result
        self.code = result.exit_code
        self.stdout = result.stdout
        self.stderr = result.stderr

    def json(self):
        return json.loads(self.stdout)


@pytest.fixture
def cli():
    """``cli("check", "ws.yaml")`` runs the hrcplan app and returns exit code, stdout and stderr apart."""
    runner = CliRunner()

    def run(*args: str) -> Run:
        return Run(runner.invoke(app, [str(a) for a in args]))

    return run


def pytest_addoption(parser):
    parser.addoption("--regen-golden", action="store_true",
                     help="rewrite tests/golden/*.json from the current code (see tests/test_golden.py)")
