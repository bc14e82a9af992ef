"""The scenario format: pydantic models of one expanded, validated scenario.

A suite file (see :mod:`envs.suite`) holds a list of scenario entries; after ``defaults`` are merged and sweeps
(``matrix`` / ``sample`` / ``perturb``) expanded, every entry is validated into a :class:`Scenario`. Every model
forbids unknown keys, so a typo is an error, not a silently ignored setting, and every number must be finite
(no NaN or infinity). Units are SI except the speeds a test engineer writes in km/h (``speed_kmh``); every
field name carries its unit.
"""

from __future__ import annotations

import hashlib
import json
import re
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from envs.camera.config import CameraConfig

G_MS2 = 9.81
"""Standard gravity [m/s²]."""

FRICTION_MU: dict[str, float] = {"dry": 0.9, "wet": 0.6, "snow": 0.3, "ice": 0.15}
"""Tyre-road friction coefficient by surface."""

ActorType = Literal["car", "truck", "motorcycle", "obstacle", "pedestrian", "cyclist"]
VRU_TYPES = ("pedestrian", "cyclist")
"""Vulnerable road users: they move along straight paths (no lane keeping) and take no lane change or signal."""
PedestrianSize = Literal["adult", "child"]
Turn = Literal["straight", "left", "right"]
Approach = Literal["left", "right", "oncoming"]


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


# ----------------------------------------------------------------------------------------------------- road


ROAD_KIND_DEFAULTS: dict[str, dict[str, float]] = {
    "highway": {"lanes": 3, "speed_limit_kmh": 130.0, "length_m": 2000.0},
    "merge": {"lanes": 2, "speed_limit_kmh": 100.0, "length_m": 1000.0},
    "intersection": {"lanes": 1, "speed_limit_kmh": 50.0, "length_m": 150.0},
}
"""Per road kind: the defaults of fields the scenario leaves out."""


class RoadConfig(_Model):
    """Road geometry.

    ``highway``: straight, ``lanes`` lanes numbered 0 (leftmost) upwards, solid edge lines, dashed lane lines.
    ``merge``: a straight highway whose right side gets an on-ramp; the ramp's acceleration lane is lane
    ``lanes`` (one past the rightmost main lane) from ``ramp_x_m`` for ``accel_lane_m``.
    ``intersection``: a 4-way crossing with one lane per direction; the ego approaches from the south.

    :param lanes: main-road lanes (highway, merge; intersection: must be 1)
    :param lane_width_m: lane width [m]
    :param speed_limit_kmh: speed limit of every lane [km/h]; IDM vehicles never exceed it
    :param length_m: length of the straight road [m] (highway, merge); approach length (intersection)

    ``lanes``, ``speed_limit_kmh`` and ``length_m`` default by kind (:data:`ROAD_KIND_DEFAULTS`).
    :param ramp_x_m: x where the merge's acceleration lane starts [m]
    :param accel_lane_m: length of the acceleration lane [m]
    """

    kind: Literal["highway", "intersection", "merge"] = "highway"
    lanes: int = Field(3, ge=1, le=8)
    lane_width_m: float = Field(3.75, ge=2.5, le=5.0)
    speed_limit_kmh: float = Field(130.0, gt=0.0, le=250.0)
    length_m: float = Field(2000.0, ge=50.0, le=20000.0)
    ramp_x_m: float = Field(250.0, ge=100.0, le=5000.0)
    accel_lane_m: float = Field(150.0, ge=30.0, le=1000.0)

    @model_validator(mode="before")
    @classmethod
    def _kind_defaults(cls, data):
        """Fill ``lanes``, ``speed_limit_kmh`` and ``length_m`` with the defaults of the road kind."""
        if isinstance(data, dict) and isinstance(data.get("kind"), str) and data["kind"] in ROAD_KIND_DEFAULTS:
            data = {**ROAD_KIND_DEFAULTS[data["kind"]], **data}
        return data

    @model_validator(mode="after")
    def _check_kind(self) -> RoadConfig:
        if self.kind == "intersection" and self.lanes != 1:
            raise ValueError(f"lanes: an intersection has one lane per direction, must be 1 (got {self.lanes})")
        if self.kind == "merge" and self.ramp_x_m + self.accel_lane_m + 100.0 > self.length_m:
            raise ValueError(
                f"ramp_x_m: ramp_x_m + accel_lane_m + 100 must fit in length_m={self.length_m:g} "
                f"(got {self.ramp_x_m + self.accel_lane_m + 100.0:g})"
            )
        return self


