"""Running independent jobs: one pool helper, :func:`run_pool`, behind one executor interface.

The runner (episodes) and clip generation (clips) hand their jobs to :func:`run_pool`. Jobs are independent and
fully seeded, so the results do not depend on the executor or the number of workers; only the order in which
``on_done`` hears them does (completion order). An :class:`Executor` decides where the jobs run:

* :class:`InlineExecutor` — in this process, one after another (``workers == 1``, or a single job);
* :class:`ProcessExecutor` — a pool of worker processes on this machine (:func:`worker_context`), this process
  taking jobs too;
* :class:`testbed.ray_executor.RayExecutor` — one Ray actor per worker, on this machine or a cluster (the optional
  ``[ray]`` extra), passed as ``executor=``; :func:`make_executor` builds either from the command line's options.

``fn`` and every job must be picklable for any executor but the inline one. An executor whose workers can die
(a lost node, a killed actor) retries their jobs and, past its retries, hands ``on_done`` what ``on_lost(job,
reason)`` makes of them, so the run completes.
"""

from __future__ import annotations

import os
import sys
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from multiprocessing import get_all_start_methods, get_context
from multiprocessing.context import BaseContext
from typing import TypeVar

from envs.errors import InputError

J = TypeVar("J")
R = TypeVar("R")


def check_workers(workers: int, source: str = "--workers") -> int:
    """``workers`` if it is >= 1, else :class:`InputError` addressed to ``source``."""
    if workers < 1:
        raise InputError(f"must be >= 1 (got {workers})", file=source)
    return workers


EXECUTORS = ("local", "ray")
"""What ``--executor`` accepts: ``local`` (this machine's process pool) or ``ray`` (Ray actors)."""

LostHandler = Callable[[J, str], R]
"""``on_lost(job, reason)``: the result to record for a job whose worker died more often than it is retried."""


class Executor(ABC):
    """Runs ``fn`` over jobs and hands each result to ``on_done`` in the calling process.

    Every executor is a context manager: ``with make_executor(...) as ex:`` keeps what it starts (the process
    pool's worker processes) up between :meth:`run` calls where it can, so a caller with many small batches (a
    search) pays the start-up once; outside a ``with`` each run starts and stops its own."""

    _keep = False
    """Entered: keep what :meth:`run` starts up until :meth:`__exit__`."""

    def __enter__(self) -> Executor:
        self._keep = True
        return self

    def __exit__(self, *exc: object) -> None:
        self._keep = False
        self._close()

    def _close(self) -> None:  # noqa: B027 - a default on purpose: nothing kept, nothing to stop
        """Stop what the executor keeps (nothing, by default)."""

    @abstractmethod
    def run(self, fn: Callable[[J], R], jobs: Sequence[J], on_done: Callable[[R], None],
            on_lost: LostHandler | None = None) -> None:
        """Run every job; ``on_done(result)`` once per job, in completion order. An exception in a job or in
        ``on_done`` stops the jobs not yet started and propagates. A job whose worker died (and stayed lost
        after the executor's retries) is handed to ``on_done`` as ``on_lost(job, reason)``; without ``on_lost``
        the loss propagates."""


class InlineExecutor(Executor):
    """Runs the jobs in this process, in order."""

    def run(self, fn: Callable[[J], R], jobs: Sequence[J], on_done: Callable[[R], None],
            on_lost: LostHandler | None = None) -> None:
        for job in jobs:
            on_done(fn(job))


PRELOAD = ("testbed.runner",)
"""What the fork server imports once for every worker: the episode loop with the simulator, the camera, the
policies and the scoring (about 1.1 s on a quiet core; torch, 2 s more, is left to the workers that need it, so a
``ttc-oracle`` run does not wait for it)."""


