"""Alert backends: who writes the message and proposes the recommendations.

* ``template`` (default): deterministic, offline — :mod:`testbed.alerts.compose`.
* ``llm``: any OpenAI-compatible chat-completions endpoint (``URL``, model name), stdlib ``urllib`` only. The
  reply must be a JSON object ``{"message": str, "recommendations": [ACTION | {"action", "target_speed_ms"}]}``
  within the urgency's word budget. A timeout, an HTTP or connection error, or malformed output raises
  :class:`BackendFailure`; the alert builder then falls back to ``template`` and records the reason.
"""

from __future__ import annotations

import json
import math
import os
import socket
import urllib.error
import urllib.request
from dataclasses import dataclass

from envs.errors import InputError
from testbed.alerts.compose import MAX_WORDS, compose_message, recommend, word_count
from testbed.alerts.legality import ACTIONS, Recommendation, RoadContext
from testbed.alerts.risk import RiskAssessment


class BackendFailure(Exception):
    """The backend gave no usable proposal; ``str(err)`` is the reason recorded with the alert."""


@dataclass(frozen=True)
class Proposal:
    """A backend's message and recommendations, before the legality check."""

    message: str
    recommendations: tuple[Recommendation, ...]
    backend: str


class TemplateBackend:
    """Deterministic wording and recommendations from the risk assessment alone."""

    name = "template"

    def propose(self, risk: RiskAssessment, ctx: RoadContext) -> Proposal:
        recs = tuple(recommend(risk))
        return Proposal(compose_message(risk, recs), recs, self.name)


SYSTEM_PROMPT = """You write in-vehicle accident alerts for a driver, in three stages.
Stage 1, risk assessment: you are given the urgency level, the accident probability, the time to collision and
the agents in view (type, side, lane offset, distance, closing speed) and the most likely accident class.
Stage 2, human compatibility: match tone and length to the urgency. low: a friendly reminder; medium: a calm
caution; high: a short direct instruction; critical: an imperative of a few words. At most {budget} words.
Give concrete recommendations chosen only from: {actions}.
Stage 3, legality: never advise breaking traffic law (no speeding, no lane change across a solid line, no
stopping in a travel lane unless it avoids a collision, keep a two-second following time).
Reply with one JSON object only:
{{"message": "...", "recommendations": [{{"action": "...", "target_speed_ms": null}}]}}"""


def _finite(value: object) -> object:
    """Infinite numbers (no TTC, no lead) → None, so the scene is strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def _strip_fence(content: str) -> str:
    """A reply wrapped in a Markdown code fence (```json ... ```) → its inside; anything else unchanged."""
    text = content.strip()
    if text.startswith("```") and text.endswith("```") and "\n" in text:
        return text[text.index("\n") + 1: -3]
    return text


class LLMBackend:
    """An OpenAI-compatible chat-completions endpoint.

    :param url: endpoint base (``http://host:port/v1``) or the full ``.../chat/completions`` URL
    :param model: model name sent in the request
    :param timeout_s: socket timeout of the request [s]
    :param api_key_env: name of an environment variable holding a bearer token (never stored, never logged)
    """

    name = "llm"

    def __init__(self, url: str, model: str, *, timeout_s: float = 2.0, api_key_env: str | None = None) -> None:
        if not url.startswith(("http://", "https://")):
            raise InputError("must be an http:// or https:// URL", file="--alert-llm-url", field=url)
        if timeout_s <= 0:
            raise InputError(f"must be > 0 (got {timeout_s})", file="--alert-timeout")
        self.url = url if url.rstrip("/").endswith("/chat/completions") else url.rstrip("/") + "/chat/completions"
        self.model = model
        self.timeout_s = timeout_s
        self.api_key_env = api_key_env

    def request_body(self, risk: RiskAssessment, ctx: RoadContext) -> dict:
        """The chat-completions request for this risk (deterministic: temperature 0)."""
        scene = {"risk": _finite(risk.to_dict()), "road": {"speed_limit_ms": ctx.speed_limit_ms, "ego_lane_id": ctx.ego_lane_id,
                                                   "lanes_count": ctx.lanes_count, "left_line": ctx.left_line,
                                                   "right_line": ctx.right_line}}
        return {
            "model": self.model,
            "temperature": 0,
            "response_format": {"type": "json_object"},
            "messages": [
                {"role": "system", "content": SYSTEM_PROMPT.format(budget=MAX_WORDS[risk.urgency],
                                                                   actions=", ".join(ACTIONS))},
                {"role": "user", "content": json.dumps(scene, sort_keys=True, allow_nan=False)},
            ],
        }

    def propose(self, risk: RiskAssessment, ctx: RoadContext) -> Proposal:
        headers = {"Content-Type": "application/json"}
        if self.api_key_env and os.environ.get(self.api_key_env):
            headers["Authorization"] = f"Bearer {os.environ[self.api_key_env]}"
        data = json.dumps(self.request_body(risk, ctx)).encode()
        req = urllib.request.Request(self.url, data=data, headers=headers, method="POST")
        try:
            with urllib.request.urlopen(req, timeout=self.timeout_s) as resp:
                raw = resp.read()
        except urllib.error.HTTPError as err:
            raise BackendFailure(f"HTTP {err.code}") from None
        except (TimeoutError, socket.timeout):
            raise BackendFailure(f"timeout after {self.timeout_s:g} s") from None
        except urllib.error.URLError as err:
            if isinstance(err.reason, (TimeoutError, socket.timeout)):
                raise BackendFailure(f"timeout after {self.timeout_s:g} s") from None
            raise BackendFailure(f"connection failed: {err.reason}") from None
        return self.parse(raw, risk)

    def parse(self, raw: bytes, risk: RiskAssessment) -> Proposal:
        """Validate a chat-completions reply body. :raises BackendFailure: ``malformed output: ...``"""
        try:
            body = json.loads(raw)
            content = _strip_fence(body["choices"][0]["message"]["content"])
            reply = json.loads(content)
        except (ValueError, KeyError, IndexError, TypeError) as err:
            raise BackendFailure(f"malformed output: {type(err).__name__}") from None
        if not isinstance(reply, dict) or not isinstance(reply.get("message"), str) or not reply["message"].strip():
            raise BackendFailure("malformed output: no 'message' string")
        items = reply.get("recommendations")
        if not isinstance(items, list):
            raise BackendFailure("malformed output: 'recommendations' is not a list")
        recs = []
        for item in items:
            action = item.get("action") if isinstance(item, dict) else item
            if action not in ACTIONS:
                raise BackendFailure(f"malformed output: unknown action {action!r}")
            target = item.get("target_speed_ms") if isinstance(item, dict) else None
            if target is not None and not isinstance(target, (int, float)):
                raise BackendFailure("malformed output: target_speed_ms is not a number")
            recs.append(Recommendation(action, None if target is None else float(target)))
        message = reply["message"].strip()
        words, budget = word_count(message), MAX_WORDS[risk.urgency]
        if words > budget:
            raise BackendFailure(f"malformed output: {words} words, budget at {risk.urgency} urgency is {budget}")
        return Proposal(message, tuple(recs), self.name)
