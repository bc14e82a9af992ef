"""The closed loop: every episode twice with the same seed, once without intervention and once with it.

Per decision step of the intervention run: ground truth → (dashcam frame) → anticipator → policy → brake demand →
environment. The baseline run sends no brake demand and runs no anticipator; it is cached (see
:class:`testbed.results.BaselineCache`). Both runs are scored together by :func:`testbed.scoring.score_episode`.

Episodes are independent and fully seeded, so a process pool (``workers > 1``) gives results identical to one
worker; results are ordered by the suite's episode order, not by completion.
"""

from __future__ import annotations

import copy
import os
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np

from envs.brake import BrakeConfig
from envs.drivers import Driver
from envs.errors import InputError
from envs.loop import DecisionStep, LockstepEpisode, decimation, episode_steps, lockstep_steps
from envs.scenario import Scenario
from envs.specs import parse_spec
from envs.suite import Suite
from envs.truth import EpisodeInfo
from envs.vehicles import KMH
from model.anticipator import Anticipator
from model.registry import LEARNED_PREFIX, make_anticipator
from policies import Policy, make_policy
from testbed import __version__
from testbed.observers import EpisodeObserver
from testbed.pool import Executor, check_workers, run_pool
from testbed.results import (
    SCHEMA_VERSION,
    BaselineCache,
    RunDir,
    atomic_write,
    episode_csv_bytes,
    file_stem,
    upgrade_episode,
)
from testbed.scoring import EpisodeResult, StepLog, score_episode, summarize
from testbed.shards import Shard, shard_section


@dataclass(frozen=True)
class RunConfig:
    """What a run is: the same config and suites give the same results.

    :param policy: policy spec, e.g. ``"warning-aeb"``
    :param anticipator: anticipator spec, e.g. ``"ttc-oracle"``
    :param driver: nominal-driver override for the ego, ``"sb3:<path.zip>"``; None = the scenario's own
    :param seed: offset added to every scenario's trial seeds
    :param video: render the dashcam for every step of the intervention run and save a clip per episode
    :param cache_dir: baseline cache folder; None = no cache
    """

    policy: str = "warning-aeb"
    anticipator: str = "ttc-oracle"
    driver: str | None = None
    seed: int = 0
    video: bool = False
    cache_dir: Path | None = None

    def identity(self) -> dict[str, Any]:
        """The fields that define the results (``--resume`` refuses to continue a run that had others)."""
        return {"policy": self.policy, "anticipator": self.anticipator, "driver": self.driver, "seed": self.seed,
                "video": self.video}


@dataclass(frozen=True)
class EpisodeJob:
    """One episode: a scenario at one trial.

    :param scenario: an expanded :class:`envs.scenario.Scenario`
    :param trial: trial index, ``0 .. scenario.trials - 1``
    :param seed: the episode seed (scenario seed + trial + run seed offset)
    :param driver: the scenario's own ``sb3:`` driver with its model path resolved (None: ``cruise`` / ``idm``,
        which the environment builds itself)
    :param source: the suite file, for error messages
    :param ncap_test_speed_ms: for a perturbation variant (``~`` id), its nominal scenario's ego speed [m/s]: the
        Euro NCAP row it is scored on, as the official robustness layer judges a variant against its nominal
        point (None: the episode's own test speed)
    """

    scenario: Scenario
    trial: int
    seed: int
    driver: str | None = None
    source: str | None = None
    ncap_test_speed_ms: float | None = None

    @property
    def episode_id(self) -> str:
        """``SUITE/SCENARIO`` plus ``@tN`` when the scenario has several trials."""
        s = self.scenario
        return f"{s.suite}/{s.id}" + (f"@t{self.trial}" if s.trials > 1 else "")


def plan_episodes(suites: Sequence[Suite], seed_offset: int = 0) -> list[EpisodeJob]:
    """All episodes of the suites, in suite order, scenario order, trial order."""
    jobs: list[EpisodeJob] = []
    for suite in suites:
        source = str(getattr(suite, "path", "") or "") or None
        by_id = {scenario.id: scenario for scenario in suite.scenarios}
        for scenario in suite.scenarios:
            driver = scenario_driver(scenario, source)
            nominal = by_id.get(scenario.id.split("~", 1)[0]) if "~" in scenario.id else None
            ncap_speed_ms = nominal.ego.speed_kmh * KMH if nominal is not None else None
            jobs.extend(EpisodeJob(scenario, trial, scenario.seed + trial + seed_offset, driver, source, ncap_speed_ms)
                        for trial in range(scenario.trials))
    return jobs


