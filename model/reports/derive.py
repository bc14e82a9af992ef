"""Reports derived from simulator ground truth: a baseline collision becomes an accident report, a safe
rollout a non-accident report.

Everything is read from the trajectory (the episode's list of :class:`envs.truth.StepTruth`), its
:class:`envs.truth.EpisodeInfo` and, when given, the scenario's scripted actor events; nothing from highway-env.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from envs.truth import EpisodeInfo, StepTruth, VehicleState
from model.reports.geometry import analyse_contact, approach_axis, collision_type, to_body, wrap_angle
from model.reports.narrative import narrate
from model.reports.schema import Party, Report

# Curb masses [kg] by kind, for the momentum split of the impact. Obstacles do not move: they take no Δv.
MASS_KG: dict[str, float] = {"ego": 1500.0, "car": 1500.0, "truck": 12000.0, "motorcycle": 250.0, "obstacle": math.inf,
                             "pedestrian": 75.0, "cyclist": 95.0}

# Upper Δv bounds [m/s] of the severity bands (3, 15 and 30 km/h): below 3 km/h a touch leaves no damage;
# injury risk rises steeply past 30 km/h (the NASS-CDS Δv bands used in crash-severity studies).
SEVERITY_DV_MS: tuple[tuple[float, str], ...] = ((3 / 3.6, "none"), (15 / 3.6, "minor"), (30 / 3.6, "moderate"))

MOVEMENT_WINDOW_S = 2.0  # movements preceding collision are read over the last 2 s
STOPPED_MS = 0.5  # slower than this throughout the window: stopped [m/s]
STOP_AND_GO_MS = 5.0  # a vehicle seen at this speed or more that later stops: stop & go traffic [m/s]
SLOWING_MS2 = -1.0  # mean acceleration below this over the window: slowing/stopping [m/s²]
LANE_CHANGE_M = 1.5  # lateral travel beyond this (or a lane-id change) in the window: changing lanes [m]
MERGE_M = 0.5  # a road-segment change with at least this much travel across the heading: merging [m]
TURN_RAD = math.radians(30.0)  # heading change beyond this in the window: a turn (positive = to the right)

# Scripted-event actions of a scenario → OL 316 movement preceding collision.
EVENT_MOVEMENTS: dict[str, str] = {
    "change_lane": "changing_lanes",
    "lane_change": "changing_lanes",
    "cut_in": "changing_lanes",
    "cut_out": "changing_lanes",
    "merge": "merging",
    "brake": "slowing_stopping",
    "decelerate": "slowing_stopping",
    "stop": "stopped",
    "cross": "entering_traffic",
    "turn_left": "making_left_turn",
    "turn_right": "making_right_turn",
    "reverse": "backing",
}


@dataclass(frozen=True)
class ActorEvent:
    """A scripted action of one actor (from the scenario), used to name its movement preceding collision.

    :param actor_id: the actor's id
    :param time_s: when the action starts [s]
    :param action: the scenario's action name (``lane_change``, ``cut_in``, ``brake``, ``stop``, ...)
    """

    actor_id: str
    time_s: float
    action: str


def severity_from_delta_v(delta_v_ms: float) -> str:
    """OL 316 damage severity of a body whose velocity changed by ``delta_v_ms`` [m/s] over the impact."""
    for bound, name in SEVERITY_DV_MS:
        if delta_v_ms < bound:
            return name
    return "major"


def delta_v(impact_speed_ms: float, kind_self: str, kind_other: str) -> float:
    """Velocity change [m/s] of body ``self`` in a perfectly plastic impact at relative speed ``impact_speed_ms``.

    Momentum conservation gives ``Δv_self = m_other / (m_self + m_other) * v_rel``; a fixed object (infinite
    mass) takes the whole relative speed off the vehicle.
    """
    m_self, m_other = MASS_KG.get(kind_self, 1500.0), MASS_KG.get(kind_other, 1500.0)
    if math.isinf(m_other):
        return impact_speed_ms
    if math.isinf(m_self):
        return 0.0
    return impact_speed_ms * m_other / (m_self + m_other)


CROSSING_RAD = math.radians(30.0)
"""A pedestrian or cyclist heading at least this far off the road's direction is crossing it."""


def _party_kind(kind: str) -> str:
    """OL 316 party type of one of our actor kinds (a cyclist is a bicyclist party: ``bicycle``)."""
    return {"ego": "car", "obstacle": "object", "cyclist": "bicycle"}.get(kind, kind)


