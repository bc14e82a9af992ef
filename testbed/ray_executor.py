"""The Ray executor: :class:`testbed.pool.Executor` on Ray actors, on this machine or a cluster.

One actor per worker. An actor is a long-lived process, so what the runner builds once per process — the
anticipator (a checkpoint loaded once), its encoder, the SB3 driver (``testbed.runner._component``) — is built on
its first episode and reused for every later one. Scheduling keeps at most :attr:`RayExecutor.depth` jobs in
flight per actor (one running, the next already transferred), waits with ``ray.wait`` and hands each result to
``on_done`` in the driver process as it finishes. Actors *return* everything (the runner's
:class:`~testbed.runner.EpisodeOutput`: the entry, step-log bytes, clip, archive rows, alerts), so a cluster needs
no shared filesystem and ``--resume``, progress, observers and ``results.json`` behave as with the local pool.

Entered (``with RayExecutor(...) as ex:``, as ``testbed search`` does for its batches), the executor keeps Ray and
its actors up from one :meth:`~RayExecutor.run` to the next: a later run pays neither ``ray.init`` nor the actors'
start (each imports the testbed: about 2 s), only a re-bind when its ``fn`` is another function. Outside a ``with``
each run starts and stops its own actors (and the local Ray instance it started).

A dead actor (lost node, ``ray.kill``) costs only its in-flight jobs: each goes back to the front of the queue
and runs on a replacement actor, up to :attr:`RayExecutor.retries` times, then ``on_lost(job, reason)`` records
it (an ``error`` episode) and the run goes on. An exception raised by a job itself propagates, as locally.

Ray is the optional extra ``[ray]``; without it, building a :class:`RayExecutor` is an :class:`InputError` that
says how to install it.
"""

from __future__ import annotations

import os
import time
from collections import deque
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from envs.errors import InputError
from testbed.pool import Executor, J, LostHandler, R, check_workers

INSTALL_HINT = "Ray is not installed: pip install 'anticipation-testbed[ray]' (or pip install ray==2.61.0)"
ADDRESS_ENV = "RAY_ADDRESS"
RETRIES = 2
"""How often a job of a dead actor is retried on a replacement actor before it is recorded as lost."""
DEPTH = 2
"""Jobs in flight per actor: one running, one queued behind it so the actor never waits for a transfer."""
WORKER_ENV = {"SDL_VIDEODRIVER": "offscreen", "PYTHONHASHSEED": "0", "HF_HUB_OFFLINE": "1",
              "TRANSFORMERS_OFFLINE": "1"}
"""Environment of every actor: headless SDL, fixed hashing, no model hub."""


def import_ray() -> Any:
    """The ``ray`` module, or :class:`InputError` (``--executor``) saying how to install it."""
    try:
        import ray
    except ImportError:
        raise InputError(INSTALL_HINT, file="--executor") from None
    return ray


class _Worker:
    """The actor: holds ``fn`` (and, through the runner's per-process cache, the costly components)."""

    def __init__(self, fn: Callable[[Any], Any]) -> None:
        self.fn = fn

    def bind(self, fn: Callable[[Any], Any]) -> None:
        """Run ``fn`` from now on (a kept actor serving the next run of an entered executor)."""
        self.fn = fn

    def ready(self) -> int:
        """The actor's process id, once it is up (start-up is measured by waiting on this)."""
        return os.getpid()

    def run(self, job: Any) -> Any:
        """``fn(job)``."""
        return self.fn(job)


