"""The runner's observer hook: a narrow interface for alerting and archiving, called from inside the loop.

Observers run in the process that runs the episode. With ``--workers N`` each worker receives a pickled copy of
every observer, so an observer should hold only picklable configuration and open files, sockets or databases
lazily (on first use in the worker), never in ``__init__``.
"""

from __future__ import annotations

from abc import ABC
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from envs.truth import EpisodeInfo, StepTruth


class EpisodeObserver(ABC):
    """Receives warning onsets and finished episodes. Both methods default to doing nothing."""

    def on_warning(self, episode: EpisodeInfo, truth: StepTruth, probability: float) -> dict | None:
        """Called at each warning onset (rising edge) of the intervention run.

        :param probability: the anticipator's probability at that step
        :returns: an alert (JSON-serialisable dict) to store under the episode's ``alerts`` and in its step log,
            or None
        """
        return None

    def on_episode_end(
        self, result: dict, baseline_truths: Sequence[StepTruth], intervention_truths: Sequence[StepTruth]
    ) -> None:
        """Called once per scored episode with its ``results.json`` entry and both runs' ground truth."""


def standard_observers(
    suites: Sequence[Any],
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
        from testbed.alerts.observer import AlertObserver, roads_of

        observers.append(AlertObserver(alerts, rules_path=None if rules is None else str(rules), llm_url=llm_url,
                                       llm_model=llm_model, timeout_s=timeout_s, api_key_env=key_env,
                                       roads=roads_of(suites)))
    if archive is not None:
        from testbed.archive.observer import ArchiveObserver, conditions_of

        Path(archive).parent.mkdir(parents=True, exist_ok=True)
        observers.append(ArchiveObserver(archive, run_policy, conditions=conditions_of(suites)))
    return observers
