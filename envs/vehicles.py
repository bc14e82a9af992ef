"""Ego and scripted actor vehicles on highway-env's vehicle classes.

* :class:`EgoVehicle` keeps highway-env's lane-keeping steering; its longitudinal acceleration is commanded by
  the environment every physics tick (nominal driver or brake actuator).
* :class:`ActorVehicle` is highway-env's IDM vehicle with scripted longitudinal modes (brake, accelerate, cross),
  smooth timed lane changes, a lateral offset (Euro NCAP overlap), brake lights and indicators.
* :class:`ObstacleBody` is a static solid object.

Real dimensions per type replace highway-env's 5 × 2 m default. No vehicle ever reverses (highway-env's
``MIN_SPEED`` is -40 m/s). The IDM constants are class attributes of :class:`ActorVehicle` itself, so a
highway-env environment that mutates :class:`IDMVehicle` (``intersection-v*`` does) cannot change our episodes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from highway_env.road.road import LaneIndex, Road
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle
from highway_env.vehicle.objects import Obstacle, RoadObject

from envs.scenario import ActorConfig
from envs.truth import ActorKind, Indicator

KMH = 1.0 / 3.6
"""km/h → m/s."""


@dataclass(frozen=True)
class Dimensions:
    """Body size [m]."""

    length_m: float
    width_m: float
    height_m: float


DIMENSIONS: dict[str, Dimensions] = {
    "car": Dimensions(4.5, 1.8, 1.5),  # mid-size car (Euro NCAP's GVT target is 4.02 × 1.71 m)
    "truck": Dimensions(12.0, 2.55, 3.8),  # rigid truck at the EU width limit
    "motorcycle": Dimensions(2.2, 0.8, 1.4),
    "obstacle": Dimensions(2.0, 2.0, 1.0),  # highway-env's obstacle footprint
    # Euro NCAP's VRU targets (AEB VRU test protocol, target specifications): length along the way it faces
    "pedestrian": Dimensions(0.32, 0.5, 1.8),  # EPTa adult: 1.8 m tall, shoulders 0.5 m
    "pedestrian-child": Dimensions(0.24, 0.34, 1.15),  # EPTc child (about 6 years): 1.15 m
    "cyclist": Dimensions(1.9, 0.6, 1.8),  # EBTa: bicycle 1.9 m with handlebar 0.6 m, adult rider
}
"""Body size per body key (the actor type; ``pedestrian-child`` for a child, :attr:`ActorConfig.body`)."""

def restore_highway_env_globals() -> None:
    """Put highway-env's :class:`IDMVehicle` class constants back to their defaults (undoes ``intersection-v*``)."""
    for name, value in IDM_DEFAULTS.items():
        setattr(IDMVehicle, name, value)


def _smoothstep(tau: float) -> tuple[float, float]:
    """Quintic 0→1 profile on tau in [0, 1] and its derivative (zero slope and curvature at both ends)."""
    tau = min(max(tau, 0.0), 1.0)
    return tau**3 * (10 - 15 * tau + 6 * tau**2), 30 * tau**2 * (1 - tau) ** 2


