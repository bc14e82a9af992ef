"""The reference policies: ``none``, ``ttc-aeb``, ``warning-aeb`` and ``staged``.

``none`` never brakes but still runs the warning logic, so warning-only (FCW) metrics are scored. ``ttc-aeb`` is
the reference AEB on perfect state: its trigger is the ground-truth TTC, not the anticipator, and its braking
decision is recorded as its warning so lead times compare across policies.
"""

from __future__ import annotations

from envs.truth import StepTruth
from model.anticipator import OperatingPoint
from policies.base import BrakingPolicy, Decision, Policy
from policies.params import StagedParams, TTCAEBParams, WarningParams

_EPS_S = 1e-9


class NonePolicy(Policy):
    """No intervention: warnings are raised and logged, the brake demand is always 0."""

    name = "none"
    params_type = WarningParams

    def step(self, truth: StepTruth, probability: float | None) -> Decision:
        return Decision(warning=self.warning.update(truth.time_s, probability))


class WarningAEB(BrakingPolicy):
    """Full braking ``decel_ms2`` from the first step of the warning until released."""

    name = "warning-aeb"

    def demand(self, since_s: float) -> float:
        return self.params.decel_ms2


class TTCAEB(WarningAEB):
    """Reference AEB on perfect state: full braking when ground-truth ``ttc_s <= ttc_s``.

    The k-of-n and latch keys apply to the TTC test, evaluated every decision step; the anticipator is ignored.
    """

    name = "ttc-aeb"
    params_type = TTCAEBParams
    params: TTCAEBParams

    def reset(self, episode, anticipator) -> None:  # the TTC test is binary: threshold 0.5, the anticipator ignored
        super().reset(episode, OperatingPoint(0.5))

    def warning_active(self, truth: StepTruth, probability: float | None) -> bool:
        frame = 1.0 if truth.ttc_s <= self.params.ttc_s and not truth.collided else 0.0
        return self.warning.update(truth.time_s, frame)


class Staged(BrakingPolicy):
    """Warning first, partial braking ``decel1_ms2`` after ``t1_s``, full braking after ``t2_s``.

    Engagement starts at the warning, so the stages count from its onset; the release rule is the shared one.
    """

    name = "staged"
    params_type = StagedParams
    params: StagedParams

    def demand(self, since_s: float) -> float:
        p = self.params
        if since_s < p.t1_s - _EPS_S:
            return 0.0
        if since_s < p.t2_s - _EPS_S:
            return p.decel1_ms2
        return p.decel_ms2