def scenario_driver(scenario: Scenario, suite_file: str | None) -> str | None:
    """A scenario's ``ego.driver: sb3:<path>[,key=value...]`` with the path made absolute against the suite
    file's folder; None for the drivers the environment builds itself (``cruise``, ``idm``)."""
    spec = scenario.ego.driver
    if not spec.startswith("sb3:"):
        return None
    path, sep, options = spec[len("sb3:"):].partition(",")
    model = Path(path).expanduser()
    if not model.is_absolute():
        model = (Path(suite_file).parent if suite_file else Path.cwd()) / model
    return f"sb3:{os.path.abspath(model)}{sep}{options}"


# -------------------------------------------------------------------------------------------- components

_COMPONENTS: dict[tuple[str, str], Any] = {}


def _component(kind: str, spec: str, factory: Callable[[str], Any]) -> Any:
    """One instance per process and spec (a learned model loads once per worker, not once per episode)."""
    key = (kind, spec)
    if key not in _COMPONENTS:
        _COMPONENTS[key] = factory(spec)
    return _COMPONENTS[key]


def load_driver(spec: str | None) -> Driver | None:
    """The injected nominal driver for a spec (``sb3:<path.zip>[,algo=PPO]``), or None for the scenario's own."""
    if spec is None:
        return None
    from policies.sb3_driver import make_sb3_driver  # SB3 imports torch: only when asked for

    return make_sb3_driver(spec)


def episode_driver(job: EpisodeJob, config: RunConfig) -> str | None:
    """The injected nominal driver of an episode: ``--driver`` overrides the scenario's own ``sb3:`` driver."""
    return config.driver or job.driver or scenario_driver(job.scenario, job.source)


def _job_driver(job: EpisodeJob, config: RunConfig):
    """The loaded driver of an episode (once per process and spec); a scenario's missing or broken model is an
    error naming the suite file and the scenario's ``ego.driver``."""
    spec = episode_driver(job, config)
    if spec is None:
        return None
    try:
        return _component("driver", spec, load_driver)
    except InputError as err:
        if config.driver:  # --driver: already addressed to the option
            raise
        # re-addressed to where the user wrote the driver; the model file stays named
        where = f" ({err.file})" if err.file and err.file != "--driver" else ""
        raise InputError(f"{err.reason}{where}", file=job.source or job.scenario.suite,
                         field=f"{job.scenario.id}.ego.driver") from None


def spec_file(spec: str | None) -> Path | None:
    """The file a ``model:<checkpoint>`` or ``sb3:<model.zip>`` spec names (its first item, as the loader reads
    it); None for the specs that name none (and for malformed ones, which the loader reports)."""
    if spec is None:
        return None
    try:
        name, positional, _ = parse_spec(spec, "spec")
    except InputError:
        return None
    return Path(positional[0]) if name in (LEARNED_PREFIX, "sb3") and positional else None


def spec_digest(spec: str | None) -> str | None:
    """sha256 of the file a spec names (:func:`model.checkpoint.file_sha256`, read once per path, inode, mtime and
    size); None when the spec names no file or it cannot be read (loading it reports that)."""
    path = spec_file(spec)
    if path is None:
        return None
    try:
        st = path.stat()
        stamp = (os.path.abspath(path), st.st_ino, st.st_mtime_ns, st.st_size)
        if stamp not in _DIGESTS:
            from model.checkpoint import file_sha256  # imports torch: only when a spec names a file

            _DIGESTS[stamp] = file_sha256(path)
        return _DIGESTS[stamp]
    except OSError:
        return None


_DIGESTS: dict[tuple[str, int, int, int], str] = {}