def worker_context() -> BaseContext:
    """How worker processes start: ``forkserver`` where the platform has it, else ``spawn``.

    Not ``fork``: a child forked from a process whose OpenMP pool has run (any torch op on more than one thread, e.g.
    a campaign's earlier model episodes) hangs in its first parallel region, and a process that has rendered holds
    SDL state. The fork server is a clean process, started once per process (:func:`prestart_workers`), that
    imports :data:`PRELOAD` and then forks each worker: a worker is up in milliseconds instead of re-importing
    the simulator (``spawn``: 1-2 s each, the second core's loss that kept 2 workers at 1.56x one)."""
    if "forkserver" in get_all_start_methods():
        ctx = get_context("forkserver")
        ctx.set_forkserver_preload(list(PRELOAD))  # read when the server starts; later calls change nothing
        return ctx
    return get_context("spawn")


def prestart_workers(executor: str, workers: int) -> None:
    """Start the fork server now when a local pool of ``workers`` > 1 will follow, so that its imports overlap
    this process's own start-up (loading suites, planning, checkpoints) instead of the pool's first jobs: a pool
    made before the server has imported :data:`PRELOAD` blocks until it has. Returns at once."""
    if executor != "local" or workers < 2:
        return
    ctx = worker_context()
    if ctx.get_start_method() == "forkserver":
        from multiprocessing import forkserver

        forkserver.ensure_running()


def _inherit(env: dict[str, str], cwd: str, path: list[str]) -> None:
    """A worker's initializer: this process's environment, working folder and ``sys.path`` as they are when the
    pool starts, as a spawned worker would have them (a fork server's children inherit the server's, from when it
    started: e.g. ``OMP_NUM_THREADS`` set by a command after :func:`prestart_workers` must reach torch, which the
    workers import later, and relative paths must mean what they mean here)."""
    os.environ.clear()
    os.environ.update(env)
    os.chdir(cwd)
    sys.path[:] = path


def _warm(fn: Callable) -> int:
    """A worker's first task: unpickling ``fn`` imported its module (whatever :data:`PRELOAD` left: torch, ...),
    so this returns, with the worker's process id, only once the worker can start on jobs at once."""
    return os.getpid()


