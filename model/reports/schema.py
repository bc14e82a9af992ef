"""Typed accident and non-accident reports after the California DMV OL 316 form (the fields the paper uses).

A :class:`Report` is the unit of the knowledge corpus: the paper's Step 2 encodes accident and non-accident
reports into class embeddings, Step 4 names the most similar accident class in an alert, and the post-step
archives new reports. Values are lower-case codes (``"rear_end"``); :func:`label` gives the form's wording
(``"Rear End"``), which is also what :func:`parse_value` accepts from DMV-style records, together with a few
aliases the published tables use (``"Usual"`` for "no unusual conditions").
"""

from __future__ import annotations

import json
from typing import Literal, get_args

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from envs.errors import InputError

Weather = Literal["clear", "cloudy", "raining", "snowing", "fog_visibility", "other", "wind"]
Lighting = Literal[
    "daylight", "dusk_dawn", "dark_street_lights", "dark_no_street_lights", "dark_street_lights_not_functioning"
]
RoadwaySurface = Literal["dry", "wet", "snowy_icy", "slippery"]
RoadwayCondition = Literal[
    "holes", "loose_material", "obstruction", "construction", "reduced_width", "flooded", "other_unusual", "usual"
]
Movement = Literal[
    "stopped", "proceeding_straight", "ran_off_road", "making_right_turn", "making_left_turn", "making_u_turn",
    "backing", "slowing_stopping", "passing_other_vehicle", "changing_lanes", "parking_maneuver",
    "entering_traffic", "other_unsafe_turning", "driving_into_opposing_lane", "parked", "merging",
    "traveling_wrong_way", "other",
    # road users on foot or on a bicycle (the OL 316 party types pedestrian and bicyclist)
    "crossing", "walking_along", "riding",
]
CollisionType = Literal[
    "head_on", "side_swipe", "rear_end", "broadside", "hit_object", "overturned", "vehicle_pedestrian", "other"
]
DamageArea = Literal[
    "front_bumper", "front_driver_side", "front_passenger_side", "left_front_corner", "left_rear",
    "left_rear_passenger", "rear_bumper", "right_front_corner", "right_rear", "right_rear_passenger",
    "top", "undercarriage",
]
Severity = Literal["none", "minor", "moderate", "major"]
OtherFactor = Literal[
    "cvc_violated", "vision_obscurement", "inattention", "stop_and_go_traffic", "entering_leaving_ramp",
    "previous_collision", "unfamiliar_with_road", "defective_equipment", "uninvolved_vehicle",
    "none_apparent", "runaway_vehicle", "other",
]
PartyKind = Literal["car", "truck", "motorcycle", "bicycle", "pedestrian", "object", "unknown"]
ReportKind = Literal["accident", "non_accident"]

SEVERITIES: tuple[str, ...] = get_args(Severity)

# The form's wording where it is not the code with underscores turned into spaces and words capitalised.
_LABELS: dict[str, str] = {
    "fog_visibility": "Fog/Visibility",
    "dusk_dawn": "Dusk-Dawn",
    "dark_street_lights": "Dark-Street Lights",
    "dark_no_street_lights": "Dark-No Street Lights",
    "dark_street_lights_not_functioning": "Dark-Street Lights Not Functioning",
    "snowy_icy": "Snowy/Icy",
    "loose_material": "Loose Material on Roadway",
    "reduced_width": "Reduced Roadway Width",
    "other_unusual": "Other Unusual",
    "slowing_stopping": "Slowing/Stopping",
    "making_u_turn": "Making U Turn",
    "head_on": "Head-On",
    "vehicle_pedestrian": "Vehicle/Pedestrian",
    "cvc_violated": "CVC Sections Violated",
    "stop_and_go_traffic": "Stop & Go Traffic",
    "entering_leaving_ramp": "Entering/Leaving Ramp",
    "none_apparent": "None Apparent",
    "defective_equipment": "Defective Vehicle Equipment",
}

# Other spellings found in DMV-style records and the paper's Table 1.
_ALIASES: dict[str, str] = {
    "fog": "fog_visibility",
    "rain": "raining",
    "snow": "snowing",
    "dusk": "dusk_dawn",
    "dawn": "dusk_dawn",
    "day": "daylight",
    "snowy": "snowy_icy",
    "icy": "snowy_icy",
    "no_unusual_conditions": "usual",
    "obstruction_on_roadway": "obstruction",
    "construction_repair_zone": "construction",
    "holes_deep_ruts": "holes",
    "parking_manuever": "parking_maneuver",
    "crossed_into_opposing_lane": "driving_into_opposing_lane",
    "sideswipe": "side_swipe",
    "rear_ended": "rear_end",
    "rearend": "rear_end",
    "headon": "head_on",
    "pedestrian": "vehicle_pedestrian",
    "stop_go_traffic": "stop_and_go_traffic",
    "cvc_sections_violated": "cvc_violated",
    "defective_vehicle_equipment": "defective_equipment",
}