class ConditionsConfig(_Model):
    """Weather, lighting and road surface; the surface sets the friction coefficient (:data:`FRICTION_MU`)."""

    weather: Literal["clear", "rain", "fog", "snow"] = "clear"
    lighting: Literal["day", "dusk", "night_lit", "night_unlit"] = "day"
    surface: Literal["dry", "wet", "snow", "ice"] = "dry"

    @property
    def friction_mu(self) -> float:
        return FRICTION_MU[self.surface]


# --------------------------------------------------------------------------------------------------- events


class Trigger(_Model):
    """When an event fires: exactly one condition; each event fires at most once.

    :param time_s: simulation time reached [s]
    :param gap_m_below: bumper-to-bumper distance between ``ref`` and this actor, measured along the ego's
        heading (ahead or behind), below this [m]
    :param ttc_s_below: constant-velocity time to collision of the ego with this actor (the two boxes keep
        their velocity vectors) below this [s]
    :param ego_speed_kmh_below: ego speed below this [km/h]
    :param ref: the other party of ``gap_m_below`` (``"ego"`` or another actor's id)
    """

    time_s: float | None = Field(None, ge=0.0)
    gap_m_below: float | None = None
    ttc_s_below: float | None = Field(None, gt=0.0)
    ego_speed_kmh_below: float | None = Field(None, gt=0.0)
    ref: str = "ego"

    @model_validator(mode="after")
    def _exactly_one(self) -> Trigger:
        set_ = [k for k in ("time_s", "gap_m_below", "ttc_s_below", "ego_speed_kmh_below") if getattr(self, k) is not None]
        if len(set_) != 1:
            raise ValueError(
                "must give exactly one of time_s, gap_m_below, ttc_s_below, ego_speed_kmh_below "
                f"(got {', '.join(set_) or 'none'})"
            )
        return self

    @property
    def kind(self) -> str:
        return next(k for k in ("time_s", "gap_m_below", "ttc_s_below", "ego_speed_kmh_below") if getattr(self, k) is not None)


class BrakeAction(_Model):
    """Brake at ``decel_ms2`` [m/s²] down to ``to_speed_kmh`` [km/h] (default: standstill, brakes held)."""

    decel_ms2: float = Field(gt=0.0, le=12.0)
    to_speed_kmh: float = Field(0.0, ge=0.0)


class AccelerateAction(_Model):
    """Accelerate at ``accel_ms2`` [m/s²] up to ``to_speed_kmh`` [km/h], then hold that speed."""

    accel_ms2: float = Field(gt=0.0, le=8.0)
    to_speed_kmh: float = Field(gt=0.0, le=250.0)


class ChangeLaneAction(_Model):
    """Move to lane ``to_lane`` over ``duration_s`` [s] (a smooth lateral profile)."""

    to_lane: int = Field(ge=0)
    duration_s: float = Field(3.0, ge=0.5, le=10.0)


class SignalAction(_Model):
    """Switch the turn indicator to ``side`` for ``duration_s`` [s] (None: until the episode ends)."""

    side: Literal["left", "right", "hazard"]
    duration_s: float | None = Field(None, gt=0.0)


class CrossAction(_Model):
    """Start along the crossing path: accelerate at ``accel_ms2`` to ``speed_kmh`` (an intersection actor, or a
    road user on a straight ``path`` who waits at the kerb until this event)."""

    speed_kmh: float = Field(gt=0.0, le=120.0)
    accel_ms2: float = Field(2.5, gt=0.0, le=8.0)


class StopAction(_Model):
    """Come to a standstill at ``decel_ms2`` [m/s²] and stay there (a pedestrian stopping at the kerb)."""

    decel_ms2: float = Field(gt=0.0, le=12.0)


class SetSpeedAction(_Model):
    """Change speed to ``speed_kmh`` [km/h] at once: within one physics tick, then hold it (a step change, as an
    OpenSCENARIO ``SpeedAction`` with ``dynamicsShape="step"`` asks)."""

    speed_kmh: float = Field(ge=0.0, le=250.0)


ACTION_KINDS = ("brake", "accelerate", "change_lane", "signal", "cross", "stop", "set_speed")
"""The actions an event may take, one each."""


class EventAction(_Model):
    """What an event does: exactly one action."""

    brake: BrakeAction | None = None
    accelerate: AccelerateAction | None = None
    change_lane: ChangeLaneAction | None = None
    signal: SignalAction | None = None
    cross: CrossAction | None = None
    stop: StopAction | None = None
    set_speed: SetSpeedAction | None = None

    @model_validator(mode="after")
    def _exactly_one(self) -> EventAction:
        set_ = [k for k in ACTION_KINDS if getattr(self, k) is not None]
        if len(set_) != 1:
            raise ValueError(f"must give exactly one of {', '.join(ACTION_KINDS)} (got {', '.join(set_) or 'none'})")
        return self

    @property
    def kind(self) -> str:
        return next(k for k in ACTION_KINDS if getattr(self, k) is not None)