class ProcessExecutor(Executor):
    """Runs the jobs on ``workers`` processes: workers started by :func:`worker_context` (forked from a clean fork
    server, else spawned; never forked from this process's torch or SDL state) and, by default, this one.

    A worker's start-up was what kept 2 workers at 1.22x one: a spawned worker imports the simulator and the model
    stack (``bench/scale.py --profile``: 1-2 s on a quiet core, ~12-20 s on a loaded 2-core machine, against
    0.07-0.6 s per ``ttc-oracle`` episode) while this process, warm already, only waited, and the jobs queued for
    the cold worker waited with it. So workers fork from a fork server that imported once, and:

    * this process is one of the ``workers`` (``participate``): it runs jobs itself whenever no result is waiting,
      and ``workers - 1`` worker processes are started;
    * a worker process gets jobs only once it is warm (its :func:`_warm` probe came back), then at most
      :attr:`depth` at a time, so no job waits behind a worker's imports: all take jobs from one queue and the
      faster side simply does more of them.

    Used as a context manager (``with ProcessExecutor(2) as ex:``), the worker processes stay up between
    :meth:`run` calls, so a campaign's later stages (the report's figures after the episodes) find them warm;
    otherwise each :meth:`run` starts and stops its own.

    :param workers: processes at most, this one included (never more than there are jobs)
    :param participate: run jobs in this process too (False: ``workers`` worker processes, this one only collects)
    :param depth: jobs in flight per warm worker process
    """

    def __init__(self, workers: int, *, participate: bool = True, depth: int = 2) -> None:
        self.workers = check_workers(workers)
        self.participate = participate
        self.depth = max(1, depth)
        self._kept: ProcessPoolExecutor | None = None
        self._warm = 0
        self._probes: set[Future] = set()

    def _close(self) -> None:
        """Stop the worker processes (workers still importing are not waited for: they exit once they are up)."""
        if self._kept is not None:
            self._kept.shutdown(wait=not self._probes, cancel_futures=True)
        self._kept, self._warm, self._probes = None, 0, set()

    def _pool(self, spawned: int, fn: Callable) -> ProcessPoolExecutor:
        """The worker processes: the kept ones, or a new pool with one warm-up probe per worker."""
        if self._kept is None:
            self._kept = ProcessPoolExecutor(max_workers=spawned, mp_context=worker_context(),
                                             initializer=_inherit, initargs=(dict(os.environ), os.getcwd(), list(sys.path)))
            self._probes = {self._kept.submit(_warm, fn) for _ in range(spawned)}
        return self._kept

    def run(self, fn: Callable[[J], R], jobs: Sequence[J], on_done: Callable[[R], None],
            on_lost: LostHandler | None = None) -> None:
        if not jobs:
            return
        spawned = min(self.workers, len(jobs)) - (1 if self.participate else 0)
        if spawned < 1:
            InlineExecutor().run(fn, jobs, on_done)
            return
        queue = list(reversed(jobs))  # pop() takes them in order
        pool = self._pool(self.workers - (1 if self.participate else 0) if self._keep else spawned, fn)
        pending: set[Future] = set()
        try:
            while queue or pending:
                while queue and len(pending) < self._warm * self.depth:
                    pending.add(pool.submit(fn, queue.pop()))
                busy = self.participate and bool(queue)  # this process has a job to take instead of waiting
                finished, _ = wait(pending | self._probes, timeout=0 if busy else None, return_when=FIRST_COMPLETED)
                for future in finished:
                    if future in self._probes:
                        self._probes.discard(future)
                        future.result()  # a worker that cannot import fn's module: its error propagates
                        self._warm += 1
                    else:
                        pending.discard(future)
                        on_done(future.result())
                if busy and not finished:
                    on_done(fn(queue.pop()))  # nothing came back: this process takes the next job itself
        except BaseException:
            for future in pending:
                future.cancel()
            self._close()
            raise
        if not self._keep:
            self._close()


def local_executor(workers: int, jobs: int) -> Executor:
    """Inline for one worker or at most one job, else a process pool of ``workers``."""
    return InlineExecutor() if check_workers(workers) == 1 or jobs <= 1 else ProcessExecutor(workers)


def make_executor(kind: str, workers: int, jobs: int, *, ray_address: str | None = None, ray_num_cpus: float = 1.0,
                  ray_num_gpus: float = 0.0) -> Executor:
    """The executor ``--executor KIND`` names: ``local`` (:func:`local_executor`) or ``ray``
    (:class:`testbed.ray_executor.RayExecutor`, ``workers`` actors of ``ray_num_cpus`` / ``ray_num_gpus`` each, on
    the cluster at ``ray_address`` or ``$RAY_ADDRESS``, else a local Ray instance sized to them). An unknown kind,
    or ``ray`` without Ray installed, is an :class:`InputError`."""
    check_workers(workers)
    if kind == "local":
        return local_executor(workers, jobs)
    if kind != "ray":
        raise InputError(f"unknown executor {kind!r}; expected {' or '.join(EXECUTORS)}", file="--executor")
    from testbed.ray_executor import RayExecutor  # Ray is an optional extra: imported only when asked for

    return RayExecutor(workers, address=ray_address, num_cpus=ray_num_cpus, num_gpus=ray_num_gpus)


def run_pool(fn: Callable[[J], R], jobs: Sequence[J], workers: int, on_done: Callable[[R], None], *,
             executor: Executor | None = None, on_lost: LostHandler | None = None) -> None:
    """Run ``fn(job)`` for every job and call ``on_done(result)`` in this process as each finishes.

    :param workers: local processes (1 = in this process); ignored when ``executor`` is given
    :param executor: where to run them (default :func:`local_executor`)
    :param on_lost: what to record for a job whose worker died past the executor's retries (default: raise)
    """
    (executor or local_executor(workers, len(jobs))).run(fn, jobs, on_done, on_lost)