def _clamp(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def steer_to(vehicle: ControlledVehicle, lane_index: LaneIndex, lat_ref_m: float = 0.0, lat_rate_ms: float = 0.0,
             against: bool = False) -> float:
    """highway-env's cascaded lateral-position → heading → steering controller (``ControlledVehicle``'s gains),
    tracking a lateral offset reference ``lat_ref_m`` [m, + right of the lane's direction] moving at
    ``lat_rate_ms`` [m/s]; scalar math, since this runs for every vehicle every tick. ``against``: the vehicle
    drives the lane the other way (an oncoming actor): it looks ahead toward the lane's start and aims at the
    lane's heading + π, turning the other way for the same lateral correction. Returns the steering angle [rad]."""
    lane = vehicle.road.network.get_lane(lane_index)
    s, lat = lane.local_coordinates(vehicle.position)
    speed = vehicle.speed if abs(vehicle.speed) > 1e-2 else 1e-2
    lateral_speed = lat_rate_ms - vehicle.KP_LATERAL * (lat - lat_ref_m)
    sign = -1.0 if against else 1.0
    heading_ref = float(lane.heading_at(s + sign * vehicle.speed * vehicle.TAU_PURSUIT)) \
        + (math.pi if against else 0.0) + sign * _clamp(
            math.asin(_clamp(lateral_speed / speed, -1.0, 1.0)), -math.pi / 4, math.pi / 4)
    heading_rate = vehicle.KP_HEADING * ((heading_ref - vehicle.heading + math.pi) % (2 * math.pi) - math.pi)
    slip = math.asin(_clamp(vehicle.LENGTH / 2 / speed * heading_rate, -1.0, 1.0))
    limit = vehicle.MAX_STEERING_ANGLE
    return _clamp(math.atan(2 * math.tan(slip)), -limit, limit)


class _Body:
    """Testbed identity of a highway-env object: id, kind, dimensions, colour; cheaper lane bookkeeping."""

    actor_id: str
    kind: ActorKind
    height_m: float
    color_rgb: tuple[int, int, int]
    # highway-env's state of the object this mixes into (its classes carry no type information)
    road: Any
    lane: Any
    lane_index: LaneIndex
    position: np.ndarray
    heading: float
    speed: float

    def _init_body(self, actor_id: str, kind: ActorKind, color_rgb, body: str) -> None:
        """Set identity and real dimensions (before highway-env's constructor reads LENGTH / WIDTH)."""
        dims = DIMENSIONS[body]
        r, g, b = (int(c) for c in color_rgb)
        self.actor_id, self.kind, self.color_rgb = actor_id, kind, (r, g, b)
        self.LENGTH, self.WIDTH, self.height_m = dims.length_m, dims.width_m, dims.height_m

    def on_state_update(self) -> None:
        """Track the closest lane as highway-env does, but among the lanes leaving the current lane's start and
        end nodes only (a vehicle cannot jump elsewhere within one tick); highway-env scans the whole network
        every tick, which is most of a tick's cost at an intersection."""
        if not self.road:
            return
        graph = self.road.network.graph
        _from, _to, _ = self.lane_index
        best, best_d = self.lane_index, math.inf
        for node in (_from, _to):
            for dest, lanes in graph.get(node, {}).items():
                for i, lane in enumerate(lanes):
                    d = lane.distance_with_heading(self.position, self.heading)
                    if d < best_d:
                        best, best_d = (node, dest, i), d
        self.lane_index = best
        self.lane = self.road.network.get_lane(best)


class EgoVehicle(_Body, ControlledVehicle):
    """The vehicle under test: highway-env lane keeping, longitudinal acceleration set by :attr:`accel_cmd_ms2`.

    :param physics_hz: tick rate, for the no-reversing clamp
    :param body: ``car`` or ``truck`` (dimensions)
    """

    MAX_SPEED = 70.0
    MIN_SPEED = 0.0

    def __init__(self, road: Road, position, heading: float, speed: float, physics_hz: int,
                 body: str = "car", color_rgb=(40, 110, 200), route=None) -> None:
        self._init_body("ego", "ego", color_rgb, body)
        super().__init__(road, position, heading, speed, route=route)
        self.dt = 1.0 / physics_hz
        self.accel_cmd_ms2 = 0.0
        self.contact: RoadObject | None = None
        self.contact_depth: np.ndarray | None = None

    def act(self, action=None) -> None:
        """Lane-keeping steering from highway-env, our acceleration (never below a stop within the tick)."""
        if self.crashed:
            return
        self.follow_road()
        self.action = {"steering": steer_to(self, self.target_lane_index),
                       "acceleration": max(self.accel_cmd_ms2, -self.speed / self.dt)}

    def step(self, dt: float) -> None:
        super().step(dt)
        self.speed = max(self.speed, 0.0)

    def handle_collisions(self, other: RoadObject, dt: float = 0) -> None:
        """highway-env's collision test; remembers the first body the ego touches.

        highway-env predicts contact one tick ahead (constant velocities) and records the predicted overlap as
        an impact displacement (half of it for vehicle pairs); :attr:`contact_depth` keeps that overlap vector
        so the environment can place the contact within the tick.
        """
        had_impact = self.impact is not None
        super().handle_collisions(other, dt)
        if self.contact is None and (self.crashed or (self.impact is not None and not had_impact)):
            self.contact = other
            if self.impact is not None and not had_impact:
                self.contact_depth = self.impact * (1.0 if isinstance(other, Obstacle) else 2.0)


class ActorVehicle(_Body, IDMVehicle):
    """A scripted road user.

    Between scripted modes it either keeps its speed exactly (``behavior="constant"``) or drives IDM
    (``"idm"``, desired speed = its current target speed, capped by the lane's speed limit).

    :param behavior: ``constant`` or ``idm``
    :param lateral_m: offset from the lane centre it holds [m], positive = right of the lane's direction
    :param oncoming: it drives its lane the other way (heading = the lane's + π), as :func:`steer_to` ``against``
    :param parked: stationary with brakes released (no brake lights)
    :param physics_hz: tick rate [Hz]
    """

    MAX_SPEED = 70.0
    MIN_SPEED = 0.0
    # highway-env 1.12.1's IDM / MOBIL constants, pinned on this class (see the module docstring)
    ACC_MAX = 6.0  # [m/s²]
    COMFORT_ACC_MAX = 3.0  # [m/s²]
    COMFORT_ACC_MIN = -5.0  # [m/s²]
    DISTANCE_WANTED = 5.0 + ControlledVehicle.LENGTH  # [m], centre distance; set per instance from its length
    TIME_WANTED = 1.5  # [s]
    DELTA = 4.0
    POLITENESS = 0.0
    LANE_CHANGE_MIN_ACC_GAIN = 0.2  # [m/s²]
    LANE_CHANGE_MAX_BRAKING_IMPOSED = 2.0  # [m/s²]
    LANE_CHANGE_DELAY = 1.0  # [s]

    def __init__(self, road: Road, position, heading: float, speed: float, *, actor_id: str, kind: ActorKind,
                 color_rgb, physics_hz: int, behavior: str = "constant", lateral_m: float = 0.0,
                 parked: bool = False, target_lane_index: LaneIndex | None = None, route=None,
                 lane_changes: bool = False, body: str | None = None, oncoming: bool = False) -> None:
        self._init_body(actor_id, kind, color_rgb, body or kind)
        self.oncoming = oncoming
        super().__init__(road, position, heading, speed, target_lane_index=target_lane_index,
                         target_speed=speed, route=route, enable_lane_change=lane_changes)
        self.target_speed = float(speed)  # highway-env treats 0 as "unset"; a stationary actor wants 0
        self.DISTANCE_WANTED = 5.0 + self.LENGTH
        self.dt = 1.0 / physics_hz
        self.behavior = behavior
        self.lateral_ref_m = float(lateral_m)
        self.brakes_held = speed == 0.0 and not parked
        self.indicator: Indicator = "off"
        self.indicator_until_s: float | None = None
        self.mode: tuple[str, float, float] | None = None  # (kind, |accel| [m/s²], end speed [m/s])
        self.pending_lane: int | None = None
        self.lane_change: tuple[LaneIndex, float, float, float] | None = None  # (target, lat0, t0, duration)
        self.lane_change_duration_s = 3.0
        self.now_s = 0.0

    # ---------------------------------------------------------------- scripted commands (called by the env)

    def command_speed_change(self, kind: str, accel_ms2: float, to_speed_ms: float) -> None:
        """Start braking / accelerating / crossing at ``accel_ms2`` [m/s², magnitude] to ``to_speed_ms``."""
        self.mode = (kind, abs(accel_ms2), to_speed_ms)
        if kind != "brake":
            self.brakes_held = False

    def command_lane_change(self, to_lane: int, duration_s: float) -> None:
        """Move to lane ``to_lane`` over ``duration_s``; deferred until the current road segment has that lane."""
        self.pending_lane, self.lane_change_duration_s = to_lane, duration_s
        self._try_start_lane_change()

    def command_signal(self, side: Indicator, until_s: float | None) -> None:
        self.indicator, self.indicator_until_s = side, until_s

    def _try_start_lane_change(self) -> None:
        if self.pending_lane is None:
            return
        _from, _to, _ = self.lane_index
        lanes = self.road.network.graph[_from][_to]
        if self.pending_lane >= len(lanes):
            return
        target = (_from, _to, self.pending_lane)
        lat0 = self.road.network.get_lane(target).local_coordinates(self.position)[1]
        self.lane_change = (target, lat0, self.now_s, self.lane_change_duration_s)
        self.target_lane_index = target
        self.pending_lane = None

    # ------------------------------------------------------------------------------------------ control

    def _lateral_reference(self) -> tuple[float, float]:
        """Reference offset from the target lane centre [m] and its rate [m/s]."""
        if self.lane_change is None:
            return self.lateral_ref_m, 0.0
        _, lat0, t0, duration = self.lane_change
        progress, rate = _smoothstep((self.now_s - t0) / duration)
        if progress >= 1.0:
            self.lane_change = None
            return self.lateral_ref_m, 0.0
        span = self.lateral_ref_m - lat0
        return lat0 + span * progress, span * rate / duration

    def _steer(self) -> float:
        lat_ref, lat_rate = self._lateral_reference()
        return steer_to(self, self.target_lane_index, lat_ref, lat_rate, self.oncoming)

    def _longitudinal(self) -> float:
        if self.mode is not None:
            kind, magnitude, end_speed = self.mode
            sign = -1.0 if kind == "brake" else 1.0
            if sign * (end_speed - self.speed) <= magnitude * self.dt:  # reaches the end speed within this tick
                self.mode = None
                self.target_speed = end_speed
                self.brakes_held = kind == "brake" and end_speed == 0.0
                return (end_speed - self.speed) / self.dt
            return sign * magnitude
        if self.behavior == "constant" or self.target_speed <= 0.0:
            return 0.0
        front, rear = self.road.neighbour_vehicles(self, self.lane_index)
        accel = self.acceleration(ego_vehicle=self, front_vehicle=front, rear_vehicle=rear)
        if self.lane_index != self.target_lane_index:
            front, rear = self.road.neighbour_vehicles(self, self.target_lane_index)
            accel = min(accel, self.acceleration(ego_vehicle=self, front_vehicle=front, rear_vehicle=rear))
        return _clamp(float(accel), -self.ACC_MAX, self.ACC_MAX)

    def act(self, action=None) -> None:
        if self.crashed:
            return
        if self.indicator_until_s is not None and self.now_s >= self.indicator_until_s:
            self.indicator, self.indicator_until_s = "off", None
        if not self.oncoming:  # one that drives a lane the other way never reaches the lane's end
            self.follow_road()
        self._try_start_lane_change()
        if self.enable_lane_change and self.lane_change is None:
            self.change_lane_policy()
        accel = max(self._longitudinal(), -self.speed / self.dt)
        self.action = {"steering": self._steer(), "acceleration": accel}

    def step(self, dt: float) -> None:
        super().step(dt)
        self.speed = max(self.speed, 0.0)


class PathActor(ActorVehicle):
    """A road user that moves along a straight line at its heading and never steers: pedestrians, cyclists, and
    any actor on a ``path`` across the road (:mod:`envs.sync` places it).

    Its speed follows the same scripted commands as any actor (``brake``, ``accelerate``, ``stop``, ``cross``);
    a path that starts from a standstill sets off by itself after ``start_s`` at ``start_accel_ms2`` up to
    ``cruise_ms`` unless a ``cross`` event is to start it.

    :param start_s: when it sets off [s] (None: it is moving from the start, or an event starts it)
    :param start_accel_ms2: its acceleration when it sets off [m/s²]
    :param cruise_ms: the speed it walks or rides at [m/s]
    """

    def __init__(self, road: Road, position, heading: float, speed: float, *, start_s: float | None = None,
                 start_accel_ms2: float = 1.0, cruise_ms: float = 0.0, **kwargs: Any) -> None:
        super().__init__(road, position, heading, speed, **kwargs)
        self.start_s, self.start_accel_ms2, self.cruise_ms = start_s, start_accel_ms2, cruise_ms
        self.brakes_held = False

    def command_speed_change(self, kind: str, accel_ms2: float, to_speed_ms: float) -> None:
        """As :meth:`ActorVehicle.command_speed_change`; any command cancels a pending start."""
        self.start_s = None
        super().command_speed_change(kind, accel_ms2, to_speed_ms)
        self.brakes_held = False

    def act(self, action=None) -> None:
        if self.crashed:
            return
        if self.start_s is not None and self.now_s + 1e-9 >= self.start_s:
            self.command_speed_change("cross", self.start_accel_ms2, self.cruise_ms)
        accel = max(self._longitudinal(), -self.speed / self.dt)
        self.brakes_held = False
        self.action = {"steering": 0.0, "acceleration": accel}


IDM_DEFAULTS: dict[str, float] = {
    name: getattr(ActorVehicle, name)
    for name in ("ACC_MAX", "COMFORT_ACC_MAX", "COMFORT_ACC_MIN", "DISTANCE_WANTED", "TIME_WANTED", "DELTA",
                 "POLITENESS", "LANE_CHANGE_MIN_ACC_GAIN", "LANE_CHANGE_MAX_BRAKING_IMPOSED", "LANE_CHANGE_DELAY")
}
"""highway-env's IDM/MOBIL defaults: the class constants ``intersection-v*`` overwrites on IDMVehicle process-wide."""


class ObstacleBody(_Body, Obstacle):
    """A static solid obstacle (debris, a barrier, a steel plate on the road)."""

    def __init__(self, road: Road, position, heading: float, *, actor_id: str, color_rgb) -> None:
        self._init_body(actor_id, "obstacle", color_rgb, "obstacle")
        super().__init__(road, position, heading, 0.0)
        self.brakes_held = False
        self.indicator: Indicator = "off"


def start_offset_m(cfg: ActorConfig, v_ego_ms: float, ego_length_m: float) -> float:
    """Centre-to-centre distance of a highway/merge actor ahead of the ego's centre [m], from its placement."""
    length = DIMENSIONS[cfg.body].length_m
    if cfg.offset_m is not None:
        return cfg.offset_m
    if cfg.gap_m is not None:
        gap = cfg.gap_m
    elif cfg.headway_s is not None:
        gap = cfg.headway_s * v_ego_ms
    else:
        assert cfg.ttc_s is not None  # the actor model requires one of gap_m, headway_s, ttc_s
        closing = v_ego_ms + cfg.speed_kmh * KMH if cfg.oncoming else v_ego_ms - cfg.speed_kmh * KMH
        gap = cfg.ttc_s * closing
    half = (ego_length_m + length) / 2
    return gap + half if gap >= 0 else gap - half