class Event(_Model):
    """``when`` the trigger holds, ``do`` the action (once)."""

    when: Trigger
    do: EventAction


# --------------------------------------------------------------------------------------------------- actors


class ClothoidSegment(_Model):
    """One piece of a path whose curvature changes linearly along it (a line, an arc, a clothoid).

    :param curvature_start_1pm: curvature where it starts [1/m], positive to the left
    :param curvature_end_1pm: curvature where it ends [1/m]
    :param length_m: its length [m]
    """

    curvature_start_1pm: float = Field(ge=-0.5, le=0.5)
    curvature_end_1pm: float = Field(ge=-0.5, le=0.5)
    length_m: float = Field(gt=0.0, le=500.0)


class TurnShape(_Model):
    """The ego's own path through an intersection in place of our arcs (Euro NCAP's turning tests, CCFtap and
    CMFtap, turn on a clothoid of the protocol's radius): its reference point drives straight in along its approach
    lane to ``start_m`` from the centre, then along ``segments``; its body's centre runs ``reference_m`` ahead of
    that point (a rear-axle reference, as OpenSCENARIO's vehicles have). The path must end on the exit lane of
    ``turn``.

    :param start_m: distance from the intersection centre, along the approach, where the first segment begins [m]
    :param segments: the path from there, in the order driven
    :param reference_m: how far the body's centre lies ahead of the point that follows the path [m]
    """

    start_m: float = Field(ge=-50.0, le=500.0)
    segments: list[ClothoidSegment] = Field(min_length=1, max_length=16)
    reference_m: float = Field(0.0, ge=-5.0, le=5.0)


DRIVER_PATTERN = r"^(cruise|idm|sb3:[^,\s][^,]*(,[A-Za-z_][A-Za-z0-9_]*=[^,]+)*)$"
"""``ego.driver``: a named driver or ``sb3:<path>`` with optional ``key=value`` options."""


class EgoConfig(_Model):
    """The vehicle under test.

    :param lane: starting lane (0 = leftmost; highway, merge; ignored at an intersection)
    :param speed_kmh: initial speed [km/h]
    :param driver: nominal longitudinal driver: ``cruise`` holds the current speed (a test driver without ACC),
        ``idm`` follows the in-path lead with the Intelligent Driver Model, ``sb3:<model.zip>[,algo=PPO]
        [,accel_scale_ms2=1.0]`` a stable-baselines3 model (a relative path is relative to the suite file's
        folder; the runner loads it and injects it, the environment itself knows only ``cruise`` and ``idm``)
    :param target_speed_kmh: IDM desired speed [km/h] (default: the initial speed)
    :param x_m: starting position of the ego's centre along the road [m] (highway, merge; ignored at an intersection)
    :param distance_m: intersection only: distance of the front bumper to the intersection centre [m]
    :param turn: intersection only: path through the intersection
    :param turn_shape: intersection only, with a turn: the path of that turn (:class:`TurnShape`) in place of our arc
    :param type: vehicle class of the ego (its dimensions)
    """

    lane: int = Field(0, ge=0)
    speed_kmh: float = Field(ge=0.0, le=250.0)
    driver: str = Field("cruise", pattern=DRIVER_PATTERN)
    target_speed_kmh: float | None = Field(None, gt=0.0, le=250.0)
    x_m: float = Field(100.0, ge=0.0)
    distance_m: float = Field(60.0, gt=0.0)
    turn: Turn = "straight"
    turn_shape: TurnShape | None = None
    type: Literal["car", "truck"] = "car"

    @model_validator(mode="after")
    def _shape_with_a_turn(self) -> EgoConfig:
        if self.turn_shape is not None and self.turn == "straight":
            raise ValueError("turn_shape: shapes a turn; give turn: left or right")
        return self

    @field_validator("driver", mode="before")
    @classmethod
    def _driver_form(cls, value):
        """A readable error for a bad driver (the pattern alone would print the regular expression)."""
        if isinstance(value, str) and not re.match(DRIVER_PATTERN, value):
            raise ValueError(f"must be cruise, idm or sb3:<model.zip>[,algo=PPO][,accel_scale_ms2=1.0] (got {value!r})")
        return value


