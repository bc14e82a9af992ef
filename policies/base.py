"""The policy interface: per decision step, a warning flag and a brake demand.

A policy sees the ground truth (for its threat test and release rule) and the anticipator's latest probability
(``None`` on decision steps without a new anticipator frame, when the anticipator runs at a lower rate). It returns
a :class:`Decision`; the runner sends ``brake_demand_ms2`` to the environment, whose brake actuator applies the
policy's ``latency_s`` and ``jerk_ms3`` and the surface's friction cap.

Braking policies share one life cycle: *engage* when their trigger fires, shape the demand over the time since
engagement, and *release* once the warning is down and the threat is gone (no in-path lead that is closing).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

from envs.brake import BrakeConfig
from envs.truth import EpisodeInfo, StepTruth
from model.anticipator import OperatingPoint
from policies.params import BrakingParams, WarningParams
from policies.warning import WarningLogic


@dataclass(frozen=True)
class Decision:
    """What a policy decided at one decision step.

    :param warning: warning active
    :param brake_demand_ms2: requested deceleration [m/s², >= 0]; 0 leaves the ego to its nominal driver
    """

    warning: bool
    brake_demand_ms2: float = 0.0


def resolve(params: WarningParams, point: OperatingPoint) -> OperatingPoint:
    """The operating point in force: the policy's warning keys where set, ``point``'s elsewhere."""
    pick = lambda mine, theirs: theirs if mine is None else mine  # noqa: E731
    return OperatingPoint(float(pick(params.threshold, point.threshold)), int(pick(params.k, point.k)),
                          int(pick(params.n, point.n)), float(pick(params.hold_s, point.hold_s)))


def threat_present(truth: StepTruth) -> bool:
    """An in-path lead is closing (finite TTC) and contact has not happened."""
    return truth.lead_id is not None and math.isfinite(truth.ttc_s) and not truth.collided


class Policy(ABC):
    """Warning and braking policy.

    :attr name: spec name
    :attr params: the validated parameters
    :attr warning: the warning logic (built at :meth:`reset`, when the anticipator's threshold is known)
    """

    name: str = "policy"
    params_type: type[WarningParams] = WarningParams

    def __init__(self, params: WarningParams, source: str = "--policy") -> None:
        self.params = params
        self.source = source
        self.brake_config()  # the actuator keys: checked by BrakeConfig, now, so bad specs fail before any episode
        # The warning keys likewise, by the warning logic (on a plain operating point).
        point = resolve(params, OperatingPoint(0.5, params.k or 1, max(params.n or 1, params.k or 1), 0.0))
        self.warning = WarningLogic(point.threshold, point.k, point.n, point.hold_s, source)

    @property
    def latency_s(self) -> float:
        """Brake actuator dead time [s] the environment should apply (0 for policies that never brake)."""
        return self.params.latency_s if isinstance(self.params, BrakingParams) else 0.0

    @property
    def jerk_ms3(self) -> float:
        """Brake actuator jerk limit [m/s³] the environment should apply."""
        return self.params.jerk_ms3 if isinstance(self.params, BrakingParams) else math.inf

    def brake_config(self) -> BrakeConfig:
        """The brake actuator this policy's runs use (its ``latency_s`` and ``jerk_ms3``)."""
        return BrakeConfig(latency_s=self.latency_s, jerk_ms3=self.jerk_ms3)

    def check_anticipator(self, spec: str) -> None:
        """Refuse (:class:`InputError`) an anticipator spec this policy cannot run with; any, by default (a
        learned policy accepts only the one it was trained with)."""
        return None

    def record(self) -> dict[str, Any] | None:
        """What a run's results record of the policy beyond its spec (a learned policy's card), or None."""
        return None

    def reset(self, episode: EpisodeInfo, anticipator: OperatingPoint | float) -> None:
        """Start an episode; each warning key is the policy's override or else the anticipator's operating point
        (a bare number is a threshold with a plain warning)."""
        point = anticipator if isinstance(anticipator, OperatingPoint) else OperatingPoint(float(anticipator))
        p = resolve(self.params, point)
        self.warning = WarningLogic(p.threshold, p.k, p.n, p.hold_s, self.source)
        self.episode = episode

    @abstractmethod
    def step(self, truth: StepTruth, probability: float | None) -> Decision:
        """Decide for this decision step."""


class BrakingPolicy(Policy):
    """Engage on the warning, shape the demand over the time since engagement, release when safe again."""

    params_type = BrakingParams
    params: BrakingParams

    def reset(self, episode: EpisodeInfo, anticipator: OperatingPoint | float) -> None:
        super().reset(episode, anticipator)
        self._engaged_s: float | None = None

    def warning_active(self, truth: StepTruth, probability: float | None) -> bool:
        """Update and return the warning state (overridden by policies with their own trigger)."""
        return self.warning.update(truth.time_s, probability)

    def should_engage(self, truth: StepTruth, warning: bool) -> bool:
        """Whether braking starts now (not yet engaged)."""
        return warning

    @abstractmethod
    def demand(self, since_s: float) -> float:
        """Brake demand [m/s²] ``since_s`` seconds after engagement."""

    def step(self, truth: StepTruth, probability: float | None) -> Decision:
        warning = self.warning_active(truth, probability)
        if self._engaged_s is None and self.should_engage(truth, warning):
            self._engaged_s = truth.time_s
        elif self._engaged_s is not None and not warning and not threat_present(truth):
            self._engaged_s = None
        demand = 0.0 if self._engaged_s is None else self.demand(truth.time_s - self._engaged_s)
        return Decision(warning=warning, brake_demand_ms2=demand)