def episode_files(job: EpisodeJob, config: RunConfig) -> dict[str, str]:
    """sha256 of the files an episode's specs name: ``anticipator`` (``model:<checkpoint>``), ``driver`` (the
    episode's ``sb3:`` driver) and ``policy`` (a learned ``sb3:<policy.zip>``); only those that name one."""
    digests = {"anticipator": spec_digest(config.anticipator), "driver": spec_digest(episode_driver(job, config)),
               "policy": spec_digest(config.policy)}
    return {role: digest for role, digest in digests.items() if digest is not None}


def _driver_key(spec: str | None) -> str | None:
    """The baseline-cache identity of a driver: the spec plus a digest of the model file (retraining a model
    changes its baselines)."""
    digest = spec_digest(spec)
    return spec if digest is None else f"{spec}#{digest[:16]}"


# --------------------------------------------------------------------------------------------- the loop


@dataclass
class RunOutput:
    """One simulated run: its step log and, with ``video``, its frames."""

    log: StepLog
    frames: list[np.ndarray] = field(default_factory=list)
    episode: EpisodeInfo | None = None


class _Recorder:
    """Turns one episode's decision steps into its :class:`RunOutput`: the step log, the observers' alerts at
    every warning onset, the frames with ``video``."""

    def __init__(self, observers: Sequence[EpisodeObserver] = (), video: bool = False) -> None:
        self.out = RunOutput(StepLog())
        self.observers = observers
        self.video = video
        self._was_warning = False

    def add(self, step: DecisionStep) -> None:
        truth = step.truth
        self.out.log.append(truth, step.probability, step.warning, step.brake_demand_ms2)
        if step.warning and not self._was_warning:
            for observer in self.observers:
                alert = observer.on_warning(step.episode, truth, step.probability)
                if alert is not None:
                    self.out.log.alerts.append({"step": truth.step, "time_s": truth.time_s, "alert": alert})
        self._was_warning = step.warning
        if self.video:
            self.out.frames.append(step.frame())
        self.out.episode = step.episode


def simulate(
    scenario: Scenario,
    seed: int,
    brake: BrakeConfig,
    driver: Driver | None = None,
    anticipator: Anticipator | None = None,
    policy: Policy | None = None,
    observers: Sequence[EpisodeObserver] = (),
    video: bool = False,
) -> RunOutput:
    """Run one episode of ``scenario`` closed-loop (:func:`envs.loop.episode_steps`) and log it; without
    anticipator and policy it is the baseline. Observers hear every warning onset.

    :param brake: brake actuator parameters handed to the environment at reset
    :param driver: nominal-driver override (an :class:`envs.drivers.Driver`), None = the scenario's own
    """
    recorder = _Recorder(observers, video)
    for step in episode_steps(scenario, seed, brake=brake, driver=driver, anticipator=anticipator, policy=policy):
        recorder.add(step)
    return recorder.out


def simulate_lockstep(episodes: Sequence[LockstepEpisode], observers: Sequence[EpisodeObserver] = (),
                      video: bool = False) -> list[RunOutput]:
    """:func:`simulate` of several episodes advanced together (:func:`envs.loop.lockstep_steps`): their
    anticipators — forks of one (:meth:`model.anticipator.Anticipator.fork`) — are stepped in one
    :meth:`~model.anticipator.Anticipator.step_batch` call whenever they are due. Each output equals the
    episode's own :func:`simulate`."""
    recorders = [_Recorder(observers, video) for _ in episodes]
    antis = [e.anticipator for e in episodes if e.anticipator is not None]
    batch = antis[0].step_batch if antis else None  # type: ignore[attr-defined]  # forks of one Anticipator
    for i, step in lockstep_steps(episodes, batch):
        recorders[i].add(step)
    return [r.out for r in recorders]


@dataclass(frozen=True)
class EpisodeOutput:
    """Everything one episode produces, returned by the worker that ran it (a local process or a Ray actor) so
    that the driver process writes it all (:func:`deliver_episode`): no shared filesystem is needed.

    :param result: the episode's ``results.json`` entry
    :param files: files to write under the run's folder, by relative path (``episodes/<id>.csv.gz``, the clip)
    :param records: per observer (in order), what its :meth:`~testbed.observers.EpisodeObserver.on_episode_end`
        returned for :meth:`~testbed.observers.EpisodeObserver.commit` (None: nothing to commit)
    """

    result: EpisodeResult
    files: dict[str, bytes] = field(default_factory=dict)
    records: tuple[Any, ...] = ()