class RayExecutor(Executor):
    """Runs jobs on ``workers`` Ray actors.

    :param workers: actors (never more than there are jobs)
    :param address: Ray cluster to join (``ray://...`` or ``HOST:PORT``); None = ``$RAY_ADDRESS``, else a local Ray
        instance sized to the actors (stopped again after the run)
    :param num_cpus: CPUs each actor reserves (``--ray-num-cpus``)
    :param num_gpus: GPUs each actor reserves (``--ray-num-gpus``; fractions share a GPU). A reservation for
        scheduling: Ray places the actor on a node with a free GPU and sets ``CUDA_VISIBLE_DEVICES``; today's
        anticipators run on the CPU
    :param retries: how often a job of a dead actor is retried on a replacement (default :data:`RETRIES`)
    :param depth: jobs in flight per actor (default :data:`DEPTH`)

    After :meth:`run`, :attr:`timings` holds ``startup_s`` (Ray up and every actor ready), ``run_s`` (first
    submission to last result) and ``replaced`` (actors replaced); :attr:`actors` the live actors during a run.
    """

    def __init__(self, workers: int, *, address: str | None = None, num_cpus: float = 1.0, num_gpus: float = 0.0,
                 retries: int = RETRIES, depth: int = DEPTH) -> None:
        self.ray = import_ray()
        self.workers = check_workers(workers)
        if not num_cpus >= 0 or not num_gpus >= 0:
            raise InputError(f"must be >= 0 (got {num_cpus if not num_cpus >= 0 else num_gpus})",
                             file="--ray-num-cpus" if not num_cpus >= 0 else "--ray-num-gpus")
        self.address = address or os.environ.get(ADDRESS_ENV) or None
        self.num_cpus, self.num_gpus = float(num_cpus), float(num_gpus)
        self.retries, self.depth = int(retries), max(1, int(depth))
        self.actors: list[Any] = []
        self.timings: dict[str, float] = {}
        self._owned = False  # this executor started the local Ray instance (and shuts it down)
        self._bound: Callable[[Any], Any] | None = None  # the fn the actors hold

    def _close(self) -> None:
        """Kill the actors, and shut down the local Ray instance if this executor started it."""
        for actor in self.actors:
            self.ray.kill(actor)
        self.actors, self._bound = [], None
        if self._owned:
            self.ray.shutdown()
            self._owned = False

    # -- Ray itself ---------------------------------------------------------------------------------------
    def _init(self) -> None:
        """Connect to (or start) Ray unless this process already has (:attr:`_owned`: this call started it)."""
        ray = self.ray
        if ray.is_initialized():
            return
        env = dict(WORKER_ENV)
        if self.address is None:  # a local instance: its actors import the testbed from this checkout
            root = str(Path(__file__).resolve().parent.parent)
            env["PYTHONPATH"] = os.pathsep.join(p for p in (root, os.environ.get("PYTHONPATH", "")) if p)
            ray.init(num_cpus=max(1.0, self.workers * self.num_cpus), include_dashboard=False, log_to_driver=False,
                     runtime_env={"env_vars": env})  # GPUs: what Ray detects on this machine
        else:
            try:
                ray.init(address=self.address, log_to_driver=False, runtime_env={"env_vars": env})
            except (ConnectionError, RuntimeError, ValueError) as err:
                raise InputError(f"cannot connect to the Ray cluster: {err}", file="--ray-address") from None
        self._owned = True

    def _check_resources(self) -> None:
        """An actor must fit the cluster, or it would wait for resources forever: :class:`InputError` otherwise."""
        total = self.ray.cluster_resources()
        for name, need, option in (("CPU", self.num_cpus, "--ray-num-cpus"), ("GPU", self.num_gpus, "--ray-num-gpus")):
            have = float(total.get(name, 0.0))
            if need > have:
                raise InputError(f"an actor needs {need:g} {name}s but the Ray cluster has {have:g}", file=option)

    def _actor(self, fn: Callable[[Any], Any]) -> Any:
        """A new actor holding ``fn`` (Ray restarts none itself: a dead one is replaced here, its jobs retried)."""
        remote = self.ray.remote(_Worker).options(num_cpus=self.num_cpus, num_gpus=self.num_gpus, max_restarts=0)
        return remote.remote(fn)

    # -- the interface -------------------------------------------------------------------------------------
    def run(self, fn: Callable[[J], R], jobs: Sequence[J], on_done: Callable[[R], None],
            on_lost: LostHandler | None = None) -> None:
        if not jobs:
            return
        started = time.perf_counter()
        try:
            self._init()
            self._check_resources()
            self._up(fn, min(self.workers, len(jobs)))
            self.timings = {"startup_s": time.perf_counter() - started, "replaced": 0}
            begun = time.perf_counter()
            self._schedule(fn, jobs, on_done, on_lost)
            self.timings["run_s"] = time.perf_counter() - begun
        except BaseException:
            self._close()
            raise
        if not self._keep:
            self._close()

    def _up(self, fn: Callable[[J], R], needed: int) -> None:
        """At least ``needed`` live actors holding ``fn``, every one ready: the kept ones (re-bound if they hold
        another function; one that died since the last run is replaced) and new ones for the rest."""
        ray = self.ray
        rebind, kept = fn is not self._bound, len(self.actors)
        self._bound = fn
        self.actors += [self._actor(fn) for _ in range(needed - kept)]
        for slot, actor in enumerate(self.actors):
            try:
                if rebind and slot < kept:  # a new actor already holds fn
                    ray.get(actor.bind.remote(fn))
                ray.get(actor.ready.remote())
            except ray.exceptions.RayActorError:
                self.actors[slot] = self._actor(fn)
                ray.get(self.actors[slot].ready.remote())

    def _schedule(self, fn: Callable[[J], R], jobs: Sequence[J], on_done: Callable[[R], None],
                  on_lost: LostHandler | None) -> None:
        """Feed the actors with at most :attr:`depth` jobs each in flight; replace dead actors, retry their jobs."""
        ray = self.ray
        queue: deque[int] = deque(range(len(jobs)))
        attempts = [0] * len(jobs)
        generation = [0] * len(self.actors)
        in_flight: dict[Any, tuple[int, int, int]] = {}  # ref -> (actor slot, its generation, job index)
        load = [0] * len(self.actors)
        while queue or in_flight:
            for slot in range(len(self.actors)):
                while queue and load[slot] < self.depth:
                    index = queue.popleft()
                    in_flight[self.actors[slot].run.remote(jobs[index])] = (slot, generation[slot], index)
                    load[slot] += 1
            [ref], _ = ray.wait(list(in_flight), num_returns=1)
            slot, gen, index = in_flight.pop(ref)
            if gen == generation[slot]:
                load[slot] -= 1
            try:
                result = ray.get(ref)
            except ray.exceptions.RayTaskError as err:  # the job itself raised: as the local pool does
                raise err.as_instanceof_cause() from None
            except ray.exceptions.RayActorError as err:
                if gen == generation[slot]:  # the first of its lost jobs to come back: replace the actor
                    ray.kill(self.actors[slot])
                    self.actors[slot] = self._actor(fn)
                    generation[slot] += 1
                    load[slot] = 0
                    self.timings["replaced"] += 1
                attempts[index] += 1
                if attempts[index] <= self.retries:
                    queue.appendleft(index)
                elif on_lost is None:
                    raise
                else:
                    on_done(on_lost(jobs[index], f"its Ray actor died {attempts[index]} times "
                                                 f"({type(err).__name__})"))
                continue
            on_done(result)