class CrossingPath(_Model):
    """A straight path across the ego's road, synchronised with the ego (:mod:`envs.sync`): the actor is placed so
    that, with the ego holding its initial speed, its centre reaches the conflict point on the ego's front at
    ``impact_pct`` of the ego's width exactly when the ego's front reaches it (``lead_s`` earlier when given), as
    Euro NCAP's VRU and crossing tests place their targets.

    :param side: ``near`` starts right of the ego's path (the passenger side) and walks left, ``far`` the opposite
    :param impact_pct: the impact location [% of the ego's width], from the edge on the actor's side (0 = that edge,
        50 = the centre, 100 = the other edge)
    :param angle_deg: angle between the path and the ego's heading [deg]; 90 = straight across, below 90 the
        path also runs the ego's way
    :param start_m: distance along the path from the actor's start to the conflict point [m]
    :param accel_ms2: start from a standstill with this acceleration [m/s²] (after ``delay_s``); None = at
        ``speed_kmh`` at once: from the start, or after ``delay_s`` standing (a step start, within one physics tick)
    :param delay_s: time it stands before it sets off [s]; ignored while a ``cross`` event starts it (then the
        event's trigger decides, and the synchronisation assumes ``delay_s``)
    :param lead_s: the actor reaches the conflict point this long before the ego does [s]: 0 is the test, > 0 a
        road user who has already crossed, < 0 one who arrives after the ego has passed
    """

    side: Literal["near", "far"] = "near"
    impact_pct: float = Field(50.0, ge=0.0, le=100.0)
    angle_deg: float = Field(90.0, ge=30.0, le=150.0)
    start_m: float = Field(4.0, gt=0.0, le=100.0)
    accel_ms2: float | None = Field(None, gt=0.0, le=8.0)
    delay_s: float = Field(0.0, ge=0.0, le=60.0)
    lead_s: float = Field(0.0, ge=-30.0, le=30.0)


class ApproachSync(_Model):
    """An intersection actor placed by the synchronisation helper (:func:`envs.sync.approach_distance_m`) instead of
    ``distance_m``: crossing straight from the left or the right, its centre reaches the point of the ego's front at
    ``impact_pct`` of the ego's width exactly when the ego's front reaches it (``lead_s`` earlier when given), with
    both holding their initial speeds, as Euro NCAP's crossing tests (CCCscp) place their targets.

    :param impact_pct: the impact location [% of the ego's width], from the edge on the actor's side (an actor from
        the right is ``near``, from the right edge; one from the left ``far``, from the left edge; 50 = the centre)
    :param lead_s: the actor reaches the conflict point this long before the ego does [s]: 0 is the test, > 0 a
        car that has crossed already, < 0 one that arrives after the ego has passed
    """

    impact_pct: float = Field(50.0, ge=0.0, le=100.0)
    lead_s: float = Field(0.0, ge=-30.0, le=30.0)


class ParkedBehind(_Model):
    """A parked vehicle in line behind an obstruction (Euro NCAP's CPNCO: a small car, then a large one; CCCscp
    parks three in a row).

    :param type: its class (its dimensions)
    :param gap_m: from its front bumper to the rear bumper of the one before it [m]
    :param behind: the next one in line behind it
    """

    type: Literal["car", "truck"] = "car"
    gap_m: float = Field(1.0, ge=0.0, le=20.0)
    color_rgb: tuple[Annotated[int, Field(ge=0, le=255)], ...] | None = Field(None, min_length=3, max_length=3)
    behind: ParkedBehind | None = None

    def chain(self) -> list[ParkedBehind]:
        """This vehicle and every one in line behind it, nearest first."""
        return [self, *(self.behind.chain() if self.behind is not None else [])]