def episode_header(job: EpisodeJob, config: RunConfig) -> EpisodeResult:
    """The identifying fields of an episode's entry (what it is before anything ran)."""
    scenario = job.scenario
    return {
        "episode_id": job.episode_id,
        "suite": scenario.suite,
        "scenario_id": scenario.id,
        "family": scenario.family,
        "trial": job.trial,
        "seed": job.seed,
        "params": dict(scenario.params),
        "scenario_hash": scenario.content_hash(),
        "simulation_hash": scenario.simulation_hash(),
        "expectations_hash": scenario.expectations_hash(),
        "files_sha256": episode_files(job, config),
    }


def mark_error(result: EpisodeResult, reason: str, trace: str | None = None) -> EpisodeResult:
    """``result`` turned into an ``error`` entry (no outcome, failed) with ``reason`` (and its traceback)."""
    result.update({"status": "error", "error": reason, "outcome": None, "passed": False,
                   "failures": [f"error: {reason}"]})
    if trace is not None:
        result["traceback"] = trace
    return result


def _clip_bytes(frames: Sequence[np.ndarray], fps: float) -> bytes:
    """The dashcam clip of an episode as MP4 bytes (encoded through a temporary file: ffmpeg writes files)."""
    import tempfile

    from envs.camera.video import write_video  # the encoder (imageio-ffmpeg) loads only for --video

    with tempfile.TemporaryDirectory(prefix="testbed-clip-") as tmp:
        path = Path(tmp) / "clip.mp4"
        write_video(path, frames, fps=fps)
        return path.read_bytes()


@dataclass
class _Prepared:
    """An episode ready for its intervention run: its entry so far, its components and its baseline."""

    job: EpisodeJob
    result: EpisodeResult
    policy: Policy
    anticipator: Anticipator
    driver: Driver | None
    base_truths: list


def _prepare(job: EpisodeJob, config: RunConfig) -> _Prepared:
    """The components of an episode (loaded once per process) and its baseline (cached where a cache is set)."""
    result = episode_header(job, config)
    policy = _component("policy", config.policy, make_policy)
    anticipator = _component("anticipator", config.anticipator, make_anticipator)
    result["compute"] = anticipator.compute_info()  # what this worker's machine runs the encoder in
    driver = _job_driver(job, config)
    cache = BaselineCache(config.cache_dir) if config.cache_dir else None
    key = cache.key(result["simulation_hash"], job.seed, _driver_key(episode_driver(job, config))) if cache else ""
    base_truths = cache.get(key) if cache else None
    if base_truths is None:
        base_truths = simulate(job.scenario, job.seed, BrakeConfig(), driver).log.truths
        if cache:
            cache.put(key, base_truths)
    return _Prepared(job, result, policy, anticipator, driver, base_truths)


def _finish(prep: _Prepared, run: RunOutput, config: RunConfig,
            observers: Sequence[EpisodeObserver]) -> EpisodeOutput:
    """Score the baseline against the intervention run and collect the episode's files and observer records."""
    job, result, scenario = prep.job, prep.result, prep.job.scenario
    baseline = StepLog.passive(prep.base_truths)
    intervention = run.log
    result.update({"status": "ok", "error": None, "duration_s": intervention.truths[-1].time_s})
    result.update(score_episode(baseline, intervention, scenario.fps, scenario.expect, family=scenario.family,
                                ncap_test_speed_ms=job.ncap_test_speed_ms))
    result["baseline"]["duration_s"] = prep.base_truths[-1].time_s
    result["alerts"] = intervention.alerts
    stem = file_stem(job.episode_id)
    files = {f"episodes/{stem}.csv.gz": episode_csv_bytes(baseline, intervention)}
    if config.video:
        files[f"episodes/{stem}.mp4"] = _clip_bytes(run.frames, scenario.fps)
        result["video"] = f"episodes/{stem}.mp4"
    assert run.episode is not None  # every run yields at least its reset step
    records = [observer.on_episode_end(result, run.episode, baseline.truths, intervention.truths)
               for observer in observers]
    return EpisodeOutput(result, files, tuple(records))


