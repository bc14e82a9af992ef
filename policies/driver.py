"""A human driver reacting to the warning: reaction time, pedal ramp, and a seeded chance of missing it.

Defaults follow the human-factors anchors: 1.2 s reaction to an expected warning (Euro NCAP emulates the driver
1.2 s after FCW; Green 2000 reports ~1.25 s for unexpected but common events).
"""

from __future__ import annotations

import numpy as np

from envs.truth import EpisodeInfo, StepTruth
from policies.base import BrakingPolicy
from policies.params import DriverParams

_EPS_S = 1e-9


class HumanDriver(BrakingPolicy):
    """Brakes ``reaction_s`` after each warning it notices, ramping the demand at ``ramp_ms3``."""

    name = "driver"
    params_type = DriverParams
    params: DriverParams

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
