"""hrcplan.parallel.map_tasks: the same results serially, in spawned processes and on a local Ray instance."""

from __future__ import annotations

import posixpath
import time
from pathlib import Path

import pytest
from conftest import STATIC

from hrcplan.errors import InputError
from hrcplan.experiments.compare import CompareSettings, load_workspaces, make_tasks, run_task
from hrcplan.parallel import map_tasks


def square(x: int) -> int:
    return x * x


def nap(seconds: float) -> float:
    time.sleep(seconds)
    return seconds


def fail_on_two(x: int) -> int:
    if x == 2:
        raise ValueError("two")
    return x


@pytest.mark.parametrize("workers", [1, 2])
def test_every_task_once_with_its_index(workers):
    got = dict(map_tasks(square, list(range(7)), workers))
    assert got == {i: i * i for i in range(7)}


def test_results_come_as_they_complete():
    order = [i for i, _ in map_tasks(nap, [3.0, 0.0, 0.0], workers=2)]
    assert order[-1] == 0  # the slow first task finishes last


def test_a_failing_task_raises_in_the_caller():
    with pytest.raises(ValueError, match="two"):
        list(map_tasks(fail_on_two, [0, 1, 2, 3], workers=2))


def touch_and_nap(args: tuple[str, float]) -> None:
    path, seconds = args
    Path(path).touch()
    time.sleep(seconds)


def test_leaving_early_cancels_the_rest(tmp_path):
    results = map_tasks(touch_and_nap, [(str(tmp_path / f"{i}"), 0.5) for i in range(12)], workers=2)
    next(results)
    results.close()
    assert len(list(tmp_path.iterdir())) < 12  # the tasks not started when the loop was left never ran


@pytest.mark.parametrize("kwargs, key", [({"executor": "threads"}, "--executor"), ({"workers": 0}, "--workers")])
def test_bad_settings_are_input_errors(kwargs, key):
    with pytest.raises(InputError, match=key):
        map_tasks(square, [1], **kwargs)


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray", reason="Ray is optional: pip install 'hrcplan[ray]'")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_ray_gives_the_same_results(local_ray):
    names = ["/a/b.yaml", "/c/d.yaml", "e.yaml"]  # a library function: Ray's workers do not import the tests
    assert dict(map_tasks(posixpath.basename, names, executor="ray")) == dict(enumerate(map(posixpath.basename, names)))
    assert local_ray.is_initialized()  # a running instance is used and left running


def test_compare_tasks_on_ray_give_what_they_give_serially(local_ray):
    # a generous limit: on a loaded machine a run that hits the deadline differs from run to run
    settings = CompareSettings(("rrtconnect", "rrt"), 2, seed=1, time_limit_s=10.0, reference="rrtconnect")
    tasks = make_tasks(load_workspaces(STATIC[:1]), settings, {})
    serial = dict(map_tasks(run_task, tasks))
    on_ray = dict(map_tasks(run_task, tasks, executor="ray"))
    strip = lambda rows: [(r["key"], r["success"], r["ee_path_length_m"]) for r in rows]  # noqa: E731
    assert {i: strip(r) for i, r in on_ray.items()} == {i: strip(r) for i, r in serial.items()}