def _vru_movement(track: Sequence[VehicleState]) -> str:
    """Movement of a pedestrian or cyclist: stopped, crossing (heading >= 30° off the road's x direction), else
    walking along (a pedestrian) or riding (a cyclist)."""
    if all(s.speed_ms < STOPPED_MS for s in track):
        return "stopped"
    if abs(math.sin(track[-1].heading_rad)) >= math.sin(CROSSING_RAD):
        return "crossing"
    return "walking_along" if track[-1].kind == "pedestrian" else "riding"


def movement(track: Sequence[VehicleState], times_s: Sequence[float], events: Sequence[ActorEvent] = ()) -> str:
    """Movement of one road user over a window of its states (oldest first).

    A scripted event inside the window names it (the scenario says what the actor did); otherwise the
    kinematics, in this order: stopped; making a left/right turn (heading change ≥ 30°); merging (road segment
    changed with ≥ 0.5 m travel across the initial heading); changing lanes (lane id changed within a segment,
    or ≥ 1.5 m travel across the heading); slowing/stopping (mean acceleration below −1 m/s²); else proceeding
    straight.
    """
    start, end = times_s[0], times_s[-1]
    for event in sorted(events, key=lambda e: e.time_s, reverse=True):
        if start - MOVEMENT_WINDOW_S <= event.time_s <= end and event.action in EVENT_MOVEMENTS:
            return EVENT_MOVEMENTS[event.action]
    if track[0].kind == "obstacle":
        return "parked"
    if track[0].kind in ("pedestrian", "cyclist"):
        return _vru_movement(track)
    if all(s.speed_ms < STOPPED_MS for s in track):
        return "stopped"
    turn = wrap_angle(track[-1].heading_rad - track[0].heading_rad)
    if abs(turn) >= TURN_RAD:
        return "making_right_turn" if turn > 0 else "making_left_turn"
    across = [to_body(track[0], s.x_m, s.y_m)[1] for s in track]  # travel across the initial heading [m]
    lateral = max(across) - min(across)
    segment_changed = any(a.lane_index[:2] != b.lane_index[:2] for a, b in zip(track, track[1:]))
    if segment_changed and lateral >= MERGE_M:
        return "merging"
    lane_changed = any(a.lane_index[:2] == b.lane_index[:2] and a.lane_id != b.lane_id
                       for a, b in zip(track, track[1:]))
    if lane_changed or lateral >= LANE_CHANGE_M:
        return "changing_lanes"
    span = end - start
    if span > 0 and (track[-1].speed_ms - track[0].speed_ms) / span < SLOWING_MS2:
        return "slowing_stopping"
    return "proceeding_straight"


def _conditions(episode: EpisodeInfo) -> dict:
    c = episode.conditions
    return {
        "weather": {"clear": "clear", "rain": "raining", "fog": "fog_visibility", "snow": "snowing"}[c.weather],
        "lighting": {"day": "daylight", "dusk": "dusk_dawn", "night_lit": "dark_street_lights",
                     "night_unlit": "dark_no_street_lights"}[c.lighting],
        "roadway_surface": {"dry": "dry", "wet": "wet", "snow": "snowy_icy", "ice": "snowy_icy"}[c.surface],
    }


def _other_factors(episode: EpisodeInfo, truths: Sequence[StepTruth]) -> tuple[str, ...]:
    """OL 316 other associated factors: vision obscurement (fog, snow, unlit night), entering/leaving ramp (merge
    family), stop & go traffic (a vehicle that was moving at ≥ 5 m/s came to a stop)."""
    factors = []
    c = episode.conditions
    if c.weather in ("fog", "snow") or c.lighting == "night_unlit":
        factors.append("vision_obscurement")
    if episode.family == "merge":
        factors.append("entering_leaving_ramp")
    moving, stopped = set(), set()
    for t in truths:
        for a in t.actors:
            if a.kind != "obstacle":
                if a.speed_ms >= STOP_AND_GO_MS:
                    moving.add(a.actor_id)
                elif a.speed_ms < STOPPED_MS and a.actor_id in moving:
                    stopped.add(a.actor_id)
    if stopped:
        factors.append("stop_and_go_traffic")
    return tuple(factors) or ("none_apparent",)


