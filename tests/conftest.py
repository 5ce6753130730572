"""Shared fixtures: the shipped workspaces and a CLI runner that calls the real typer app."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from hrcplan.cli import app

ROOT = Path(__file__).resolve().parents[1]
WORKSPACES = ROOT / "workspaces"
DISASSEMBLY = WORKSPACES / "disassembly.yaml"
STATIC = sorted((WORKSPACES / "static").glob("*.yaml"))
FIXTURES = Path(__file__).resolve().parent / "fixtures"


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
