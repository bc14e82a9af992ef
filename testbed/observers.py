"""The runner's observer hook: a narrow interface for alerting and archiving, called from inside the loop.

This module holds the interface only; the observers (:mod:`testbed.alerts.observer`,
:mod:`testbed.archive.observer`) implement it and :func:`testbed.campaign.standard_observers` assembles them.

Observers run in the process that runs the episode (a local worker or a Ray actor, perhaps on another machine);
what must reach a shared store (the archive's rows) is *returned* by :meth:`EpisodeObserver.on_episode_end` and
handed to :meth:`EpisodeObserver.commit` in the driver process, which alone writes the run's outputs.
With ``--workers N`` each worker receives a pickled copy of every observer, so an observer should hold only
picklable configuration and open files, sockets or databases lazily (on first use in the worker), never in ``__init__``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from envs.truth import EpisodeInfo, StepTruth
from testbed.scoring import EpisodeResult


class EpisodeObserver:
    """Receives warning onsets and finished episodes (in the worker), and commits what they produced (in the
    driver process). Every method defaults to doing nothing."""

    def on_warning(self, episode: EpisodeInfo, truth: StepTruth, probability: float) -> dict | None:
        """Called at each warning onset (rising edge) of the intervention run.

        :param probability: the anticipator's probability at that step
        :returns: an alert (JSON-serialisable dict) to store under the episode's ``alerts`` and in its step log,
            or None
        """
        return None

    def on_episode_end(self, result: EpisodeResult, episode: EpisodeInfo, baseline_truths: Sequence[StepTruth],
                       intervention_truths: Sequence[StepTruth]) -> Any:
        """Called once per scored episode, in the worker, with its ``results.json`` entry, the intervention run's
        episode info (the object every :meth:`on_warning` of the episode received) and both runs' ground truth.

        :returns: a picklable record for :meth:`commit` (None: nothing to commit)
        """
        return None

    def commit(self, result: EpisodeResult, record: Any) -> None:
        """Called in the driver process with what :meth:`on_episode_end` returned for this episode (not for
        None), before the episode is recorded as finished; an exception here makes the episode an error."""

