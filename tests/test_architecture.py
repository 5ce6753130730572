"""The seams of the architecture hold: the core names no plugin, no plugin reaches into the core's
experiments, and one module makes process pools."""

from __future__ import annotations

import re

from conftest import ROOT

CORE = sorted((ROOT / "hrcplan").rglob("*.py"))
PLUGINS = sorted((ROOT / "plugins").rglob("*.py"))
POOLS = re.compile(r"ProcessPoolExecutor|multiprocessing\.(?:get_context|Pool)|\bPool\(|os\.fork\(")


def test_the_sources_are_found():
    assert len(CORE) > 20 and len(PLUGINS) > 5


def test_no_core_module_names_a_plugin():
    naming = [str(p.relative_to(ROOT)) for p in CORE if re.search(r"hrcplan_(gnn|ompl)", p.read_text())]
    assert naming == []


def test_no_plugin_imports_the_core_experiments():
    reaching = [str(p.relative_to(ROOT)) for p in PLUGINS
                if re.search(r"hrcplan\.experiments|from hrcplan import experiments", p.read_text())]
    assert reaching == []


def test_exactly_one_module_creates_process_pools():
    makers = [str(p.relative_to(ROOT)) for p in CORE + PLUGINS + sorted((ROOT / "benchmarks").glob("*.py"))
              if POOLS.search(p.read_text())]
    assert makers == ["hrcplan/parallel.py"]