def _failed(job: EpisodeJob, config: RunConfig, err: Exception) -> EpisodeOutput:
    """The ``error`` entry of an episode that raised ``err`` (one broken episode must not stop the suite)."""
    return EpisodeOutput(mark_error(episode_header(job, config), f"{type(err).__name__}: {err}",
                                    traceback.format_exc(limit=8)))


def produce_episode(job: EpisodeJob, config: RunConfig, observers: Sequence[EpisodeObserver] = ()) -> EpisodeOutput:
    """Run and score one episode and return everything it produced (nothing is written: see
    :func:`deliver_episode`). Exceptions become ``error`` results."""
    try:
        prep = _prepare(job, config)
        run = simulate(job.scenario, job.seed, prep.policy.brake_config(), prep.driver, prep.anticipator,
                       prep.policy, observers, config.video)
        return _finish(prep, run, config, observers)
    except Exception as err:
        return _failed(job, config, err)


def produce_episodes(jobs: Sequence[EpisodeJob], config: RunConfig,
                     observers: Sequence[EpisodeObserver] = ()) -> list[EpisodeOutput]:
    """:func:`produce_episode` of each job, their intervention runs advanced in lockstep (lockstep batching): one
    fork of the anticipator and a copy of the policy per episode, the due frames encoded as one batch
    (:func:`simulate_lockstep`). The outputs equal those of one episode at a time. Should the batch raise, its
    episodes run again one by one, so only a broken episode becomes an ``error`` entry."""
    if len(jobs) == 1:
        return [produce_episode(jobs[0], config, observers)]
    outputs: dict[int, EpisodeOutput] = {}
    ready: list[tuple[int, _Prepared]] = []
    for i, job in enumerate(jobs):
        try:
            ready.append((i, _prepare(job, config)))
        except Exception as err:
            outputs[i] = _failed(job, config, err)
    try:
        # per-episode state lives in the anticipator, the policy and an injected driver: one of each per episode
        episodes = [LockstepEpisode(p.job.scenario, p.job.seed, p.policy.brake_config(), copy.deepcopy(p.driver),
                                    p.anticipator.fork(), copy.deepcopy(p.policy)) for _, p in ready]
        runs = simulate_lockstep(episodes, observers, config.video)
        for (i, prep), run in zip(ready, runs):
            outputs[i] = _finish(prep, run, config, observers)
    except Exception:
        for i, prep in ready:
            outputs[i] = produce_episode(prep.job, config, observers)
    return [outputs[i] for i in range(len(jobs))]


def deliver_episode(output: EpisodeOutput, out: Path | None, observers: Sequence[EpisodeObserver] = ()) -> EpisodeResult:
    """In the driver process: write an episode's files under ``out`` (atomically; none when ``out`` is None), then
    hand each observer its record (:meth:`~testbed.observers.EpisodeObserver.commit`, e.g. the archive's rows).
    A failing commit turns the episode into an ``error`` entry (``--resume`` runs it again)."""
    result = output.result
    if out is not None:
        for rel, data in output.files.items():
            atomic_write(Path(out) / rel, data)
    try:
        for observer, record in zip(observers, output.records):
            if record is not None:
                observer.commit(result, record)
    except Exception as err:
        mark_error(result, f"{type(err).__name__}: {err}", traceback.format_exc(limit=8))
    return result


def run_episode(
    job: EpisodeJob, config: RunConfig, out: Path | None = None, observers: Sequence[EpisodeObserver] = ()
) -> EpisodeResult:
    """Run and score one episode in this process and write its step log (and clip) under ``out``
    (:func:`produce_episode`, then :func:`deliver_episode`). Exceptions become ``error`` results."""
    return deliver_episode(produce_episode(job, config, observers), out, observers)


EpisodeTask = tuple[tuple[EpisodeJob, ...], RunConfig, Sequence[EpisodeObserver]]
"""What a worker receives (picklable): a batch of jobs run in lockstep (one job without batching), the config,
the observers."""


