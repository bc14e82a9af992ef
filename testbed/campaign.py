"""A campaign: what ``testbed run`` does, as one library function (:func:`run_campaign`).

Load → plan and validate once (:func:`testbed.runner.plan_run`) → assemble the observers (alerts, then the
accident archive) → run the episodes (:func:`testbed.runner.run_plan`: ``results.json``, episode logs) →
``junit.xml`` → ``report.html``. ``testbed run`` and ``testbed demo`` both call it, so a Python user gets exactly
what the CLI does::

    from testbed import RunConfig, run_campaign
    doc = run_campaign(["scenarios/ccr.yaml"], RunConfig(policy="ttc-aeb"), "out/ref", workers=2)
    doc["summary"]["overall"]["all_passed"]

This module is the assembly: it imports the observers (:mod:`testbed.alerts.observer`,
:mod:`testbed.archive.observer`), which import only the interface (:mod:`testbed.observers`).
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from envs.errors import InputError
from envs.suite import Suite, load_suites
from testbed.alerts.observer import AlertObserver, roads_of
from testbed.archive.observer import ArchiveObserver
from testbed.junit import write_junit
from testbed.observers import EpisodeObserver
from testbed.pool import Executor, ProcessExecutor
from testbed.report import build_report, check_plots, wants_plot
from testbed.results import RunDir
from testbed.runner import RunConfig, RunPlan, plan_run, run_plan
from testbed.scoring import EpisodeResult

ALERT_BACKENDS = ("template", "llm")
"""Alert backends; ``none`` (or ``off``, or empty) switches alerts off."""


def alert_backend(name: str | None) -> str | None:
    """The alert backend a ``--alerts`` value names (``template`` | ``llm``), None for ``none``/``off``/empty."""
    backend = (name or "").strip().lower()
    if backend in ("none", "off", ""):
        return None
    if backend not in ALERT_BACKENDS:
        raise InputError(f"unknown alert backend {name!r}; expected template, llm or none", file="--alerts")
    return backend


def standard_observers(
    suites: Sequence[Suite],
    run_policy: str,
    *,
    alerts: str | None = "template",
    rules: str | Path | None = None,
    llm_url: str | None = None,
    llm_model: str | None = None,
    timeout_s: float = 2.0,
    key_env: str | None = None,
    archive: str | Path | None = None,
) -> list[EpisodeObserver]:
    """The observers of a run: alerts first (the archive stores each warning's alert with its report), then the
    accident archive. Both validate their options here, before any episode runs (bad ones raise InputError).

    :param run_policy: the ``policy@anticipator`` string the archive deduplicates by
    :param alerts: alert backend ``template`` | ``llm``, or None for no alerts
    :param archive: SQLite archive path, or None for no archive
    """
    observers: list[EpisodeObserver] = []
    if alerts is not None:
        observers.append(AlertObserver(alerts, rules_path=None if rules is None else str(rules), llm_url=llm_url,
                                       llm_model=llm_model, timeout_s=timeout_s, api_key_env=key_env,
                                       roads=roads_of(suites)))
    if archive is not None:
        Path(archive).parent.mkdir(parents=True, exist_ok=True)
        observers.append(ArchiveObserver(archive, run_policy))
    return observers


@dataclass(frozen=True)
class Campaign:
    """A campaign checked and ready (:func:`prepare_campaign`): its plan, output folder and observers.

    :param plan: the validated episodes
    :param out: output folder
    :param observers: alerts and archive, assembled by :func:`standard_observers`
    :param alerts: the alert backend (part of the run's identity), None without alerts
    :param resume: continue the interrupted run in ``out``
    """

    plan: RunPlan
    out: Path
    observers: list[EpisodeObserver]
    alerts: str | None
    resume: bool = False

    def run(self, *, workers: int = 1, report: bool = True, on_result: Callable[[EpisodeResult], None] | None = None,
            on_report: Callable[[int], Callable[[], None] | None] | None = None,
            executor: Executor | None = None, plots: str = "failing", batch_episodes: int = 1) -> dict[str, Any]:
        """Run the episodes (``results.json``, episode logs), then write ``junit.xml`` and ``report.html``.

        :param workers: local processes (episodes, and the report's figures)
        :param executor: where the episodes run (:func:`testbed.pool.make_executor`); default the local pool
        :param report: write ``report.html``
        :param on_result: called after each finished (or resumed) episode
        :param on_report: called with the number of figures before the report draws them; returns a per-figure
            callback
        :param plots: the report's figures: ``failing`` episodes only, or ``all`` (:data:`testbed.report.PLOTS`)
        :param batch_episodes: episodes each worker advances in lockstep, their frames encoded as one batch
            (:func:`testbed.runner.produce_episodes`; results identical to 1)
        """
        check_plots(plots)  # before any episode runs
        # without an executor, one local pool serves the episodes and then the report's figures: its spawned
        # workers start once, and are warm for the report (bench/scale.py --profile: start-up is seconds)
        with ProcessExecutor(workers) if executor is None and workers > 1 else contextlib.nullcontext() as pool:
            doc = run_plan(self.plan, self.out, workers=workers, resume=self.resume, observers=self.observers,
                           on_result=on_result, identity={"alerts": self.alerts}, executor=executor or pool,
                           batch_episodes=batch_episodes)
            write_junit(doc, self.out / "junit.xml")
            if report:
                figures = sum(1 for e in doc["episodes"] if wants_plot(e, plots))
                progress = on_report(figures) if on_report else None
                build_report(self.out, progress=progress, workers=workers, plots=plots, executor=pool)
        return doc


def prepare_campaign(
    suites: Sequence[str | Path] | Sequence[Suite] | RunPlan,
    config: RunConfig,
    out: str | Path,
    *,
    resume: bool = False,
    alerts: str | None = "template",
    alert_rules: str | Path | None = None,
    llm_url: str | None = None,
    llm_model: str | None = None,
    alert_timeout_s: float = 2.0,
    llm_key_env: str | None = None,
    archive: str | Path | bool = True,
) -> Campaign:
    """Check everything a campaign needs before any episode runs (bad input raises :class:`InputError`): the
    plan (:func:`testbed.runner.plan_run`, once), ``--resume``'s ``run.json``, the alert options; creates the
    archive.

    :param suites: suite files or folders, loaded suites, or a plan of them
    :param resume: continue the interrupted run in ``out`` (its ``run.json``)
    :param alerts: ``template`` | ``llm`` | ``none`` (:func:`alert_backend`); ``alert_rules``, ``llm_*`` and
        ``alert_timeout_s`` configure them (``testbed run --alert-*``)
    :param archive: the accident archive's path; True = ``OUT/archive.sqlite``, False = no archive
    """
    out = Path(out)
    plan = suites if isinstance(suites, RunPlan) else plan_run(_loaded(suites), config)
    if resume:
        RunDir.require_resumable(out)  # before the archive is created there
    backend = alert_backend(alerts)
    observers = standard_observers(plan.suites, f"{config.policy}@{config.anticipator}", alerts=backend,
                                   rules=alert_rules, llm_url=llm_url, llm_model=llm_model, timeout_s=alert_timeout_s,
                                   key_env=llm_key_env, archive=archive_path(out, archive))
    return Campaign(plan, out, observers, backend, resume)


def run_campaign(
    suites: Sequence[str | Path] | Sequence[Suite] | RunPlan,
    config: RunConfig,
    out: str | Path,
    *,
    workers: int = 1,
    report: bool = True,
    on_result: Callable[[EpisodeResult], None] | None = None,
    on_report: Callable[[int], Callable[[], None] | None] | None = None,
    executor: Executor | None = None,
    plots: str = "failing",
    batch_episodes: int = 1,
    **options: Any,
) -> dict[str, Any]:
    """Run suites closed-loop with every output ``testbed run`` writes; returns the results document
    (:func:`prepare_campaign` with ``options``, then :meth:`Campaign.run`).

    :param suites: suite files or folders, loaded suites, or a plan of them (:func:`testbed.runner.plan_run`)
    :param out: output folder (``results.json``, ``junit.xml``, ``episodes/``, ``report.html``, ``archive.sqlite``)
    :param workers: processes (results identical for any number)
    :param report: write ``report.html``
    :param on_result: called after each finished (or resumed) episode
    :param on_report: called with the number of figures before the report draws them; returns a per-figure callback
    :param executor: where the episodes run (:func:`testbed.pool.make_executor`: ``local`` or ``ray``); default
        the local pool of ``workers``
    :param plots: the report's figures: ``failing`` episodes only (the default), or ``all``
    :param batch_episodes: episodes each worker advances in lockstep (results identical to 1)
    :param options: :func:`prepare_campaign`'s: ``resume``, ``alerts`` (``template`` | ``llm`` | ``none``),
        ``alert_rules``, ``llm_url``, ``llm_model``, ``alert_timeout_s``, ``llm_key_env``, ``archive`` (a path;
        True = ``OUT/archive.sqlite``, False = none)
    """
    campaign = prepare_campaign(suites, config, out, **options)
    return campaign.run(workers=workers, report=report, on_result=on_result, on_report=on_report, executor=executor,
                        plots=plots, batch_episodes=batch_episodes)


def archive_path(out: Path, archive: str | Path | bool) -> Path | None:
    """The archive a campaign writes: ``OUT/archive.sqlite`` for True, none for False, else ``archive``."""
    if archive is True:
        return out / "archive.sqlite"
    return None if archive is False else Path(archive)


def _loaded(suites: Sequence[str | Path] | Sequence[Suite]) -> list[Suite]:
    """Suites as given, or loaded from their files and folders."""
    if all(isinstance(s, Suite) for s in suites):
        return list(suites)  # type: ignore[arg-type]  # all are Suites, checked just above
    return load_suites([str(s) for s in suites])
