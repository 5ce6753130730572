"""One map-over-tasks API for independent work: serially, in local processes, or on a Ray cluster.

:func:`map_tasks` yields ``(index, fn(task))`` as each task finishes (in completion order, not
submission order). ``fn`` and the tasks must be picklable: ``fn`` a module-level function, since
processes are started with ``spawn`` (safe with OMPL's, Pinocchio's and torch's threads, and the
same on every platform). Leaving the loop early (an exception, Ctrl-C, ``break``) cancels what has
not started yet.
"""

from __future__ import annotations

import multiprocessing
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any, Callable, Iterator, Sequence

from hrcplan.errors import InputError

EXECUTORS = ("processes", "ray")


def map_tasks(fn: Callable[[Any], Any], tasks: Sequence[Any], workers: int = 1, executor: str = "processes",
              ray_address: str | None = None) -> Iterator[tuple[int, Any]]:
    """Run ``fn`` on every task; yield ``(index into tasks, result)`` as each finishes.

    ``executor``: "processes" runs ``workers`` local processes (``workers == 1``: in this process, no
    pool); "ray" submits the tasks to a Ray cluster at ``ray_address`` (None: the running Ray
    instance, or a local one with ``workers`` CPUs).
    """
    if executor not in EXECUTORS:
        raise InputError(f"unknown executor {executor!r}; known: {', '.join(EXECUTORS)}", key="--executor")
    if workers < 1:
        raise InputError(f"must be >= 1, got {workers}", key="--workers")
    if executor == "ray":
        return _ray(fn, tasks, workers, ray_address)
    if workers == 1 or len(tasks) <= 1:
        return ((i, fn(t)) for i, t in enumerate(tasks))
    return _processes(fn, tasks, workers)


def _processes(fn, tasks, workers) -> Iterator[tuple[int, Any]]:
    pool = ProcessPoolExecutor(min(workers, len(tasks)), mp_context=multiprocessing.get_context("spawn"))
    try:
        pending = {pool.submit(fn, t): i for i, t in enumerate(tasks)}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for fut in done:
                yield pending.pop(fut), fut.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _ray(fn, tasks, workers, address) -> Iterator[tuple[int, Any]]:
    try:
        import ray
    except ImportError:
        raise InputError("needs Ray: pip install 'hrcplan[ray]'", key="--executor ray") from None
    started = not ray.is_initialized()
    if started:
        try:
            if address is None:
                ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
            else:
                ray.init(address=address, log_to_driver=False)
        except ConnectionError as exc:
            raise InputError(f"cannot connect: {exc}".splitlines()[0], key="--ray-address") from None
    pending: dict = {}
    try:
        remote = ray.remote(num_cpus=1)(fn)
        pending = {remote.remote(t): i for i, t in enumerate(tasks)}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1)
            for ref in done:
                yield pending.pop(ref), ray.get(ref)
    finally:
        for ref in pending:  # left early: drop what has not run
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