def _run_jobs(task: EpisodeTask) -> list[EpisodeOutput]:
    return produce_episodes(*task)


def _lost_jobs(task: EpisodeTask, reason: str) -> list[EpisodeOutput]:
    """The entries of a batch whose worker died more often than the executor retries it."""
    jobs, config, _ = task
    return [EpisodeOutput(mark_error(episode_header(job, config), f"WorkerLost: {reason}")) for job in jobs]


def batch_jobs(jobs: Sequence[EpisodeJob], batch_episodes: int) -> list[tuple[EpisodeJob, ...]]:
    """Consecutive groups of ``batch_episodes`` jobs (the last one shorter), each run in lockstep by one worker."""
    check_workers(batch_episodes, "--batch-episodes")
    return [tuple(jobs[i:i + batch_episodes]) for i in range(0, len(jobs), batch_episodes)]


# ---------------------------------------------------------------------------------------------- a suite


def validate(jobs: Sequence[EpisodeJob], config: RunConfig) -> None:
    """Fail fast, before any episode runs: the specs parse, the policy accepts the anticipator (a learned policy
    only the one it was trained with) and every scenario's frame rate fits the anticipator."""
    policy = _component("policy", config.policy, make_policy)
    policy.check_anticipator(config.anticipator)
    anticipator = _component("anticipator", config.anticipator, make_anticipator)  # reused by in-process episodes
    if config.driver:
        _component("driver", config.driver, load_driver)
    for job in jobs:
        decimation(job.scenario, anticipator)
        _job_driver(job, config)  # a scenario's missing or unloadable SB3 model: exit 2 before anything starts


def run_identity(suites: Sequence[Suite], jobs: Sequence[EpisodeJob], config: RunConfig,
                 extra: dict[str, Any] | None = None) -> dict[str, Any]:
    """What defines a run's results (``run.json``; ``--resume`` requires it unchanged): the config, ``extra``
    (e.g. the alert backend), each suite's scenario hashes, and ``files_sha256``, the sha256 of every file the
    specs name (``model:<checkpoint>``, a learned ``sb3:`` policy, ``--driver`` and the scenarios' ``sb3:``
    drivers), so that a model retrained at the same path does not resume into a mixed run."""
    specs = dict.fromkeys([config.anticipator, config.policy, config.driver,
                           *(episode_driver(job, config) for job in jobs)])
    return {**config.identity(), **(extra or {}), "suites": [
        {"suite": s.suite, "scenarios": [sc.content_hash() for sc in s.scenarios]} for s in suites
    ], "files_sha256": {spec: digest for spec in specs if (digest := spec_digest(spec)) is not None}}


@dataclass(frozen=True)
class RunPlan:
    """A run's episodes, validated (:func:`plan_run`): what :func:`run_plan` executes.

    :param suites: the loaded suites
    :param config: the run's configuration
    :param jobs: the episodes to run, in suite / scenario / trial order (a shard's only, with ``--shard``)
    :param shard: with ``--shard``, the ``shard`` section of ``results.json`` (:func:`testbed.shards.shard_section`)
    :param planned: with ``--shard``, every episode of the plan (the run's identity is the whole plan's)
    """

    suites: Sequence[Suite]
    config: RunConfig
    jobs: list[EpisodeJob]
    shard: dict[str, Any] | None = None
    planned: list[EpisodeJob] | None = None

    @property
    def all_jobs(self) -> list[EpisodeJob]:
        """Every episode of the plan, whether or not this run is a shard of it."""
        return self.jobs if self.planned is None else self.planned


def plan_run(suites: Sequence[Suite], config: RunConfig, shard: Shard | None = None) -> RunPlan:
    """Plan the run's episodes and :func:`validate` them: bad specs, frame rates or drivers raise
    :class:`InputError` here, before anything is written.

    :param shard: run only this shard of the plan (:mod:`testbed.shards`: cost-balanced, deterministic)
    """
    jobs = plan_episodes(suites, config.seed)
    validate(jobs, config)
    if shard is None:
        return RunPlan(suites, config, jobs)
    fcw = [[s.suite, s.id, s.expect.nhtsa_fcw.model_dump()] for suite in suites for s in suite.scenarios
           if s.expect.nhtsa_fcw]
    section = shard_section(jobs, config.anticipator, shard, fcw)
    return RunPlan(suites, config, [jobs[i] for i in section["positions"]], section, jobs)