def label(code: str) -> str:
    """The OL 316 wording of a code, e.g. ``"rear_end"`` → ``"Rear End"``."""
    return _LABELS.get(code, code.replace("_", " ").title())


def _key(text: str) -> str:
    out = "".join(ch if ch.isalnum() else "_" for ch in text.strip().lower())
    while "__" in out:
        out = out.replace("__", "_")
    return out.strip("_")


def parse_value(text: str, vocabulary: object, *, file: str | None = None, field: str | None = None) -> str:
    """Map a code, a form label or an alias onto a code of ``vocabulary`` (a ``Literal``).

    :raises InputError: when nothing in the vocabulary matches
    """
    allowed = get_args(vocabulary)
    key = _key(text)
    key = _ALIASES.get(key, key)
    if key in allowed:
        return key
    by_label = {_key(label(code)): code for code in allowed}
    if key in by_label:
        return by_label[key]
    raise InputError(f"unknown value {text!r}; expected one of {', '.join(label(c) for c in allowed)}", file=file,
                     field=field)


class Party(BaseModel):
    """One party of the report (party 0 is the automated vehicle, the ego in the simulator).

    :param kind: road-user class
    :param movement: movement preceding collision (or, in a non-accident report, the manoeuvre driven safely)
    :param damage_area: where this party's body was struck (accident reports only)
    :param speed_ms: speed at first contact, or the lowest speed of a safe rollout [m/s]
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: PartyKind = "car"
    movement: Movement | None = None
    damage_area: DamageArea | None = None
    speed_ms: float | None = Field(None, ge=0.0)


class Report(BaseModel):
    """An accident or non-accident report.

    Environment fields come from the episode's conditions, party and collision fields from the ground truth
    (or from a DMV-style record), the narrative from :mod:`model.reports.narrative` or from the source text.

    :param kind: ``accident`` or ``non_accident``
    :param source: where it came from: ``simulator``, ``dmv``, ``paper`` (narrative-only JSON) or ``archive``
    :param predicted: an accident anticipated at a warning, not one that happened (collision type and severity
        are then the projected ones)
    :param collision_type: type of collision (accident reports)
    :param severity: damage severity (accident reports)
    :param delta_v_ms: the AV's velocity change over the impact [m/s] (simulator reports)
    :param impact_speed_ms: relative speed at first contact [m/s] (simulator reports)
    :param scenario_id: provenance (simulator reports; hashed in the archive)
    :param seed: provenance (simulator reports)
    :param family: scenario family (simulator reports)
    :param time_s: simulation time of the collision or of the warning [s]
    :param location_m: ego position ``(x, y)`` at that time in world coordinates [m] (coarsened in the archive)
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    kind: ReportKind
    source: Literal["simulator", "dmv", "paper", "archive"] = "simulator"
    predicted: bool = False
    weather: Weather | None = None
    lighting: Lighting | None = None
    roadway_surface: RoadwaySurface | None = None
    roadway_conditions: tuple[RoadwayCondition, ...] = ()
    parties: tuple[Party, ...] = ()
    collision_type: CollisionType | None = None
    severity: Severity | None = None
    other_factors: tuple[OtherFactor, ...] = ()
    narrative: str = ""
    delta_v_ms: float | None = Field(None, ge=0.0)
    impact_speed_ms: float | None = Field(None, ge=0.0)
    scenario_id: str | None = None
    seed: int | None = None
    family: str | None = None
    time_s: float | None = None
    location_m: tuple[float, float] | None = None

    def to_json(self) -> str:
        """One-line JSON with keys in a fixed order (same report → same bytes)."""
        return json.dumps(self.model_dump(mode="json"), sort_keys=True, separators=(",", ":"))

    @classmethod
    def from_dict(cls, data: dict, *, file: str | None = None, field: str | None = None) -> "Report":
        """Validate a dict (e.g. one JSON line of a corpus).

        :raises InputError: naming the first offending field
        """
        try:
            return cls.model_validate(data)
        except ValidationError as err:
            first = err.errors()[0]
            where = ".".join(str(p) for p in first["loc"])
            raise InputError(first["msg"], file=file, field=f"{field}.{where}" if field else where) from None

    @classmethod
    def from_json(cls, text: str, *, file: str | None = None, field: str | None = None) -> "Report":
        """Parse one JSON object. :raises InputError: on bad JSON or an invalid field."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise InputError(f"invalid JSON: {err.msg} at char {err.pos}", file=file, field=field) from None
        if not isinstance(data, dict):
            raise InputError("a report must be a JSON object", file=file, field=field)
        return cls.from_dict(data, file=file, field=field)

    @property
    def av(self) -> Party | None:
        """Party 0, the automated vehicle (ego), if the report names parties."""
        return self.parties[0] if self.parties else None