class ObstructionConfig(_Model):
    """A parked vehicle that hides a crossing road user until it steps out (Euro NCAP CPNCO, CBNAO).

    ``along: road`` (a kerb along the ego's road, the straight-road tests; at an intersection beside the ego's
    approach, hiding a car from the left or the right: Euro NCAP's CCCscp): it stands parallel to the road on the
    actor's side, its front ``gap_m`` short of the actor's path, its side ``lateral_m`` beyond the ego's edge, so
    from the ego it covers the actor's start. ``along: path`` (a side road, Euro NCAP's bicycle tests at a
    junction: CBNA, CBFA, CBNAO): it stands parallel to the actor's path on the side the ego comes from, where
    the actor comes from, heading away from the conflict point; its nearer end ``gap_m`` along the path from the
    conflict point, its side ``lateral_m`` beside the actor's.

    :param type: the parked vehicle's class (its dimensions)
    :param gap_m: ``road``: from its front bumper to the near edge of the actor's body on its path; ``path``: from
        the conflict point (where the actor's centre meets the ego's front) to its nearer end, along the path [m]
    :param lateral_m: ``road``: from the ego's side to the parked vehicle's near side, across the road; ``path``:
        from the actor's side to the parked vehicle's near side, across the path [m]
    :param along: what it stands parallel to: the ego's ``road`` or the actor's ``path``
    :param behind: the parked vehicles in line behind it (farther from the conflict), on the same centre line
    """

    type: Literal["car", "truck"] = "car"
    gap_m: float = Field(1.0, ge=0.0, le=40.0)
    lateral_m: float = Field(1.0, ge=0.2, le=10.0)
    along: Literal["road", "path"] = "road"
    color_rgb: tuple[Annotated[int, Field(ge=0, le=255)], ...] | None = Field(None, min_length=3, max_length=3)
    behind: ParkedBehind | None = None

    def parked(self) -> list[tuple[str, Literal["car", "truck"], tuple[int, ...] | None]]:
        """``(id suffix, type, colour)`` of every parked vehicle, the obstruction first: ``obstruction``, then
        ``obstruction-behind``, ``obstruction-behind-2``, ... (the actor's id, a dash, then this suffix)."""
        out: list[tuple[str, Literal["car", "truck"], tuple[int, ...] | None]] = [("obstruction", self.type, self.color_rgb)]
        for k, car in enumerate(self.behind.chain() if self.behind is not None else []):
            out.append(("obstruction-behind" + (f"-{k + 1}" if k else ""), car.type, car.color_rgb))
        return out