def run_suites(suites: Sequence[Suite], config: RunConfig, out: Path, **options: Any) -> dict:
    """Plan, validate and run every episode of ``suites`` (:func:`plan_run`, then :func:`run_plan` with
    ``options``); returns the results document."""
    return run_plan(plan_run(suites, config), out, **options)


def run_plan(
    plan: RunPlan,
    out: Path,
    *,
    workers: int = 1,
    resume: bool = False,
    observers: Sequence[EpisodeObserver] = (),
    on_result: Callable[[EpisodeResult], None] | None = None,
    identity: dict[str, Any] | None = None,
    executor: Executor | None = None,
    batch_episodes: int = 1,
) -> dict:
    """Run every episode of a validated plan and write ``out/results.json``; returns the results document.

    Workers return each episode's outputs (:class:`EpisodeOutput`); this process writes them as they arrive —
    step log and clip, then the observers' records (the archive), then the progress line — so ``--resume``
    never finds an episode whose files are missing.

    :param workers: processes; results are identical for any number
    :param resume: skip episodes already finished without an error in ``out`` (same config, suites and model
        files required)
    :param observers: picklable :class:`EpisodeObserver` instances (copied into each worker)
    :param on_result: called in this process after each finished (or resumed) episode, e.g. a progress bar
    :param identity: further fields that define the results, e.g. the alert backend (``--resume`` checks them)
    :param executor: where the episodes run (:mod:`testbed.pool`; e.g. a :class:`testbed.ray_executor.RayExecutor`);
        default the local pool of ``workers``
    :param batch_episodes: episodes a worker advances together (lockstep batching, :func:`produce_episodes`): their
        frames are encoded as one batch; the results are those of 1
    """
    check_workers(workers)
    suites, config, jobs = plan.suites, plan.config, plan.jobs
    run_id = run_identity(suites, plan.all_jobs, config, identity)
    if plan.shard is not None:
        run_id["shard"] = f"{plan.shard['index']}/{plan.shard['count']}"
    run_dir = RunDir(out, run_id, resume)
    # errored episodes run again on resume (the new record supersedes the old one)
    # records of an older schema (an interrupted run of an older version) are brought up to date
    done = {k: upgrade_episode(r) for k, r in run_dir.finished().items() if r.get("status") == "ok"} if resume else {}
    results: dict[str, EpisodeResult] = {}
    for job in jobs:
        if job.episode_id in done:
            results[job.episode_id] = done[job.episode_id]
            if on_result:
                on_result(done[job.episode_id])
    todo = [job for job in jobs if job.episode_id not in results]

    def finish(outputs: list[EpisodeOutput]) -> None:
        for output in outputs:
            result = deliver_episode(output, run_dir.out, observers)
            run_dir.append(result)
            results[result["episode_id"]] = result
            if on_result:
                on_result(result)

    tasks: list[EpisodeTask] = [(batch, config, tuple(observers)) for batch in batch_jobs(todo, batch_episodes)]
    run_pool(_run_jobs, tasks, workers, finish, executor=executor, on_lost=_lost_jobs)

    episodes = [results[job.episode_id] for job in jobs]
    expects = {(s.suite, s.id): s.expect for suite in suites for s in suite.scenarios}
    doc = {
        "schema_version": SCHEMA_VERSION,
        "testbed_version": __version__,
        "created": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "suites": [
            {"suite": s.suite, "file": str(getattr(s, "path", "")) or None, "scenarios": len(s.scenarios),
             "episodes": sum(x.trials for x in s.scenarios)}
            for s in suites
        ],
        "policy": config.policy,
        **({"policy_info": info} if (info := _component("policy", config.policy, make_policy).record()) else {}),
        "anticipator": config.anticipator,
        "driver": config.driver,
        "seed": config.seed,
        "episodes": episodes,
        "summary": summarize(episodes, expects),
    }
    if plan.shard is not None:
        doc["shard"] = plan.shard
    run_dir.write_results(doc)
    return doc

