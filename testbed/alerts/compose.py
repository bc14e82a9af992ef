"""Stage 2 of an alert: human compatibility — tone, length and concrete recommendations by urgency.

From a friendly reminder at ``low`` urgency to a short imperative at ``critical``: the template backend picks
the recommendations here, and every backend's message is held to the word budget of its urgency
(:data:`MAX_WORDS`). Messages are written from the final (legal) recommendations, so the words never advise
what the legality check removed.
"""

from __future__ import annotations

from collections.abc import Sequence

from testbed.alerts.legality import Recommendation
from testbed.alerts.risk import AgentView, RiskAssessment

MAX_WORDS: dict[str, int] = {"low": 36, "medium": 24, "high": 14, "critical": 6}
FREE_LANE_M = 30.0  # an adjacent lane with no agent this close counts as free for an evasive lane change [m]

_WATCH = {"ahead": "watch_ahead", "behind": "watch_behind", "left": "watch_left", "right": "watch_right"}
_IMPERATIVE = {
    "brake": "brake", "slow_down": "slow down", "keep_distance": "keep your distance",
    "maintain_speed": "hold your speed", "accelerate": "speed up", "change_lane_left": "move into the left lane",
    "change_lane_right": "move into the right lane", "stop_in_lane": "stop",
    "watch_left": "watch the {kind} on the left", "watch_right": "watch the {kind} on the right",
    "watch_ahead": "watch the {kind} ahead", "watch_behind": "watch the {kind} behind",
}
_SHORT = {
    "brake": "brake", "slow_down": "slow down", "keep_distance": "keep distance", "maintain_speed": "hold speed",
    "accelerate": "speed up", "change_lane_left": "move left", "change_lane_right": "move right",
    "stop_in_lane": "stop", "watch_left": "watch left", "watch_right": "watch right", "watch_ahead": "watch ahead",
    "watch_behind": "watch behind",
}
_GERUND = {
    "brake": "braking", "slow_down": "easing off", "keep_distance": "leaving more room",
    "maintain_speed": "holding your speed", "accelerate": "speeding up",
    "change_lane_left": "moving into the left lane", "change_lane_right": "moving into the right lane",
    "stop_in_lane": "stopping", "watch_left": "keeping an eye on the {kind} on the left",
    "watch_right": "keeping an eye on the {kind} on the right", "watch_ahead": "keeping an eye on the {kind} ahead",
    "watch_behind": "keeping an eye on the {kind} behind",
}
_WHERE = {"ahead": "ahead", "behind": "behind you", "left": "on your left", "right": "on your right"}


def _lane_free(agents: Sequence[AgentView], offset: int) -> bool:
    return not any(a.lane_offset == offset and a.distance_m < FREE_LANE_M for a in agents)


def recommend(risk: RiskAssessment) -> list[Recommendation]:
    """The template backend's recommendations for an assessed risk (before the legality check)."""
    p = risk.primary
    side = p.side if p else "ahead"
    watch = Recommendation(_WATCH[side])
    ahead = side == "ahead"
    if risk.urgency == "critical":
        recs = [Recommendation("brake")] + ([] if ahead else [watch])
    elif risk.urgency == "high":
        recs = [Recommendation("brake"), Recommendation("keep_distance") if ahead else watch]
        if ahead and _lane_free(risk.agents, -1):
            recs.append(Recommendation("change_lane_left"))
    elif risk.urgency == "medium":
        recs = [Recommendation("slow_down"), Recommendation("keep_distance") if ahead else watch]
    else:
        recs = [Recommendation("keep_distance")] + ([] if ahead else [watch])
    return recs


def _join(parts: list[str]) -> str:
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]


def compose_message(risk: RiskAssessment, recommendations: Sequence[Recommendation]) -> str:
    """The alert text for the urgency and the final recommendations (within :data:`MAX_WORDS`)."""
    p = risk.primary
    kind = p.kind if p else "traffic"
    where = _WHERE[p.side] if p else "ahead"
    actions = [r.action for r in recommendations]
    if risk.urgency == "critical":
        first = _IMPERATIVE[actions[0]].format(kind=kind).upper() if actions else "CAUTION"
        return f"{first} NOW! {kind.capitalize()} {where}."
    if risk.urgency == "high":
        do = _join([_SHORT[a] for a in actions]) if actions else "take care"
        return f"{do[0].upper()}{do[1:]} — {kind} {where} closing fast."
    if risk.urgency == "medium":
        do = _join([_IMPERATIVE[a].format(kind=kind) for a in actions]) if actions else "stay alert"
        dist = f", {p.distance_m:.0f} m" if p else ""
        return f"Caution: {kind} {where}{dist}. {do[0].upper()}{do[1:]}."
    do = _join([_GERUND[a].format(kind=kind) for a in actions]) if actions else "staying attentive"
    dist = f" {p.distance_m:.0f} m away" if p else ""
    return f"Friendly reminder: there is a {kind} {where}{dist}. Consider {do}."


def word_count(text: str) -> int:
    """Words of a message (whitespace-separated tokens that contain a letter or digit)."""
    return sum(any(ch.isalnum() for ch in tok) for tok in text.split())