class ActorConfig(_Model):
    """Another road user or an obstacle.

    Placement on highway and merge roads: ``lane`` and exactly one of ``gap_m`` (bumper-to-bumper distance
    ahead of the ego; negative = behind), ``headway_s`` (gap = headway × ego speed), ``ttc_s`` (gap = ttc ×
    closing speed) or ``offset_m`` (centre-to-centre, for side-by-side placement); ``lateral_m`` shifts it off
    the lane centre (positive = right, Euro NCAP overlap). At an intersection: ``approach`` (relative to the
    ego), ``turn`` and ``distance_m`` (front bumper to the intersection centre).

    On a straight road an actor may instead take a ``path`` across the road (:class:`CrossingPath`): it is placed
    by the synchronisation helper and walks, rides or drives straight along it.

    :param type: ``pedestrian`` and ``cyclist`` (bicycle and rider) are vulnerable road users: they move along
        straight paths (a ``path`` across, or along their lane at ``lateral_m``) and never steer to a lane
    :param size: pedestrians only: ``adult`` (1.8 m) or ``child`` (1.15 m), Euro NCAP's EPTa and EPTc targets
    :param impact_pct: along-the-road placement by impact location instead of ``lateral_m``: the actor's centre on
        the ego's front at this % of its width from the ego's right edge (50 = centred)
    :param path: a straight path across the road, synchronised with the ego (any road: at an intersection it
        crosses the ego's way where the synchronisation puts the conflict, a side road's crossing in Euro NCAP's
        junction tests)
    :param obstruction: with ``path`` (or ``approach`` from the left or the right): a parked vehicle that hides the
        actor until it steps (drives) out
    :param sync: with ``approach`` (left or right, ``turn: straight``): place it by the synchronisation helper at an
        impact location instead of ``distance_m`` (:class:`ApproachSync`)
    :param oncoming: it comes toward the ego against the road's direction (Euro NCAP's head-on tests CCFhos and
        CCFhol, a pedestrian walking toward the ego): placed by ``lane`` and ``gap_m`` / ``headway_s`` /
        ``ttc_s`` / ``offset_m`` as any actor (the gap is front bumper to front bumper; ``ttc_s`` counts both
        speeds as closing), it holds its lane at ``lateral_m`` heading the other way, and a ``change_lane`` moves
        it across the road while it keeps heading the other way
    :param behavior: between events: ``constant`` keeps the speed exactly, ``idm`` follows its own lead
    :param parked: a stationary vehicle with brakes released (no brake lights); default: stopped in traffic
    :param color_rgb: body colour for the camera (default: from a palette)
    """

    id: str = Field(min_length=1, max_length=64, pattern=r"^[A-Za-z0-9_.\-]+$")
    type: ActorType = "car"
    size: PedestrianSize | None = None
    path: CrossingPath | None = None
    obstruction: ObstructionConfig | None = None
    impact_pct: float | None = Field(None, ge=0.0, le=100.0)
    lane: int | None = Field(None, ge=0)
    gap_m: float | None = None
    headway_s: float | None = Field(None, gt=0.0)
    ttc_s: float | None = Field(None, gt=0.0)
    offset_m: float | None = None
    lateral_m: float = Field(0.0, ge=-3.0, le=3.0)
    speed_kmh: float = Field(0.0, ge=0.0, le=250.0)
    oncoming: bool = False
    behavior: Literal["constant", "idm"] = "constant"
    parked: bool = False
    approach: Approach | None = None
    turn: Turn = "straight"
    distance_m: float | None = Field(None, gt=0.0)
    sync: ApproachSync | None = None
    color_rgb: tuple[Annotated[int, Field(ge=0, le=255)], ...] | None = Field(None, min_length=3, max_length=3)
    events: list[Event] = Field(default_factory=list)

    @model_validator(mode="after")
    def _placement(self) -> ActorConfig:  # noqa: C901 - one flat list of independent checks
        given = [k for k in ("gap_m", "headway_s", "ttc_s", "offset_m") if getattr(self, k) is not None]
        if self.sync is not None and self.approach is None:
            raise ValueError("sync: needs approach (an intersection actor); on a straight road use path")
        if self.size is not None and self.type != "pedestrian":
            raise ValueError(f"size: only for a pedestrian (got type {self.type})")
        if self.obstruction is not None and self.path is None and self.approach not in ("left", "right"):
            raise ValueError("obstruction: needs a path or an approach from the left or the right (it hides a road "
                             "user crossing the ego's way)")
        if self.obstruction is not None and self.obstruction.along == "path" and self.path is None:
            raise ValueError("obstruction.along: path needs a path (a car's approach keeps its obstruction along the road)")
        if self.oncoming:
            if self.path is not None or self.approach is not None:
                raise ValueError("oncoming: for a road user along a straight road's lane (a path or an intersection "
                                 "approach has its own direction)")
            if self.type == "obstacle":
                raise ValueError("oncoming: an obstacle is static and faces no way")
            if self.behavior == "idm":
                raise ValueError("behavior: an oncoming actor keeps its speed between events (constant); IDM follows "
                                 "traffic of its own direction")
        if self.impact_pct is not None and (self.lateral_m or self.path is not None):
            raise ValueError("impact_pct: give impact_pct or lateral_m, not both (a path has its own impact_pct)")
        if self.path is not None:
            if given or self.lane is not None or self.approach is not None:
                raise ValueError("an actor on a path is placed by it (path.impact_pct, start_m), not lane/gap_m")
            if self.type == "obstacle":
                raise ValueError("path: an obstacle is static")
            if self.parked:
                raise ValueError("parked: an actor on a path moves along it")
            if self.path.accel_ms2 is None and self.speed_kmh <= 0.0:
                raise ValueError("speed_kmh: an actor on a path needs a speed > 0")
            return self
        if self.type in VRU_TYPES and self.approach is not None:
            raise ValueError(f"approach: a {self.type} takes a path (across the ego's way), not an intersection approach")
        if self.approach is not None:
            if given or self.lane is not None:
                raise ValueError("an intersection actor is placed by approach/turn/distance_m, not lane/gap_m")
            if (self.distance_m is None) == (self.sync is None):
                raise ValueError("distance_m: give distance_m or sync with approach (one of them)")
            if self.sync is not None:
                if self.approach == "oncoming" or self.turn != "straight":
                    raise ValueError("sync: places a car crossing straight from the left or the right "
                                     f"(got approach {self.approach}, turn {self.turn})")
                if self.speed_kmh <= 0.0:
                    raise ValueError("speed_kmh: a synchronised actor needs a speed > 0 (it holds it to the conflict)")
            return self
        if len(given) != 1:
            raise ValueError(f"must give exactly one of gap_m, headway_s, ttc_s, offset_m (got {', '.join(given) or 'none'})")
        if self.lane is None:
            raise ValueError("lane: required")
        if self.type == "obstacle" and (self.speed_kmh or self.events):
            raise ValueError("an obstacle is static: speed_kmh must be 0 and events empty")
        return self

    @property
    def body(self) -> str:
        """Key of its dimensions in :data:`envs.vehicles.DIMENSIONS`: the type, ``pedestrian-child`` for a child."""
        return "pedestrian-child" if self.type == "pedestrian" and self.size == "child" else self.type

    @property
    def moves_straight(self) -> bool:
        """Whether it moves along a straight path at its heading instead of keeping a lane (VRUs, path actors)."""
        return self.type in VRU_TYPES or self.path is not None

    @property
    def placement(self) -> str:
        """Name of the placement field given (``gap_m``, ``headway_s``, ``ttc_s``, ``offset_m``, ``distance_m``,
        ``path``)."""
        if self.path is not None:
            return "path"
        if self.approach is not None:
            return "distance_m"
        return next(k for k in ("gap_m", "headway_s", "ttc_s", "offset_m") if getattr(self, k) is not None)