def _road_conditions(truths: Sequence[StepTruth]) -> tuple[str, ...]:
    return ("obstruction",) if any(a.kind == "obstacle" for a in truths[0].actors) else ("usual",)


def _window(truths: Sequence[StepTruth], end: int) -> list[StepTruth]:
    t_end = truths[end].time_s
    return [t for t in truths[: end + 1] if t.time_s >= t_end - MOVEMENT_WINDOW_S]


def _events_of(events: Sequence[ActorEvent], actor_id: str) -> list[ActorEvent]:
    return [e for e in events if e.actor_id == actor_id]


def accident_report(truths: Sequence[StepTruth], episode: EpisodeInfo, events: Sequence[ActorEvent] = ()) -> Report:
    """The accident report of a trajectory that ends in a collision.

    Collision type and damage areas come from the bodies at the first step that records the collision (the
    approach axis from the step before it), severity from the ego's Δv, movements from the last 2 s.

    :raises ValueError: when no step records a collision
    """
    hit = next((i for i, t in enumerate(truths) if t.collision is not None), None)
    if hit is None:
        raise ValueError("trajectory has no collision")
    truth = truths[hit]
    collision = truth.collision
    assert collision is not None
    other = truth.actor(collision.actor_id)
    approach = None
    if hit > 0:
        prev = truths[hit - 1]
        try:
            approach = (prev.ego, prev.actor(collision.actor_id))
        except KeyError:
            approach = None
    contact = analyse_contact(truth.ego, other, approach=approach)
    window = _window(truths, hit)
    times = [t.time_s for t in window]
    ego_track = [t.ego for t in window]
    other_track = [t.actor(collision.actor_id) for t in window]
    dv = delta_v(collision.impact_speed_ms, truth.ego.kind, other.kind)
    parties = (
        Party(kind="car", movement=movement(ego_track, times, _events_of(events, "ego")),
              damage_area=contact.damage_a, speed_ms=collision.ego_speed_ms),
        Party(kind=_party_kind(other.kind), movement=movement(other_track, times, _events_of(events, other.actor_id)),
              damage_area=contact.damage_b, speed_ms=other.speed_ms),
    )
    fields = dict(
        kind="accident",
        source="simulator",
        **_conditions(episode),
        roadway_conditions=_road_conditions(truths),
        parties=parties,
        collision_type=contact.collision_type,
        severity=severity_from_delta_v(dv),
        other_factors=_other_factors(episode, truths[: hit + 1]),
        delta_v_ms=round(dv, 3),
        impact_speed_ms=round(collision.impact_speed_ms, 3),
        scenario_id=episode.scenario_id,
        seed=episode.seed,
        family=episode.family,
        time_s=round(collision.time_s, 3),
        location_m=(round(truth.ego.x_m, 2), round(truth.ego.y_m, 2)),
    )
    return Report(**fields, narrative=narrate(Report(**fields), facts=_facts(truths, hit)))


def non_accident_report(truths: Sequence[StepTruth], episode: EpisodeInfo, events: Sequence[ActorEvent] = ()) -> Report:
    """The non-accident report of a safe rollout: what the drivers did around the tightest moment.

    The tightest moment is the step of minimum TTC (minimum gap when nothing ever closed); movements are read
    over the 2 s before it, and the narrative states the closest gap, the lowest TTC and the hardest braking.

    :raises ValueError: when the trajectory does contain a collision
    """
    if any(t.collision is not None for t in truths):
        raise ValueError("trajectory has a collision; use accident_report")
    finite = [i for i, t in enumerate(truths) if math.isfinite(t.ttc_s)]
    key = (lambda i: truths[i].ttc_s) if finite else (lambda i: truths[i].gap_m)
    tight = min(finite or range(len(truths)), key=key)
    window = _window(truths, tight)
    times = [t.time_s for t in window]
    parties = [Party(kind="car", movement=movement([t.ego for t in window], times, _events_of(events, "ego")),
                     speed_ms=round(min(t.ego.speed_ms for t in truths), 3))]
    lead_id = truths[tight].lead_id
    if lead_id is not None:
        try:
            track = [t.actor(lead_id) for t in window]
        except KeyError:
            track = []
        if track:
            parties.append(Party(kind=_party_kind(track[-1].kind),
                                 movement=movement(track, times, _events_of(events, lead_id)),
                                 speed_ms=round(track[-1].speed_ms, 3)))
    fields = dict(
        kind="non_accident",
        source="simulator",
        **_conditions(episode),
        roadway_conditions=_road_conditions(truths),
        parties=tuple(parties),
        other_factors=_other_factors(episode, truths),
        scenario_id=episode.scenario_id,
        seed=episode.seed,
        family=episode.family,
        time_s=round(truths[tight].time_s, 3),
        location_m=(round(truths[tight].ego.x_m, 2), round(truths[tight].ego.y_m, 2)),
    )
    return Report(**fields, narrative=narrate(Report(**fields), facts=_facts(truths, tight)))


