"""The alert pipeline: risk assessment → backend proposal (human compatibility) → legality verification."""

from __future__ import annotations

import math

from envs.errors import InputError
from envs.truth import EpisodeInfo, StepTruth
from testbed.alerts.backends import BackendFailure, LLMBackend, Proposal, TemplateBackend
from testbed.alerts.compose import compose_message
from testbed.alerts.legality import LineType, Recommendation, RoadContext, RuleBase
from testbed.alerts.risk import assess


def road_context(truth: StepTruth, episode: EpisodeInfo, rules: RuleBase, road: dict | None = None) -> RoadContext:
    """The ego's legal situation.

    Limit and lane count from ``road`` (what the caller knows of the scenario's road: ``speed_limit_ms``,
    ``lanes_count``, ``solid_lane_lines``), else the episode's params under the same keys, else the rule base's
    default limit. The carriageway's outer edges are solid lines, inner lane lines dashed unless
    ``solid_lane_lines`` is true; an unknown lane count leaves the right edge unknown (no lane change to the right
    can then be verified).
    """
    params = {**(episode.params or {}), **(road or {})}
    lanes = params.get("lanes_count")
    lane = truth.ego.lane_id
    inner: LineType = "solid" if params.get("solid_lane_lines") else "dashed"
    left: LineType = "solid" if lane == 0 else inner
    right: LineType
    if lanes is None:
        right = "unknown"
    else:
        right = "solid" if lane >= int(lanes) - 1 else inner
    return RoadContext(
        ego_speed_ms=truth.ego.speed_ms,
        speed_limit_ms=float(params.get("speed_limit_ms", rules.speed_limit_ms)),
        ego_lane_id=lane,
        lanes_count=None if lanes is None else int(lanes),
        left_line=left,
        right_line=right,
        gap_m=truth.gap_m,
        ttc_s=truth.ttc_s,
    )


def _finite(x: float) -> float | None:
    return round(x, 3) if math.isfinite(x) else None


class AlertBuilder:
    """Builds alert dicts in the paper's three stages.

    :param rules: the legality rule base
    :param backend: ``TemplateBackend()`` or an ``LLMBackend``
    """

    def __init__(self, rules: RuleBase, backend: TemplateBackend | LLMBackend | None = None) -> None:
        self.rules = rules
        self.backend = backend or TemplateBackend()
        self._template = TemplateBackend()

    def build(self, truth: StepTruth, episode: EpisodeInfo, probability: float,
              class_scores: dict[str, float] | None = None, road: dict | None = None) -> dict:
        """One alert for a warning at ``truth`` (JSON-ready dict: stages, legality record, backend, fallback).

        :param road: what is known of the scenario's road (see :func:`road_context`)
        """
        risk = assess(truth, probability, class_scores=class_scores)
        ctx = road_context(truth, episode, self.rules, road)
        fallback = None
        try:
            proposal = self.backend.propose(risk, ctx)
        except BackendFailure as err:
            fallback = str(err)
            proposal = self._template.propose(risk, ctx)
        structured = [r.action for r in proposal.recommendations]
        mentioned = [Recommendation(a) for a in self.rules.mentioned_actions(proposal.message) if a not in structured]
        legality = self.rules.verify(list(proposal.recommendations) + mentioned, ctx)
        rewritten = proposal.backend != "template" and not legality.passed
        message = proposal.message if proposal.backend != "template" and not rewritten else compose_message(
            risk, legality.recommendations)
        return {
            "step": truth.step,
            "time_s": round(truth.time_s, 3),
            "urgency": risk.urgency,
            "probability": risk.probability,
            "ttc_s": _finite(risk.ttc_s),
            "accident_class": risk.accident_class,
            "reasons": list(risk.reasons),
            "agents": [
                {"actor_id": a.actor_id, "kind": a.kind, "side": a.side, "lane_offset": a.lane_offset,
                 "distance_m": a.distance_m, "closing_speed_ms": a.closing_speed_ms, "ttc_s": _finite(a.ttc_s)}
                for a in risk.agents
            ],
            "message": message,
            "recommendations": [
                {"action": r.action, "target_speed_ms": r.target_speed_ms} for r in legality.recommendations
            ],
            "proposed": [{"action": r.action, "target_speed_ms": r.target_speed_ms}
                         for r in list(proposal.recommendations) + mentioned],
            "legality": {**legality.to_dict(), "rule_base": self.rules.name, "message_rewritten": rewritten},
            "backend": proposal.backend,
            "fallback_reason": fallback,
        }


def make_backend(kind: str = "template", *, url: str | None = None, model: str | None = None,
                 timeout_s: float = 2.0, api_key_env: str | None = None) -> TemplateBackend | LLMBackend:
    """Backend from CLI options (``--alerts template|llm``)."""
    if kind == "template":
        return TemplateBackend()
    if kind == "llm":
        if not url or not model:
            raise InputError("the llm backend needs --alert-llm-url and --alert-llm-model", file="--alerts")
        return LLMBackend(url, model, timeout_s=timeout_s, api_key_env=api_key_env)
    raise InputError(f"unknown alert backend {kind!r}; expected template or llm", file="--alerts")


__all__ = ["AlertBuilder", "Proposal", "make_backend", "road_context"]