class TrafficConfig(_Model):
    """Seeded background traffic (IDM vehicles) on highway and merge roads.

    :param count: number of vehicles
    :param lanes: lanes to populate (default: every lane but the ego's)
    :param speed_kmh: range of initial (and desired) speeds [km/h]
    :param x_range_m: range of start positions relative to the ego's centre [m]
    :param min_spacing_m: minimum bumper gap between any two vehicles at start [m]
    :param lane_changes: let the vehicles change lanes (MOBIL)
    """

    count: int = Field(0, ge=0, le=30)
    lanes: list[Annotated[int, Field(ge=0)]] | None = None
    speed_kmh: tuple[float, float] = (80.0, 120.0)
    x_range_m: tuple[float, float] = (-60.0, 200.0)
    min_spacing_m: float = Field(8.0, ge=1.0)
    lane_changes: bool = False

    @model_validator(mode="after")
    def _ranges(self) -> TrafficConfig:
        for name in ("speed_kmh", "x_range_m"):
            lo, hi = getattr(self, name)
            if lo > hi:
                raise ValueError(f"{name}: low must be <= high (got {lo:g} > {hi:g})")
        if self.speed_kmh[0] < 0:
            raise ValueError(f"speed_kmh: must be >= 0 (got {self.speed_kmh[0]:g})")
        return self


# --------------------------------------------------------------------------------------------------- expect


class Bound(_Model):
    """Numeric expectation: ``min <= value <= max`` (either side optional)."""

    min: float | None = None
    max: float | None = None

    @model_validator(mode="after")
    def _order(self) -> Bound:
        if self.min is None and self.max is None:
            raise ValueError("must give min or max")
        if self.min is not None and self.max is not None and self.min > self.max:
            raise ValueError(f"min must be <= max (got {self.min:g} > {self.max:g})")
        return self


class NhtsaFcw(_Model):
    """NHTSA FCW confirmation test: pass when at least ``required`` trials warn at TTC >= ``ttc_s`` [s]."""

    ttc_s: float = Field(2.1, gt=0.0)
    required: int = Field(5, ge=1)


NcapKpi = Literal["v_rel_impact", "v_impact", "v_reduction", "fcw_ttc"]
"""Euro NCAP 2026 KPIs of the official rating code (see :mod:`testbed.scoring`)."""


class NcapExpect(_Model):
    """How the scenario earns Euro NCAP points: the KPI that scores it (default: its family's) under ``protocol``."""

    kpi: NcapKpi
    protocol: Literal[2026] = 2026


class Expect(_Model):
    """Declared outcomes. ``baseline`` is the outcome without intervention (checked by the catalogue test); the
    rest are expectations of the intervention run, checked by the runner."""

    baseline: Literal["collision", "safe"]
    collision: bool | None = None
    warning: bool | None = None
    ttc_at_warning_s: Bound | None = None
    warning_lead_s: Bound | None = None
    impact_speed_ms: Bound | None = None
    min_ttc_s: Bound | None = None
    min_gap_m: Bound | None = None
    max_decel_ms2: Bound | None = None
    false_activation_g: Bound | None = None
    impact_speed_reduction_ms: Bound | None = None
    ncap_points: Bound | None = None
    neuroncap_score: Bound | None = None
    nhtsa_fcw: NhtsaFcw | None = None
    ncap: NcapExpect | None = None


# ------------------------------------------------------------------------------------------------- scenario


