"""Where trials run: in this process, on a local process pool, or on a Dask distributed cluster.

An executor maps a picklable function over jobs and yields the results as they finish, in any order; the
caller puts them back in order (every job carries its index), so the results of a run do not depend on the
executor, the number of workers or the order in which trials finish.

Dask is an optional extra (``pip install -e '.[cluster]'``); it is imported only when a cluster is asked for.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
from collections.abc import Callable, Iterable, Iterator
from typing import Any, Protocol

from hrt.errors import UserInputError


class Executor(Protocol):
    def map_unordered(self, fn: Callable[[Any], Any], jobs: Iterable[Any], count: int) -> Iterator[Any]:
        """``fn(job)`` for every job (``count`` of them), yielded as each finishes."""
        ...


def default_workers() -> int:
    return max(1, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1))


class LocalPool:
    """A pool of worker processes on this machine; one worker runs inline.

    Workers are started by a fork server where the platform has one: forking the caller itself is unsafe once it
    runs threads of its own (a Zenoh session's runtime, say, as in a live mission's process or the tests), since
    a lock another thread held at the fork stays held in the child forever."""

    def __init__(self, workers: int | None = None) -> None:
        self.workers = default_workers() if workers is None else max(1, workers)

    def map_unordered(self, fn: Callable[[Any], Any], jobs: Iterable[Any], count: int) -> Iterator[Any]:
        if self.workers == 1 or count <= 1:
            for job in jobs:
                yield fn(job)
            return
        methods = multiprocessing.get_all_start_methods()
        if "forkserver" in methods:
            context = multiprocessing.get_context("forkserver")
            # The fork server imports the job's module once, and every worker is forked from it with hrt,
            # numpy and py_trees already imported (each worker importing them itself cost 0.4 s of a core per
            # worker per run). Only the first pool of a process starts the server: later pools reuse it.
            context.set_forkserver_preload([fn.__module__])
        else:
            context = multiprocessing.get_context("spawn")
        with _safe_path(), context.Pool(min(self.workers, count)) as pool:
            yield from pool.imap_unordered(fn, jobs)


@contextlib.contextmanager
def _safe_path() -> Iterator[None]:
    """The workers' interpreters (the fork server, spawned workers: ``python -c ...``) started without the current
    folder at the head of their import path (``PYTHONSAFEPATH``): run from a folder that holds a folder named
    ``hrt`` (the parent of a clone), they imported that empty folder as hrt, every worker died at its first job,
    and the pool started new ones without end."""
    before = os.environ.get("PYTHONSAFEPATH")
    os.environ["PYTHONSAFEPATH"] = "1"
    try:
        yield
    finally:
        if before is None:
            del os.environ["PYTHONSAFEPATH"]
        else:
            os.environ["PYTHONSAFEPATH"] = before


class DaskCluster:
    """A Dask distributed cluster, by scheduler address (``tcp://host:8786``) or an open ``distributed.Client``.

    Jobs are submitted a few per worker thread at a time, so a long run does not hold every job in the scheduler.
    The workers must have hrt installed (the same version: they unpickle its scenarios).
    """

    def __init__(self, address_or_client: Any) -> None:
        try:
            import distributed
        except ImportError:
            raise UserInputError("--cluster needs Dask: pip install 'hrt[cluster]'") from None
        self._distributed = distributed
        if isinstance(address_or_client, distributed.Client):
            self.client, self._owned = address_or_client, False
        else:
            try:
                self.client = distributed.Client(address_or_client, timeout="10s")
            except (OSError, TimeoutError, ValueError) as exc:
                raise UserInputError(f"--cluster {address_or_client!r}: cannot reach the scheduler ({exc})") from None
            self._owned = True

    def map_unordered(self, fn: Callable[[Any], Any], jobs: Iterable[Any], count: int) -> Iterator[Any]:
        threads = max(1, sum(self.client.nthreads().values()))
        pending = iter(jobs)
        in_flight = self._distributed.as_completed()
        for job in _take(pending, 2 * threads):
            in_flight.add(self.client.submit(fn, job, pure=False))
        for future in in_flight:
            yield future.result()
            for job in _take(pending, 1):
                in_flight.add(self.client.submit(fn, job, pure=False))

    def close(self) -> None:
        if self._owned:
            self.client.close()


def _take(iterator: Iterator[Any], n: int) -> list[Any]:
    taken = []
    for _ in range(n):
        try:
            taken.append(next(iterator))
        except StopIteration:
            break
    return taken


def executor_for(workers: int | None = None, cluster: str | None = None) -> LocalPool | DaskCluster:
    """The executor the command line asks for: a Dask cluster when an address is given, else a local pool."""
    return DaskCluster(cluster) if cluster else LocalPool(workers)
