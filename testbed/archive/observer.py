"""The runner hook that archives every episode (``testbed run --archive PATH``).

Per episode: a predicted-accident report for every warning onset (with its alert, when an alert observer ran
before this one), an accident report for every collision that occurred (the intervention run's and the
baseline replay's), and a non-accident report when the intervention run stayed safe. An episode archived
already (see :mod:`testbed.archive.db` for the key) is skipped with a logged warning and counted by the archive.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Sequence
from pathlib import Path

from envs.truth import EpisodeInfo, StepTruth
from model.reports.derive import accident_report, non_accident_report, predicted_report
from testbed.archive.db import Archive, ArchivedReport
from testbed.observers import EpisodeObserver
from testbed.scoring import EpisodeResult

log = logging.getLogger(__name__)


def episode_reports(result: EpisodeResult, episode: EpisodeInfo, baseline_truths: Sequence[StepTruth],
                    intervention_truths: Sequence[StepTruth], warning_steps: Sequence[int]) -> list[ArchivedReport]:
    """The reports of one scored episode (see the module docstring)."""
    alerts = {a["step"]: a.get("alert") for a in result.get("alerts") or []}
    index = {t.step: i for i, t in enumerate(intervention_truths)}
    out = [ArchivedReport("warning", predicted_report(intervention_truths, episode, index[s]), alerts.get(s))
           for s in warning_steps if s in index]
    if any(t.collision for t in intervention_truths):
        out.append(ArchivedReport("collision", accident_report(intervention_truths, episode)))
    else:
        out.append(ArchivedReport("safe", non_accident_report(intervention_truths, episode)))
    if any(t.collision for t in baseline_truths):
        out.append(ArchivedReport("baseline_collision", accident_report(baseline_truths, episode)))
    return out


class ArchiveObserver(EpisodeObserver):
    """Archives each scored episode; picklable (the SQLite file is opened lazily, once per process). The reports
    are derived in the worker (:meth:`on_episode_end` returns them) and written by the driver process
    (:meth:`commit`), so workers on other machines need no access to the file.

    :param path: archive file (``OUT/archive.sqlite`` by default in ``testbed run``)
    :param policy: the run's policy spec (with the anticipator), part of the dedup key
    """

    def __init__(self, path: str | Path, policy: str) -> None:
        self.path = str(path)
        self.policy = policy
        self._archive: Archive | None = None
        self._pid: int | None = None
        self._episode: EpisodeInfo | None = None
        self._warnings: list[int] = []
        Archive(self.path).close()  # create / migrate in the parent, fail early on a bad file

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_archive": None, "_pid": None}

    @property
    def archive(self) -> Archive:
        if self._archive is None or self._pid != os.getpid():
            self._archive, self._pid = Archive(self.path), os.getpid()
        return self._archive

    def on_warning(self, episode: EpisodeInfo, truth: StepTruth, probability: float) -> dict | None:
        if self._episode is not episode:
            self._episode, self._warnings = episode, []
        self._warnings.append(truth.step)
        return None

    def on_episode_end(self, result: EpisodeResult, episode: EpisodeInfo, baseline_truths: Sequence[StepTruth],
                       intervention_truths: Sequence[StepTruth]) -> dict:
        warnings = self._warnings if self._episode is episode else []
        self._episode, self._warnings = None, []
        actor_ids = {a.actor_id for t in [*intervention_truths[:1], *baseline_truths[:1]] for a in t.actors}
        return dict(
            suite=result["suite"], scenario_id=result["scenario_id"], seed=int(result["seed"]), policy=self.policy,
            scenario_hash=result["simulation_hash"], models=result["files_sha256"], family=result.get("family"),
            outcome=result["outcome"] or "error",
            reports=episode_reports(result, episode, baseline_truths, intervention_truths, warnings),
            identifiers=[str(result.get("episode_id", "")), *sorted(actor_ids)],
        )

    def commit(self, result: EpisodeResult, record: dict) -> None:
        if not self.archive.add_episode(**record):
            # the same episode (same scenario, seed, policy and model files) ran before, e.g. on resume
            log.warning("archive %s: %s is archived already (same suite, scenario, seed, policy, simulation and "
                        "model files): kept the earlier record", self.path, result.get("episode_id"))
