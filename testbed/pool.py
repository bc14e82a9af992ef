"""Running independent jobs: one pool helper, :func:`run_pool`, behind one executor interface.

The runner (episodes) and clip generation (clips) hand their jobs to :func:`run_pool`. Jobs are independent and
fully seeded, so the results do not depend on the executor or the number of workers; only the order in which
``on_done`` hears them does (completion order). An :class:`Executor` decides where the jobs run:

* :class:`InlineExecutor` — in this process, one after another (``workers == 1``, or a single job);
* :class:`ProcessExecutor` — a pool of spawned processes on this machine;
* a cluster executor (the scale-out issue's Ray one) implements the same :meth:`Executor.run` and is passed as
  ``executor=``.

``fn`` and every job must be picklable for any executor but the inline one.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context
from typing import TypeVar

from envs.errors import InputError

J = TypeVar("J")
R = TypeVar("R")


def check_workers(workers: int, source: str = "--workers") -> int:
    """``workers`` if it is >= 1, else :class:`InputError` addressed to ``source``."""
    if workers < 1:
        raise InputError(f"must be >= 1 (got {workers})", file=source)
    return workers


class Executor(ABC):
    """Runs ``fn`` over jobs and hands each result to ``on_done`` in the calling process."""

    @abstractmethod
    def run(self, fn: Callable[[J], R], jobs: Sequence[J], on_done: Callable[[R], None]) -> None:
        """Run every job; ``on_done(result)`` once per job, in completion order. An exception in a job or in
        ``on_done`` stops the jobs not yet started and propagates."""


class InlineExecutor(Executor):
    """Runs the jobs in this process, in order."""

    def run(self, fn: Callable[[J], R], jobs: Sequence[J], on_done: Callable[[R], None]) -> None:
        for job in jobs:
            on_done(fn(job))


class ProcessExecutor(Executor):
    """Runs the jobs in a pool of ``workers`` spawned processes (spawn: no forked torch or SDL state).

    :param workers: processes at most (never more than there are jobs)
    """

    def __init__(self, workers: int) -> None:
        self.workers = check_workers(workers)

    def run(self, fn: Callable[[J], R], jobs: Sequence[J], on_done: Callable[[R], None]) -> None:
        if not jobs:
            return
        with ProcessPoolExecutor(max_workers=min(self.workers, len(jobs)), mp_context=get_context("spawn")) as pool:
            pending = {pool.submit(fn, job) for job in jobs}
            try:
                while pending:
                    finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                    for future in finished:
                        on_done(future.result())
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                raise


def local_executor(workers: int, jobs: int) -> Executor:
    """Inline for one worker or at most one job, else a process pool of ``workers``."""
    return InlineExecutor() if check_workers(workers) == 1 or jobs <= 1 else ProcessExecutor(workers)


def run_pool(fn: Callable[[J], R], jobs: Sequence[J], workers: int, on_done: Callable[[R], None], *,
             executor: Executor | None = None) -> None:
    """Run ``fn(job)`` for every job and call ``on_done(result)`` in this process as each finishes.

    :param workers: local processes (1 = in this process); ignored when ``executor`` is given
    :param executor: where to run them (default :func:`local_executor`)
    """
    (executor or local_executor(workers, len(jobs))).run(fn, jobs, on_done)
