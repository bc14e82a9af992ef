"""Deterministic, varied narratives for reports derived from the simulator.

The paper's text branch learns from narratives, so a corpus of simulator reports must not be one template
with numbers swapped: every sentence has several phrasings, and which one is used is drawn from a generator
seeded by the report's own content (same report → same narrative, different reports → varied wording).
Narratives name parties by role ("the AV", "the truck"), never by id, so they carry no identifiers.
"""

from __future__ import annotations

import hashlib
import json
import random

from model.reports.schema import Report, label

_KIND_NOUN = {"car": "car", "truck": "truck", "motorcycle": "motorcycle", "bicycle": "bicyclist",
              "pedestrian": "pedestrian", "object": "obstacle", "unknown": "other vehicle"}

_MOVEMENT_PHRASE = {
    "stopped": "stopped",
    "proceeding_straight": "proceeding straight",
    "slowing_stopping": "slowing down",
    "changing_lanes": "changing lanes",
    "merging": "merging",
    "parked": "standing in the lane",
    "entering_traffic": "entering traffic",
    "making_left_turn": "making a left turn",
    "making_right_turn": "making a right turn",
    "backing": "backing up",
    "passing_other_vehicle": "passing another vehicle",
    "crossing": "crossing the road",
    "walking_along": "walking along the lane",
    "riding": "riding along the lane",
}

_COLLISION_PHRASE = {
    "rear_end": ["a rear-end collision", "a rear-end impact", "a collision from behind"],
    "side_swipe": ["a side-swipe", "a side-swipe contact", "a glancing side contact"],
    "broadside": ["a broadside collision", "a side-impact (broadside) collision", "a T-bone impact"],
    "head_on": ["a head-on collision", "a frontal head-on impact"],
    "hit_object": ["a collision with an object in the roadway", "an impact with a stationary object"],
    "vehicle_pedestrian": ["a collision with a pedestrian", "an impact with a pedestrian",
                           "a vehicle-pedestrian collision"],
}

_WEATHER_ADJ = {"clear": "clear", "cloudy": "cloudy", "raining": "rainy", "snowing": "snowy",
                "fog_visibility": "foggy", "wind": "windy", "other": "unsettled"}
_LIGHTING_PHRASE = {"daylight": "in daylight", "dusk_dawn": "at dusk",
                    "dark_street_lights": "after dark under street lights",
                    "dark_no_street_lights": "after dark on an unlit road",
                    "dark_street_lights_not_functioning": "after dark with the street lights out"}

_ENVIRONMENT = [
    "The weather was {weather} {lighting}, and the roadway was {surface}.",
    "It happened {lighting} in {weather} weather on a {surface} road.",
    "Conditions: {weather}, {lighting}, {surface} pavement.",
    "On a {surface} road, {lighting}, the weather was {weather}.",
]

_ACCIDENT_MOVES = [
    "The AV was {ego_move} at {ego_kmh:.0f} km/h while a {other} nearby was {other_move}.",
    "While {ego_move} at about {ego_kmh:.0f} km/h, the AV approached a {other} that was {other_move}.",
    "The AV, {ego_move} at {ego_kmh:.0f} km/h, interacted with a {other} {other_move} nearby.",
]
_ACCIDENT_CONTACT = [
    "This resulted in {collision}; the AV was struck at its {damage_a} and the {other} at its {damage_b}.",
    "The vehicles came together in {collision}, damaging the AV's {damage_a} and the {other}'s {damage_b}.",
    "{Collision} followed: contact at the AV's {damage_a} and at the {other}'s {damage_b}.",
]
_ACCIDENT_OUTCOME = [
    "The impact changed the AV's velocity by {dv_kmh:.1f} km/h; damage was {severity}.",
    "Damage severity was {severity} (velocity change {dv_kmh:.1f} km/h).",
    "With a velocity change of {dv_kmh:.1f} km/h, the damage is rated {severity}.",
]
_PREDICTED_CONTACT = [
    "Without intervention this was heading for {collision} with the {other}.",
    "The situation pointed to {collision} with the {other} unless the AV braked.",
    "{Collision} with the {other} was anticipated.",
]
_PREDICTED_OUTCOME = [
    "At the closing speed of {closing_kmh:.0f} km/h the damage would be {severity}.",
    "The projected velocity change of {dv_kmh:.1f} km/h rates the risk {severity}.",
]
_SAFE_MOVES = [
    "The AV was {ego_move} behind a {other} that was {other_move}, keeping at least {gap} of space.",
    "Following a {other} that was {other_move}, the AV kept a gap of no less than {gap} while {ego_move}.",
    "The AV, {ego_move}, left at least {gap} to the {other} ahead, which was {other_move}.",
]
_SAFE_MOVES_ALONE = [
    "The AV was {ego_move} with no vehicle close ahead.",
    "With a clear lane ahead, the AV continued {ego_move}.",
]
_SAFE_MARGIN = [
    "The lowest time to collision was {ttc}, and the hardest braking {brake}.",
    "Time to collision never fell below {ttc}; braking peaked at {brake}.",
    "It braked at most {brake} and kept the time to collision above {ttc}.",
]
_SAFE_OUTCOME = [
    "No contact occurred and all vehicles continued safely.",
    "The situation was resolved without any collision.",
    "Both vehicles proceeded without contact.",
]


