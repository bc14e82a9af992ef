"""Stage 1 of an alert: risk assessment.

An urgency level from the anticipator's probability, the time to collision and the agents in view (their type,
lane, distance and closing speed), and the most likely accident class: the collision type the geometry of the
most threatening agent points to, or, when the text bank scores several accident classes, the best-scoring one.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Literal

from envs.truth import StepTruth, VehicleState
from model.reports.geometry import approach_axis, body_gaps, collision_type, to_body

Urgency = Literal["low", "medium", "high", "critical"]
Side = Literal["ahead", "behind", "left", "right"]
"""Where another road user is, seen from the ego."""
URGENCIES: tuple[str, ...] = ("low", "medium", "high", "critical")

VIEW_RANGE_M = 80.0  # agents farther than this (centre to centre) are not "in view" [m]
BEHIND_M = 10.0  # agents more than this behind the ego's centre are out of the forward view [m]
AHEAD_DEG = 20.0  # an agent on another road within this bearing of the ego's heading is ahead [deg]
# Urgency by time to collision [s]: below each bound the level is at least that one.
TTC_BOUNDS_S: tuple[tuple[float, str], ...] = ((1.5, "critical"), (3.0, "high"), (5.0, "medium"))
HIGH_PROBABILITY = 0.9  # P(accident) at or above this: at least high
CROWD_RADIUS_M = 15.0  # three or more agents this close leave little room to evade: one level up [m]
CROWD_COUNT = 3
VULNERABLE_OR_HEAVY = ("motorcycle", "truck", "pedestrian", "cyclist")  # a primary one within 20 m: one level up
VULNERABLE_RADIUS_M = 20.0


@dataclass(frozen=True)
class AgentView:
    """One agent in view, relative to the ego.

    :param actor_id: the actor's id (the archive hashes it)
    :param kind: vehicle class
    :param side: ``ahead``/``behind`` in the ego lane, else ``left``/``right``
    :param lane_offset: its lane minus the ego lane (negative = to the left); None on another road segment
    :param distance_m: body-to-body distance [m] (0 when touching)
    :param closing_speed_ms: rate at which the centre distance shrinks [m/s] (negative = opening)
    :param ttc_s: distance over closing speed [s]; inf when not closing
    """

    actor_id: str
    kind: str
    side: Side
    lane_offset: int | None
    distance_m: float
    closing_speed_ms: float
    ttc_s: float


@dataclass(frozen=True)
class RiskAssessment:
    """Stage-1 output: what the alert is about.

    :param urgency: low, medium, high or critical
    :param probability: the anticipator's P(accident)
    :param ttc_s: lowest time to collision over the ego's lead and the agents in view [s]
    :param agents: agents in view, most threatening first
    :param accident_class: most likely accident class (a collision type, or a text-bank class name)
    :param ego_speed_ms: ego speed [m/s]
    :param reasons: why the level is what it is, in order of application
    """

    urgency: str
    probability: float
    ttc_s: float
    agents: tuple[AgentView, ...]
    accident_class: str | None
    ego_speed_ms: float
    reasons: tuple[str, ...]

    @property
    def primary(self) -> AgentView | None:
        """The most threatening agent, if any is in view."""
        return self.agents[0] if self.agents else None

    def to_dict(self) -> dict:
        d = asdict(self)
        d["agents"] = [asdict(a) for a in self.agents]
        return d


def view_agent(ego: VehicleState, other: VehicleState, *, always: bool = False) -> AgentView | None:
    """The agent as seen from the ego, or None when it is out of view (``always``: the in-path lead, kept at
    any range)."""
    u, v = to_body(ego, other.x_m, other.y_m)
    dx, dy = other.x_m - ego.x_m, other.y_m - ego.y_m
    centre = math.hypot(dx, dy)
    if not always and (centre > VIEW_RANGE_M or u < -BEHIND_M):
        return None
    gap_u, gap_v = body_gaps(ego, other)
    distance = max(gap_u, gap_v, 0.0)
    (evx, evy), (ovx, ovy) = ego.velocity_ms, other.velocity_ms
    closing = -((ovx - evx) * dx + (ovy - evy) * dy) / centre if centre > 1e-9 else 0.0
    if other.lane_index[:2] == ego.lane_index[:2]:  # same road segment: lanes tell the side
        lanes_apart = other.lane_id - ego.lane_id
        offset: int | None = lanes_apart
        side: Side = ("ahead" if u >= 0 else "behind") if lanes_apart == 0 else ("left" if lanes_apart < 0 else "right")
    else:  # another road (a crossing or merging one): the bearing tells the side
        offset = None
        bearing = math.degrees(math.atan2(v, u))
        side = "ahead" if abs(bearing) <= AHEAD_DEG else "behind" if abs(bearing) >= 180 - AHEAD_DEG else (
            "right" if bearing > 0 else "left")
    ttc = distance / closing if closing > 1e-6 else math.inf
    return AgentView(other.actor_id, other.kind, side, offset, round(distance, 3), round(closing, 3),
                     round(ttc, 3) if math.isfinite(ttc) else math.inf)


def _level_at_least(level: str, floor: str) -> str:
    return URGENCIES[max(URGENCIES.index(level), URGENCIES.index(floor))]


def assess(truth: StepTruth, probability: float, *, class_scores: dict[str, float] | None = None) -> RiskAssessment:
    """Stage 1: urgency and accident class of a warning at this step.

    Levels: ``low`` for any warning; at least ``medium``/``high``/``critical`` below 5/3/1.5 s TTC; at least
    ``high`` at P ≥ 0.9; one level up when ≥ 3 agents are within 15 m, or when the most threatening agent is a
    motorcycle or truck within 20 m.

    :param class_scores: text-bank similarity per accident class, when the model exposes it
    """
    agents = [a for a in (view_agent(truth.ego, o, always=o.actor_id == truth.lead_id) for o in truth.actors)
              if a is not None]
    agents.sort(key=lambda a: (a.ttc_s, a.distance_m))
    ttc = min([truth.ttc_s] + [a.ttc_s for a in agents])
    level, reasons = "low", ["warning issued"]
    for bound, name in TTC_BOUNDS_S:
        if ttc < bound:
            level = _level_at_least(level, name)
            reasons.append(f"TTC {ttc:.1f} s < {bound} s")
            break
    if probability >= HIGH_PROBABILITY:
        level = _level_at_least(level, "high")
        reasons.append(f"P {probability:.2f} >= {HIGH_PROBABILITY}")
    crowd = sum(a.distance_m < CROWD_RADIUS_M for a in agents)
    primary = agents[0] if agents else None
    escalate = None
    if crowd >= CROWD_COUNT:
        escalate = f"{crowd} agents within {CROWD_RADIUS_M:.0f} m"
    elif primary is not None and primary.kind in VULNERABLE_OR_HEAVY and primary.distance_m < VULNERABLE_RADIUS_M:
        escalate = f"{primary.kind} within {VULNERABLE_RADIUS_M:.0f} m"
    if escalate:
        level = URGENCIES[min(URGENCIES.index(level) + 1, len(URGENCIES) - 1)]
        reasons.append(escalate)
    if class_scores:
        accident_class = max(sorted(class_scores), key=lambda k: class_scores[k])
    elif primary is not None:
        other = truth.actor(primary.actor_id)
        accident_class = collision_type(truth.ego, other, approach_axis(truth.ego, other))
    else:
        accident_class = None
    return RiskAssessment(level, round(float(probability), 4), ttc, tuple(agents), accident_class,
                          round(truth.ego.speed_ms, 3), tuple(reasons))