class Scenario(_Model):
    """One expanded, validated scenario.

    :param id: unique id within its suite (templated from sweep values)
    :param family: scenario family (ccrs, ccrm, ccrb, ccrb2026, nhtsa-fcw, cut-in, cut-out, crossing, merge,
        false-alarm, ...)
    :param suite: id of the suite it came from
    :param params: sweep values that produced it, by dotted path (for reports)
    :param duration_s: stop time [s]
    :param fps: decision / camera rate [Hz]
    :param physics_hz: integration rate [Hz], a multiple of ``fps``
    :param trials: repetitions, seeds ``seed .. seed+trials-1``
    :param seed: first seed
    """

    id: str = Field(min_length=1, max_length=200, pattern=r"^[A-Za-z0-9_.+\-~]+$")
    family: str = Field("custom", min_length=1, max_length=40)
    suite: str = ""
    description: str = ""
    params: dict[str, float | int | str | bool] = Field(default_factory=dict)
    duration_s: float = Field(8.0, gt=0.0, le=600.0)
    fps: int = Field(20, ge=1, le=240)
    physics_hz: int = Field(60, ge=1, le=1200)
    trials: int = Field(1, ge=1, le=1000)
    seed: int = Field(0, ge=0)
    road: RoadConfig = Field(default_factory=RoadConfig)
    conditions: ConditionsConfig = Field(default_factory=ConditionsConfig)
    camera: CameraConfig = Field(default_factory=CameraConfig)
    ego: EgoConfig
    actors: list[ActorConfig] = Field(default_factory=list)
    traffic: TrafficConfig = Field(default_factory=TrafficConfig)
    expect: Expect

    @model_validator(mode="after")
    def _consistency(self) -> Scenario:
        if self.physics_hz % self.fps:
            raise ValueError(f"physics_hz: must be a multiple of fps={self.fps} (got {self.physics_hz})")
        if self.expect.nhtsa_fcw is not None and self.expect.nhtsa_fcw.required > self.trials:
            raise ValueError(
                f"expect.nhtsa_fcw.required: must be <= trials={self.trials} (got {self.expect.nhtsa_fcw.required})"
            )
        return self

    @property
    def ticks_per_step(self) -> int:
        """Physics ticks per decision step."""
        return self.physics_hz // self.fps

    @property
    def friction_mu(self) -> float:
        return self.conditions.friction_mu

    def content_hash(self) -> str:
        """SHA-256 (first 16 hex digits) of the canonical JSON of everything that defines the scenario (fields added
        later left out at their neutral value, :data:`HASH_NEUTRAL`)."""
        return _canonical_hash(_hash_view(self.model_dump(mode="json")))

    def simulation_hash(self) -> str:
        """Hash (as :meth:`content_hash`) of what the simulation depends on: the scenario without its names (id,
        suite, description, sweep params) and its expectations. Keys baseline caches and clips; ``testbed compare``
        gates on a change."""
        return _canonical_hash(_hash_view(self.model_dump(mode="json",
                                                          exclude={"id", "suite", "description", "params", "expect"})))

    def expectations_hash(self) -> str:
        """Hash (as :meth:`content_hash`) of the expectations alone (``expect``)."""
        return _canonical_hash(self.expect.model_dump(mode="json"))


HASH_NEUTRAL: dict[str, dict[str, object]] = {"actors": {"sync": None, "oncoming": False},
                                              "actors.obstruction": {"behind": None, "along": "road"},
                                              "actors.obstruction.behind": {"behind": None},
                                              "actors.events.do": {"set_speed": None},
                                              "ego": {"turn_shape": None}}
"""Fields added after scenario hashes were first recorded (per list item of the scenario's dump, by its dotted path:
each actor, each actor event's action), and the value at which they change nothing. :meth:`Scenario.content_hash`
and :meth:`Scenario.simulation_hash` leave them out there, so the clips, baseline caches, archives and ``testbed
compare`` gates keyed by the hashes of scenarios that do not use them stay valid."""


def _hash_view(dump: dict) -> dict:
    """``dump`` (a scenario's JSON dump, changed in place and returned) without the :data:`HASH_NEUTRAL` fields at
    their neutral value."""
    for path, neutral in HASH_NEUTRAL.items():
        for item in _items_at(dump, path.split(".")):
            for name, value in neutral.items():
                if name in item and item[name] == value:
                    del item[name]
    return dump


def _items_at(node: object, keys: list[str]) -> list[dict]:
    """The mappings a dotted path reaches in a dump, lists expanded at every step."""
    if isinstance(node, list):
        return [found for x in node for found in _items_at(x, keys)]
    if not isinstance(node, dict):
        return []
    return _items_at(node.get(keys[0]), keys[1:]) if keys else [node]


def _canonical_hash(data: object) -> str:
    """SHA-256 (first 16 hex digits) of the canonical JSON of ``data``."""
    return hashlib.sha256(json.dumps(data, sort_keys=True, separators=(",", ":")).encode()).hexdigest()[:16]


class SuiteFile(_Model):
    """Top level of a suite file, before expansion (used for the JSON schema and the top-level keys)."""

    suite: str = Field(min_length=1, max_length=100, pattern=r"^[A-Za-z0-9_.\-]+$")
    description: str = ""
    defaults: dict = Field(default_factory=dict)
    scenarios: list[dict] = Field(min_length=1)