def _rng(report: Report) -> random.Random:
    content = json.dumps(report.model_dump(mode="json", exclude={"narrative"}), sort_keys=True)
    return random.Random(int.from_bytes(hashlib.sha256(content.encode()).digest()[:8], "big"))


def _lower(code: str | None, default: str) -> str:
    return label(code).lower() if code else default


def _move(code: str | None) -> str:
    return _MOVEMENT_PHRASE.get(code or "", _lower(code, "driving"))


def narrate(report: Report, facts: dict | None = None) -> str:
    """Narrative of a report, deterministic in its content.

    :param facts: numbers to quote: ``min_gap_m`` [m], ``min_ttc_s`` [s], ``max_brake_ms2`` [m/s²],
        ``ego_speed_ms`` [m/s]; missing ones are left out of the wording
    """
    facts = facts or {}
    rng = _rng(report)
    env = rng.choice(_ENVIRONMENT).format(
        weather=_WEATHER_ADJ.get(report.weather or "", "unreported"),
        lighting=_LIGHTING_PHRASE.get(report.lighting or "", "under unreported lighting"),
        surface=_lower(report.roadway_surface, "unreported"),
    )
    ego = report.parties[0] if report.parties else None
    other = report.parties[1] if len(report.parties) > 1 else None
    other_noun = _KIND_NOUN.get(other.kind, "vehicle") if other else "vehicle"
    ego_speed = ego.speed_ms if ego and ego.speed_ms is not None else facts.get("ego_speed_ms") or 0.0
    sentences = [env]
    if report.kind == "accident":
        sentences.append(rng.choice(_ACCIDENT_MOVES).format(
            ego_move=_move(ego.movement if ego else None), ego_kmh=ego_speed * 3.6, other=other_noun,
            other_move=_move(other.movement if other else None)))
        collision = rng.choice(_COLLISION_PHRASE.get(report.collision_type or "", ["a collision"]))
        if report.predicted:
            sentences.append(rng.choice(_PREDICTED_CONTACT).format(
                collision=collision, Collision=collision[0].upper() + collision[1:], other=other_noun))
            if report.severity is not None:
                sentences.append(rng.choice(_PREDICTED_OUTCOME).format(
                    closing_kmh=(report.impact_speed_ms or 0.0) * 3.6, dv_kmh=(report.delta_v_ms or 0.0) * 3.6,
                    severity=report.severity))
            return " ".join(sentences)
        sentences.append(rng.choice(_ACCIDENT_CONTACT).format(
            collision=collision, Collision=collision[0].upper() + collision[1:], other=other_noun,
            damage_a=_lower(ego.damage_area if ego else None, "body"),
            damage_b=_lower(other.damage_area if other else None, "body")))
        sentences.append(rng.choice(_ACCIDENT_OUTCOME).format(
            dv_kmh=(report.delta_v_ms or 0.0) * 3.6, severity=report.severity or "unknown"))
    else:
        gap = facts.get("min_gap_m")
        if other is not None:
            sentences.append(rng.choice(_SAFE_MOVES).format(
                ego_move=_move(ego.movement if ego else None), other=other_noun,
                other_move=_move(other.movement), gap=f"{gap:.1f} m" if gap is not None else "a safe distance"))
        else:
            sentences.append(rng.choice(_SAFE_MOVES_ALONE).format(ego_move=_move(ego.movement if ego else None)))
        ttc, brake = facts.get("min_ttc_s"), facts.get("max_brake_ms2")
        if ttc is not None:
            sentences.append(rng.choice(_SAFE_MARGIN).format(
                ttc=f"{ttc:.1f} s", brake=f"{brake or 0.0:.1f} m/s²"))
        sentences.append(rng.choice(_SAFE_OUTCOME))
    return " ".join(sentences)
