"""Ground truth of one decision step: the typed contract between the simulator and everything downstream.

The scenario environment produces one :class:`StepTruth` per decision step (``fps`` per second). The dashcam
camera draws from it, anticipators read it (the oracles) or ignore it (learned models), braking policies use it
for their threat test, and the runner logs and scores it. Nothing downstream ever reads highway-env objects.

World frame follows highway-env: x along the road [m], y to the right of travel [m], heading from +x toward +y [rad].
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

ActorKind = Literal["ego", "car", "truck", "motorcycle", "obstacle", "pedestrian", "cyclist"]
Indicator = Literal["off", "left", "right", "hazard"]


@dataclass(frozen=True)
class VehicleState:
    """State of one road user at a decision step.

    :param actor_id: ``"ego"`` or the scenario's actor id
    :param kind: vehicle class; sets its real dimensions
    :param x_m: centre position along x [m]
    :param y_m: centre position along y [m]
    :param heading_rad: heading [rad]
    :param speed_ms: forward speed [m/s], never negative
    :param accel_ms2: longitudinal acceleration over the last decision step [m/s²], negative when braking
    :param length_m: body length [m]
    :param width_m: body width [m]
    :param height_m: body height [m]
    :param lane_id: index of the lane it occupies within its road segment (0 = leftmost)
    :param lane_index: highway-env lane index ``(from_node, to_node, id)``
    :param brake_light: brake lights lit (decelerating harder than 1 m/s², or stationary with brakes held)
    :param indicator: turn-indicator state commanded by a ``signal`` event (the camera does the blinking)
    :param color_rgb: body colour for the camera, RGB 0–255
    """

    actor_id: str
    kind: ActorKind
    x_m: float
    y_m: float
    heading_rad: float
    speed_ms: float
    accel_ms2: float
    length_m: float
    width_m: float
    height_m: float
    lane_id: int
    lane_index: tuple[str, str, int]
    brake_light: bool = False
    indicator: Indicator = "off"
    color_rgb: tuple[int, int, int] = (180, 180, 180)

    @property
    def velocity_ms(self) -> tuple[float, float]:
        """Velocity vector (vx, vy) [m/s]."""
        return (self.speed_ms * math.cos(self.heading_rad), self.speed_ms * math.sin(self.heading_rad))


@dataclass(frozen=True)
class Collision:
    """First contact of the ego with another body.

    :param time_s: simulation time of first contact [s], resolved to one physics tick
    :param actor_id: id of the body hit
    :param impact_speed_ms: norm of the velocity difference at first contact [m/s] (the relative impact speed)
    :param ego_speed_ms: ego speed at first contact [m/s]
    :param contact_x_m: the contact point along x [m]: the middle of where the two boxes overlap on the ego
    :param contact_y_m: the contact point along y [m]
    :param contact_lateral_m: the contact point's offset from the ego's centreline [m], positive to the right
        (the impact location; :func:`envs.sync.impact_pct_of` makes it a % of the ego's width)
    """

    time_s: float
    actor_id: str
    impact_speed_ms: float
    ego_speed_ms: float
    contact_x_m: float | None = None
    contact_y_m: float | None = None
    contact_lateral_m: float | None = None


@dataclass(frozen=True)
class StepTruth:
    """Everything that is true at one decision step.

    :param step: decision-step index, 0 at reset
    :param time_s: simulation time [s]
    :param ego: ego state
    :param actors: states of all other road users and obstacles (scripted actors first, then background traffic)
    :param lead_id: id of the in-path lead actor (nearest body ahead overlapping the ego's path), or None
    :param gap_m: bumper-to-bumper distance to the lead [m]; inf without a lead
    :param ttc_s: constant-velocity time to collision with the lead [s]; inf when not closing
    :param brake_demand_ms2: deceleration requested by the intervention this step [m/s²] (0 = none)
    :param brake_decel_ms2: deceleration the brake actuator delivered at the end of the step [m/s²]
    :param driver_decel_ms2: deceleration the nominal driver commanded over the step [m/s², >= 0] (0 when it
        accelerates or holds speed); the ego brakes at the larger of the two
    :param collision: first contact, if it has happened (at or before this step)
    """

    step: int
    time_s: float
    ego: VehicleState
    actors: tuple[VehicleState, ...]
    lead_id: str | None
    gap_m: float
    ttc_s: float
    brake_demand_ms2: float = 0.0
    brake_decel_ms2: float = 0.0
    driver_decel_ms2: float = 0.0
    collision: Collision | None = None

    @property
    def collided(self) -> bool:
        return self.collision is not None

    def actor(self, actor_id: str) -> VehicleState:
        """The actor with this id (``"ego"`` included)."""
        if actor_id == "ego":
            return self.ego
        for state in self.actors:
            if state.actor_id == actor_id:
                return state
        raise KeyError(actor_id)

    @property
    def lead(self) -> VehicleState | None:
        return None if self.lead_id is None else self.actor(self.lead_id)


@dataclass(frozen=True)
class Conditions:
    """Environmental conditions of an episode (constant over it)."""

    weather: Literal["clear", "rain", "fog", "snow"] = "clear"
    lighting: Literal["day", "dusk", "night_lit", "night_unlit"] = "day"
    surface: Literal["dry", "wet", "snow", "ice"] = "dry"


@dataclass(frozen=True)
class EpisodeInfo:
    """What is known about an episode at reset: handed to anticipators, cameras and policies.

    :param scenario_id: expanded scenario id
    :param suite: suite id
    :param family: scenario family (ccrs, ccrm, ccrb, cut-in, cut-out, crossing, merge, false-alarm, ...)
    :param seed: episode seed
    :param fps: decision rate [Hz]
    :param physics_hz: integration rate [Hz]
    :param duration_s: stop time [s]
    :param conditions: weather, lighting, surface
    :param friction_mu: tyre-road friction coefficient from the surface
    :param params: the scenario's sweep parameters (for reports)
    :param camera: the scenario's ``camera`` block (empty = defaults)
    """

    scenario_id: str
    suite: str
    family: str
    seed: int
    fps: int
    physics_hz: int
    duration_s: float
    conditions: Conditions
    friction_mu: float
    params: dict = field(default_factory=dict)
    camera: dict = field(default_factory=dict)