def _threat(truth: StepTruth) -> VehicleState | None:
    """The in-path lead, else the nearest actor not behind the ego (centre no more than a body length back)."""
    if truth.lead_id is not None:
        return truth.lead
    ahead = [a for a in truth.actors if to_body(truth.ego, a.x_m, a.y_m)[0] >= -truth.ego.length_m]
    return min(ahead, key=lambda a: math.hypot(a.x_m - truth.ego.x_m, a.y_m - truth.ego.y_m), default=None)


def predicted_report(truths: Sequence[StepTruth], episode: EpisodeInfo, step: int,
                     events: Sequence[ActorEvent] = ()) -> Report:
    """The accident anticipated at a warning at index ``step`` of the trajectory (``predicted=True``).

    The threat is the in-path lead (else the nearest actor ahead); the collision type is the one its geometry
    points to, the severity the one its current closing speed would cause without any braking.
    """
    truth = truths[step]
    other = _threat(truth)
    window = _window(truths, step)
    times = [t.time_s for t in window]
    parties = [Party(kind="car", movement=movement([t.ego for t in window], times, _events_of(events, "ego")),
                     speed_ms=round(truth.ego.speed_ms, 3))]
    fields: dict = {}
    if other is not None:
        (evx, evy), (ovx, ovy) = truth.ego.velocity_ms, other.velocity_ms
        closing = math.hypot(evx - ovx, evy - ovy)
        dv = delta_v(closing, truth.ego.kind, other.kind)
        track = []
        for t in window:
            try:
                track.append(t.actor(other.actor_id))
            except KeyError:
                track = []
                break
        parties.append(Party(kind=_party_kind(other.kind),
                             movement=movement(track, times[-len(track):], _events_of(events, other.actor_id))
                             if track else None, speed_ms=round(other.speed_ms, 3)))
        fields = dict(collision_type=collision_type(truth.ego, other, approach_axis(truth.ego, other)),
                      severity=severity_from_delta_v(dv), delta_v_ms=round(dv, 3), impact_speed_ms=round(closing, 3))
    base = dict(
        kind="accident", source="simulator", predicted=True, **_conditions(episode),
        roadway_conditions=_road_conditions(truths), parties=tuple(parties), **fields,
        other_factors=_other_factors(episode, truths[: step + 1]), scenario_id=episode.scenario_id, seed=episode.seed,
        family=episode.family, time_s=round(truth.time_s, 3),
        location_m=(round(truth.ego.x_m, 2), round(truth.ego.y_m, 2)),
    )
    return Report(**base, narrative=narrate(Report(**base), facts=_facts(truths, step)))


def report_from_trajectory(truths: Sequence[StepTruth], episode: EpisodeInfo,
                           events: Sequence[ActorEvent] = ()) -> Report:
    """Accident report when the trajectory collides, else the non-accident report."""
    if not truths:
        raise ValueError("empty trajectory")
    if any(t.collision is not None for t in truths):
        return accident_report(truths, episode, events)
    return non_accident_report(truths, episode, events)


def _facts(truths: Sequence[StepTruth], upto: int) -> dict:
    """Numbers the narrative quotes: closest gap [m], lowest TTC [s], hardest delivered braking [m/s²]."""
    head = truths[: upto + 1] if truths[upto].collision is not None else truths
    gaps = [t.gap_m for t in head if math.isfinite(t.gap_m)]
    ttcs = [t.ttc_s for t in head if math.isfinite(t.ttc_s)]
    return {
        "min_gap_m": min(gaps) if gaps else None,
        "min_ttc_s": min(ttcs) if ttcs else None,
        "max_brake_ms2": max((t.brake_decel_ms2 for t in head), default=0.0),
        "ego_speed_ms": truths[0].ego.speed_ms,
    }
