"""A human driver reacting to the warning: reaction time, pedal ramp, and a seeded chance of missing it.

Defaults follow the human-factors anchors: 1.2 s reaction to an expected warning (Euro NCAP emulates the driver
1.2 s after FCW; Green 2000 reports ~1.25 s for unexpected but common events).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from envs.errors import InputError
from envs.truth import EpisodeInfo, StepTruth
from policies.base import BrakingParams, BrakingPolicy

_EPS_S = 1e-9


@dataclass(frozen=True)
class DriverParams(BrakingParams):
    """Driver model.

    :param reaction_s: time from the warning's onset to the first brake-pedal input [s]
    :param ramp_ms3: rate at which the driver's demand builds up to ``decel_ms2`` [m/s³]
    :param miss_prob: probability that the driver misses a warning event (drawn once per event)
    :param seed: mixed with the episode seed for the miss draws
    """

    reaction_s: float = 1.2
    ramp_ms3: float = 25.0
    miss_prob: float = 0.0
    seed: int = 0


class HumanDriver(BrakingPolicy):
    """Brakes ``reaction_s`` after each warning it notices, ramping the demand at ``ramp_ms3``."""

    name = "driver"
    params_type = DriverParams

    def __init__(self, params: DriverParams, source: str = "--policy") -> None:
        super().__init__(params, source)
        if params.reaction_s < 0:
            raise InputError(f"must be >= 0 (got {params.reaction_s})", file=source, field="reaction_s")
        if not params.ramp_ms3 > 0:
            raise InputError(f"must be > 0 (got {params.ramp_ms3})", file=source, field="ramp_ms3")
        if not 0.0 <= params.miss_prob <= 1.0:
            raise InputError(f"must be in [0, 1] (got {params.miss_prob})", file=source, field="miss_prob")

    def reset(self, episode: EpisodeInfo, anticipator) -> None:
        super().reset(episode, anticipator)
        self._rng = np.random.default_rng([self.params.seed, episode.seed])
        self._was_warning = False
        self._react_at_s: float | None = None
        self._dt_s = 1.0 / episode.fps
        self.missed = 0

    def warning_active(self, truth: StepTruth, probability: float | None) -> bool:
        warning = super().warning_active(truth, probability)
        if warning and not self._was_warning:  # a new warning event
            if self._rng.random() < self.params.miss_prob:
                self.missed += 1
            elif self._react_at_s is None:
                self._react_at_s = truth.time_s + self.params.reaction_s
        self._was_warning = warning
        return warning

    def should_engage(self, truth: StepTruth, warning: bool) -> bool:
        if self._react_at_s is None or truth.time_s < self._react_at_s - _EPS_S:
            return False
        self._react_at_s = None
        return True

    def demand(self, since_s: float) -> float:
        # The demand held over the coming step is the ramp's value at that step's end.
        return min(self.params.decel_ms2, self.params.ramp_ms3 * (since_s + self._dt_s))
