"""ScenarioEnv: one scripted scenario on highway-env's road, vehicle and collision code, as a gymnasium env.

The action is the intervention's brake demand [m/s², >= 0]; with 0 the ego follows its nominal driver. While the
brake actuator (:mod:`envs.brake`) delivers deceleration the ego takes the harder of the two, acceleration =
min(driver's, −delivered): the brake adds to a braking driver, never replaces it (lane keeping stays).
One ``step`` is one decision step of ``physics_hz / fps`` physics ticks. The observation is a small float32
kinematic vector (:data:`OBS_FIELDS`); the full ground truth is ``info["truth"]`` (:class:`envs.truth.StepTruth`),
the episode's :class:`envs.truth.EpisodeInfo` is ``info["testbed_episode"]`` (not ``info["episode"]``: that key
belongs to Gymnasium's ``RecordEpisodeStatistics`` and SB3's ``Monitor``, which write their episode statistics
there and whose loggers read it back).

The in-path lead is the nearest body ahead (bumper gap along the ego's heading) that overlaps the ego's
straight-ahead path, or that is on a collision course within :data:`CONFLICT_HORIZON_S` (a crossing or cutting-in
vehicle); its TTC is the constant-velocity time until the two boxes first overlap (:func:`time_to_overlap`),
which is gap / closing speed for a body straight ahead. First contact is placed within its physics tick.

Episode end: ``terminated`` at the ego's first contact with any body, or once the ego has stopped and no body
is closing on it; ``truncated`` at ``duration_s``. The reward is minus the impact speed [m/s] at contact, 0
otherwise (a minimal signal for RL experiments; the runner scores episodes with its own metrics).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from envs.brake import BrakeActuator, BrakeConfig
from envs.drivers import Driver, make_driver
from envs.errors import InputError
from envs.road import APPROACH_CORNER, RoadLayout, build_road, route_pose
from envs.scenario import G_MS2, VRU_TYPES, ActorConfig, Scenario
from envs.sync import (
    APPROACH_SIDE,
    PathStart,
    approach_distance_m,
    approach_start,
    lane_lateral_m,
    obstruction_poses,
    path_start,
)
from envs.truth import Collision, Conditions, EpisodeInfo, StepTruth, VehicleState
from envs.vehicles import (
    DIMENSIONS,
    KMH,
    ActorVehicle,
    EgoVehicle,
    ObstacleBody,
    PathActor,
    restore_highway_env_globals,
    start_offset_m,
)

if TYPE_CHECKING:
    from highway_env.road.road import Road

Body = EgoVehicle | ActorVehicle | ObstacleBody
"""Any body on the road: the ego, a scripted or traffic vehicle, an obstacle."""

OBS_FIELDS = ("ego_speed_ms", "gap_m", "closing_speed_ms", "ttc_s", "lead_speed_ms", "ego_accel_ms2",
              "lane_offset_m", "brake_decel_ms2")
"""Names of the observation vector's entries, in order."""

OBS_LOW = np.array([0.0, 0.0, -80.0, 0.0, 0.0, -20.0, -10.0, 0.0], dtype=np.float32)
OBS_HIGH = np.array([80.0, 250.0, 80.0, 20.0, 80.0, 20.0, 10.0, 20.0], dtype=np.float32)
"""Observation bounds; ``gap_m`` and ``ttc_s`` are capped at their high bound (no lead / not closing)."""

MAX_DEMAND_MS2 = 20.0
"""Upper bound of the action space [m/s²]; the actuator caps it further at min(max_decel_ms2, mu*g)."""

BRAKE_LIGHT_DECEL_MS2 = 1.0
"""Brake lights are lit while decelerating harder than this [m/s²] (or stationary with brakes held)."""

CONFLICT_HORIZON_S = 5.0
"""A body beside the ego's path counts as its lead when a collision course meets it within this time [s]."""

STOPPED_MS = 0.01
"""The ego counts as stopped below this speed [m/s]."""

CLOSING_RANGE_M = 100.0
"""Bodies farther than this do not keep a stopped ego's episode alive [m]."""

VRU_RGB = ((60, 70, 140), (150, 40, 40), (40, 110, 70), (200, 160, 60))
"""Default clothing colours of pedestrians and cyclists, by index."""

OBSTRUCTION_RGB = (150, 150, 160)
"""Default colour of a parked obstruction vehicle."""

PALETTE = ((200, 60, 50), (230, 180, 40), (90, 160, 90), (150, 150, 160), (120, 80, 160), (30, 30, 30),
           (220, 220, 220), (170, 110, 60))
"""Default body colours of actors, by index."""


def _extent(length: float, width: float, rel_heading: float) -> tuple[float, float]:
    """Half-extents of a box along and across a reference direction, given its heading relative to it."""
    c, s = abs(math.cos(rel_heading)), abs(math.sin(rel_heading))
    return c * length / 2 + s * width / 2, s * length / 2 + c * width / 2


def contact_point(ego, body) -> tuple[float, float, float]:
    """Where two touching boxes meet: the middle of the overlap of the body's extent with the ego's, along and
    across the ego's heading (an extent that does not overlap yet, as one tick before contact, gives the ego's
    nearest edge). Returns (x [m], y [m]) in the world and the offset across the ego's centreline [m, + right]."""
    d = np.array([math.cos(ego.heading), math.sin(ego.heading)])
    n = np.array([-d[1], d[0]])
    rel = body.position - ego.position
    s, lat = float(rel @ d), float(rel @ n)
    ext_long, ext_lat = _extent(body.LENGTH, body.WIDTH, body.heading - ego.heading)

    def middle(centre: float, half: float, ego_half: float) -> float:
        lo, hi = max(centre - half, -ego_half), min(centre + half, ego_half)
        if lo <= hi:
            return 0.5 * (lo + hi)
        return ego_half if centre > 0 else -ego_half

    along, across = middle(s, ext_long, ego.LENGTH / 2), middle(lat, ext_lat, ego.WIDTH / 2)
    x, y = ego.position + along * d + across * n
    return float(x), float(y), across


def time_to_overlap(ego, body) -> float:
    """Constant-velocity time to collision of two boxes [s]: the first time t >= 0 at which the ego's and the
    body's rectangles overlap if both keep their velocity vectors (separating-axis test on the four box axes,
    each giving a linear overlap interval in t); 0 if they overlap now, inf if they never will. For a body
    straight ahead in the ego's lane this is gap / closing speed."""
    rx, ry = (float(x) for x in body.position - ego.position)
    vx, vy = (float(x) for x in body.velocity - ego.velocity)
    ce, se = math.cos(ego.heading), math.sin(ego.heading)
    cb, sb = math.cos(body.heading), math.sin(body.heading)
    t_in, t_out = 0.0, math.inf
    for ax, ay in ((ce, se), (-se, ce), (cb, sb), (-sb, cb)):
        radius = (abs(ax * ce + ay * se) * ego.LENGTH + abs(-ax * se + ay * ce) * ego.WIDTH
                  + abs(ax * cb + ay * sb) * body.LENGTH + abs(-ax * sb + ay * cb) * body.WIDTH) / 2
        centre = ax * rx + ay * ry
        rate = ax * vx + ay * vy
        if abs(rate) < 1e-12:
            if abs(centre) >= radius:
                return math.inf
            continue
        a, b = (-radius - centre) / rate, (radius - centre) / rate
        t_in, t_out = max(t_in, min(a, b)), min(t_out, max(a, b))
        if t_in >= t_out:
            return math.inf
    return t_in


class ScenarioEnv(gym.Env):
    """A scripted scenario as a gymnasium environment.

    :param scenario: the validated scenario
    :param driver: nominal longitudinal driver of the ego (default: the scenario's ``ego.driver``)
    :param render_mode: unused (the dashcam lives in :mod:`envs.camera`)
    """

    metadata = {"render_modes": []}

    def __init__(self, scenario: Scenario, driver: Driver | None = None, render_mode: str | None = None) -> None:
        super().__init__()
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario must be an envs.scenario.Scenario (got {type(scenario).__name__})")
        self.scenario = scenario
        self.render_mode = render_mode
        self.driver: Driver = driver or make_driver(
            scenario.ego.driver, (scenario.ego.target_speed_kmh or scenario.ego.speed_kmh) * KMH)
        self.action_space = spaces.Box(0.0, MAX_DEMAND_MS2, shape=(1,), dtype=np.float32)
        self.observation_space = spaces.Box(OBS_LOW, OBS_HIGH, dtype=np.float32)
        self.dt = 1.0 / scenario.physics_hz
        self.step_dt = 1.0 / scenario.fps
        self._end_tick = int(round(scenario.duration_s * scenario.physics_hz))
        self._seed = scenario.seed
        self._seeded = False
        self._ready = False  # reset() has built an episode
        # The episode's state, built by reset(): declared here with its types.
        self.layout: RoadLayout
        self.road: Road
        self.brake: BrakeActuator
        self.ego: EgoVehicle
        self.bodies: list[Body] = []
        self._scripted: list[ActorVehicle | ObstacleBody] = []
        self._scripted_vehicles: list[ActorVehicle] = []
        self._by_id: dict[str, Body] = {}
        self._events: dict[str, list[Any]] = {}
        self._prev_speed: dict[str, float] = {}
        self._lead_body: Body | None = None
        self._collision: Collision | None = None
        self._tick = self._step = 0
        self._demand = self._delivered = self._driver_decel = 0.0
        self.episode: EpisodeInfo
        self.truth: StepTruth
        self._obs: np.ndarray

    # ------------------------------------------------------------------------------------------ gym API

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Build the road and vehicles. ``options["brake"]``: a :class:`BrakeConfig` or a dict of its fields
        (default ``BrakeConfig()``: 0.1 s latency, 40 m/s³ jerk, 9.81 m/s² system limit).
        Without a seed the first reset uses the scenario's ``seed``; later ones continue the generator."""
        if seed is None and not self._seeded:
            seed = self.scenario.seed
        super().reset(seed=seed)
        if seed is not None:
            self._seed, self._seeded = int(seed), True
        options = options or {}
        brake = options.get("brake", BrakeConfig())
        if isinstance(brake, dict):
            brake = BrakeConfig(**brake)
        if not isinstance(brake, BrakeConfig):
            raise TypeError(f"options['brake'] must be a BrakeConfig or its fields as a dict (got {type(brake).__name__})")
        sc = self.scenario
        restore_highway_env_globals()
        self.layout = build_road(sc.road, self.np_random)
        self.road = self.layout.road
        self.brake = BrakeActuator(brake, sc.friction_mu, sc.physics_hz)
        self._build_vehicles()
        self._tick = 0
        self._step = 0
        self._demand = 0.0
        self._delivered = 0.0
        self._driver_decel = 0.0
        self._collision = None
        self._prev_speed = {b.actor_id: b.speed for b in self.bodies}
        self._events = {a.actor_id: list(cfg.events) for a, cfg in zip(self._scripted, sc.actors)}
        self.episode = EpisodeInfo(
            scenario_id=sc.id, suite=sc.suite, family=sc.family, seed=self._seed, fps=sc.fps,
            physics_hz=sc.physics_hz, duration_s=sc.duration_s, conditions=Conditions(**sc.conditions.model_dump()),
            friction_mu=sc.friction_mu, params=dict(sc.params), camera=sc.camera.model_dump())
        self.driver.reset(self.episode)
        self.truth = self._make_truth()
        obs = self._observe()
        self._obs = obs
        self._ready = True
        return obs, {"truth": self.truth, "testbed_episode": self.episode}

    def step(self, action):
        if not self._ready:
            raise RuntimeError("call reset() before step()")
        demand = float(np.asarray(action, dtype=np.float64).reshape(-1)[0])
        if not math.isfinite(demand):
            raise ValueError(f"brake demand must be finite (got {demand})")
        self._demand = min(max(demand, 0.0), MAX_DEMAND_MS2)
        cap = self.scenario.friction_mu * G_MS2
        driver_accel = float(np.clip(self.driver.accel_ms2(self._obs, self.truth), -cap, cap))
        self._driver_decel = max(0.0, -driver_accel)
        for _ in range(self.scenario.ticks_per_step):
            if self._collision is not None or self._tick >= self._end_tick:
                break
            self._physics_tick(driver_accel)
        self._step += 1
        self.truth = self._make_truth()
        obs = self._observe()
        self._obs = obs
        terminated = self._collision is not None or self._stopped_and_clear()
        truncated = not terminated and self._tick >= self._end_tick
        reward = -self._collision.impact_speed_ms if self._collision is not None else 0.0
        info = {"truth": self.truth, "testbed_episode": self.episode}
        return obs, float(reward), bool(terminated), bool(truncated), info

    # -------------------------------------------------------------------------------------- simulation

    def _physics_tick(self, driver_accel: float) -> None:
        now = self._tick / self.scenario.physics_hz
        for actor in self._scripted_vehicles:
            actor.now_s = now
        self._fire_events(now)
        level = self.brake.tick(self._demand)
        ego = self.ego
        if level > 0.0:
            self._delivered = min(level, ego.speed / self.dt)
            ego.accel_cmd_ms2 = min(driver_accel, -level)
        else:
            self._delivered = 0.0
            ego.accel_cmd_ms2 = driver_accel
        self.road.act()
        self.road.step(self.dt)
        self._tick += 1
        if ego.crashed and self._collision is None:
            other = ego.contact
            assert other is not None  # a crashed ego has recorded what it hit
            rel = ego.velocity - other.velocity
            x, y, lateral = contact_point(ego, other)
            self._collision = Collision(time_s=self._contact_time(rel), actor_id=other.actor_id,
                                        impact_speed_ms=float(np.hypot(*rel)), ego_speed_ms=float(ego.speed),
                                        contact_x_m=x, contact_y_m=y, contact_lateral_m=lateral)

    def _contact_time(self, rel_velocity: np.ndarray) -> float:
        """Time of first contact within the tick that just ended: its end, less the predicted overlap depth over
        the closing speed along the overlap axis (when highway-env predicted the contact)."""
        t_end = self._tick / self.scenario.physics_hz
        depth = self.ego.contact_depth
        if depth is None or not np.any(depth):
            return t_end
        norm = float(np.hypot(*depth))
        closing = abs(float(rel_velocity @ depth)) / norm
        if closing <= 1e-9:
            return t_end
        return t_end - min(norm / closing, self.dt)

    def _fire_events(self, now: float) -> None:
        for actor in self._scripted_vehicles:
            pending = self._events.get(actor.actor_id)
            if not pending:
                continue
            remaining = []
            for event in pending:
                if self._triggered(event.when, actor, now):
                    self._apply(event.do, actor, now)
                else:
                    remaining.append(event)
            self._events[actor.actor_id] = remaining

    def _triggered(self, when, actor: ActorVehicle, now: float) -> bool:
        kind = when.kind
        if kind == "time_s":
            return now + 1e-9 >= when.time_s
        if kind == "ego_speed_kmh_below":
            return self.ego.speed / KMH < when.ego_speed_kmh_below
        if kind == "gap_m_below":
            ref = self.ego if when.ref == "ego" else self._by_id[when.ref]
            return abs(self._signed_gap(ref, actor)) < when.gap_m_below
        return time_to_overlap(self.ego, actor) < when.ttc_s_below

    def _apply(self, do, actor: ActorVehicle, now: float) -> None:
        kind = do.kind
        if kind == "brake":
            actor.command_speed_change("brake", do.brake.decel_ms2, do.brake.to_speed_kmh * KMH)
        elif kind == "accelerate":
            actor.command_speed_change("accelerate", do.accelerate.accel_ms2, do.accelerate.to_speed_kmh * KMH)
        elif kind == "cross":
            actor.command_speed_change("cross", do.cross.accel_ms2, do.cross.speed_kmh * KMH)
        elif kind == "stop":
            actor.command_speed_change("brake", do.stop.decel_ms2, 0.0)
        elif kind == "set_speed":  # an unbounded rate: the end speed is reached within this physics tick
            speed_ms = do.set_speed.speed_kmh * KMH
            actor.command_speed_change("brake" if speed_ms < actor.speed else "accelerate", math.inf, speed_ms)
        elif kind == "change_lane":
            actor.command_lane_change(do.change_lane.to_lane, do.change_lane.duration_s)
        else:
            until = None if do.signal.duration_s is None else now + do.signal.duration_s
            actor.command_signal(do.signal.side, until)

    def _signed_gap(self, ref, body) -> float:
        """Bumper-to-bumper gap from ``ref`` to ``body`` along the ego's heading [m]; negative when behind."""
        direction = self.ego.direction
        s = float(np.dot(body.position - ref.position, direction))
        ext_ref = _extent(ref.LENGTH, ref.WIDTH, ref.heading - self.ego.heading)[0]
        ext_body = _extent(body.LENGTH, body.WIDTH, body.heading - self.ego.heading)[0]
        return math.copysign(max(abs(s) - ext_ref - ext_body, 0.0), s)

    def _stopped_and_clear(self) -> bool:
        ego = self.ego
        if ego.speed >= STOPPED_MS or self._step == 0:
            return False
        for body in self.bodies[1:]:
            rel = body.position - ego.position
            dist = float(np.hypot(*rel))
            if dist < CLOSING_RANGE_M and float(np.dot(rel, body.velocity - ego.velocity)) < -0.1 * dist:
                return False
        return True

    # ---------------------------------------------------------------------------------------- building

    def _build_vehicles(self) -> None:
        sc, layout, road = self.scenario, self.layout, self.road
        ego_cfg = sc.ego
        v_ego = ego_cfg.speed_kmh * KMH
        ego_len = DIMENSIONS[ego_cfg.type].length_m
        if layout.kind == "intersection":
            pos, heading, index = layout.approach_pose(0, ego_cfg.distance_m, ego_len)
        else:
            pos, heading, index = layout.pose_on_lane(ego_cfg.lane, ego_cfg.x_m)
        self.ego = EgoVehicle(road, pos, heading, v_ego, sc.physics_hz, body=ego_cfg.type)
        self.ego.target_lane_index = index
        if layout.kind == "intersection" and ego_cfg.turn_shape is not None:
            self.ego.route = layout.add_turn_path(0, ego_cfg.turn, ego_cfg.turn_shape)
            self.ego.target_lane_index = self.ego.route[0]
        elif layout.kind == "intersection":
            self.ego.plan_route_to(layout.exit_node(0, ego_cfg.turn))
        road.vehicles.append(self.ego)
        self._scripted = []
        self._scripted_vehicles = []
        for i, cfg in enumerate(sc.actors):
            body = self._make_actor(i, cfg, v_ego, ego_len)
            self._scripted.append(body)
            if isinstance(body, ObstacleBody):
                road.objects.append(body)
            else:
                road.vehicles.append(body)
                self._scripted_vehicles.append(body)
        obstructions = [v for cfg, body in zip(sc.actors, self._scripted) if cfg.obstruction
                        for v in self._make_obstructions(cfg, body)]
        road.vehicles.extend(obstructions)
        traffic = self._make_traffic()
        self.bodies = [self.ego, *self._scripted, *obstructions, *traffic]
        self._by_id = {b.actor_id: b for b in self.bodies}

    def _make_actor(self, i: int, cfg: ActorConfig, v_ego: float, ego_len: float):
        layout, road, sc = self.layout, self.road, self.scenario
        length = DIMENSIONS[cfg.body].length_m
        color = cfg.color_rgb or (VRU_RGB[i % len(VRU_RGB)] if cfg.type in VRU_TYPES else PALETTE[i % len(PALETTE)])
        speed = cfg.speed_kmh * KMH
        if cfg.moves_straight:
            return self._make_path_actor(cfg, color, v_ego, ego_len)
        lateral = cfg.lateral_m
        if cfg.approach is not None:
            corner = APPROACH_CORNER[cfg.approach]
            distance_m = approach_distance_m(cfg, sc.ego, layout.lane_width_m)
            pos, heading, index = layout.approach_pose(corner, distance_m, length)
        else:
            assert cfg.lane is not None  # the scenario model requires a lane without an approach
            x = self.ego.position[0] + start_offset_m(cfg, v_ego, ego_len)
            lateral = lane_lateral_m(cfg, sc.ego.lane, layout.lane_width_m, self.ego.WIDTH)
            pos, heading, index = layout.pose_on_lane(cfg.lane, x, lateral)
        if cfg.type == "obstacle":
            return ObstacleBody(road, pos, heading, actor_id=cfg.id, color_rgb=color)
        if cfg.oncoming:
            heading += math.pi
        actor = ActorVehicle(road, pos, heading, speed, actor_id=cfg.id, kind=cfg.type, color_rgb=color,
                             physics_hz=sc.physics_hz, behavior=cfg.behavior, lateral_m=lateral,
                             parked=cfg.parked, target_lane_index=index, oncoming=cfg.oncoming)
        if cfg.approach is not None:
            actor.plan_route_to(layout.exit_node(APPROACH_CORNER[cfg.approach], cfg.turn))
        return actor

    def _ego_geometry(self) -> dict[str, float]:
        """The ego's initial pose, speed and size, as :func:`envs.sync.path_start` takes them."""
        ego = self.ego
        return {"ego_x_m": float(ego.position[0]), "ego_y_m": float(ego.position[1]),
                "ego_heading_rad": float(ego.heading), "ego_speed_ms": float(ego.speed),
                "ego_length_m": float(ego.LENGTH), "ego_width_m": float(ego.WIDTH)}

    def _ego_pose_at(self) -> Callable[[float], tuple[float, float, float]] | None:
        """For an ego that turns along its ``turn_shape``: its pose after driving a distance [m] from where it starts
        (:func:`envs.road.route_pose`), for :func:`envs.sync.path_start`; None for one driving our lanes."""
        if self.scenario.ego.turn_shape is None:
            return None
        network, route, start = self.road.network, list(self.ego.route), np.array(self.ego.position, dtype=float)
        return lambda d: route_pose(network, route, start, d)

    def _make_path_actor(self, cfg: ActorConfig, color, v_ego: float, ego_len: float) -> PathActor:
        """A road user moving straight: on a synchronised ``path`` across the road, or along its lane."""
        dims, speed, sc = DIMENSIONS[cfg.body], cfg.speed_kmh * KMH, self.scenario
        common = {"actor_id": cfg.id, "kind": cfg.type, "color_rgb": color, "physics_hz": sc.physics_hz,
                  "body": cfg.body}
        if cfg.path is not None:
            start = path_start(cfg.path, speed, dims.length_m, dims.width_m, **self._ego_geometry(),
                               ego_pose_at=self._ego_pose_at())
            waits = cfg.path.accel_ms2 is not None or cfg.path.delay_s > 0
            by_event = any(e.do.kind == "cross" for e in cfg.events)
            # no acceleration given: a step start, reached within one physics tick
            accel = math.inf if cfg.path.accel_ms2 is None else cfg.path.accel_ms2
            return PathActor(self.road, np.array([start.x_m, start.y_m]), start.heading_rad, 0.0 if waits else speed,
                             start_s=cfg.path.delay_s if waits and not by_event else None,
                             start_accel_ms2=accel, cruise_ms=speed, **common)
        assert cfg.lane is not None  # the actor model requires a lane without a path or an approach
        lateral = lane_lateral_m(cfg, sc.ego.lane, self.layout.lane_width_m, self.ego.WIDTH)
        x = self.ego.position[0] + start_offset_m(cfg, v_ego, ego_len)
        pos, heading, index = self.layout.pose_on_lane(cfg.lane, x, lateral)
        if cfg.oncoming:  # walking or riding toward the ego
            heading += math.pi
        return PathActor(self.road, pos, heading, speed, target_lane_index=index, **common)

    def _make_obstructions(self, cfg: ActorConfig, body: ActorVehicle | PathActor) -> list[ActorVehicle]:
        """The parked vehicles that hide a crossing actor's start (:class:`envs.scenario.ObstructionConfig`; ``body``
        is the actor as built): ids ``<actor>-obstruction``, ``<actor>-obstruction-behind``, ... (its ``parked()``)."""
        ob, dims = cfg.obstruction, DIMENSIONS[cfg.body]
        assert ob is not None  # called for actors with an obstruction
        start, side = self._crossing_start(cfg, body)
        poses = obstruction_poses(start, side, ob, dims.length_m, dims.width_m, **self._ego_geometry())
        return [ActorVehicle(self.road, np.array([x, y]), heading, 0.0, actor_id=f"{cfg.id}-{name}", kind=kind,
                             color_rgb=rgb or OBSTRUCTION_RGB, physics_hz=self.scenario.physics_hz, parked=True,
                             target_lane_index=self.road.network.get_closest_lane_index(np.array([x, y]), heading))
                for (name, _type, rgb), (kind, x, y, heading) in zip(ob.parked(), poses)]

    def _crossing_start(self, cfg: ActorConfig, body: ActorVehicle | PathActor) -> tuple[PathStart, str]:
        """Where a crossing actor starts and meets the ego's way, and its side (``near``: from the right): its path's
        (:func:`envs.sync.path_start`), or an intersection approach's (:func:`envs.sync.approach_start`)."""
        dims = DIMENSIONS[cfg.body]
        if cfg.path is not None:
            start = path_start(cfg.path, cfg.speed_kmh * KMH, dims.length_m, dims.width_m, **self._ego_geometry(),
                               ego_pose_at=self._ego_pose_at())
            return start, cfg.path.side
        assert cfg.approach in APPROACH_SIDE  # the actor model allows an obstruction with a path or these approaches
        ego = self._ego_geometry()
        start = approach_start(float(body.position[0]), float(body.position[1]), float(body.heading),
                               ego_x_m=ego["ego_x_m"], ego_y_m=ego["ego_y_m"], ego_heading_rad=ego["ego_heading_rad"])
        return start, APPROACH_SIDE[cfg.approach]

    def _make_traffic(self) -> list[ActorVehicle]:
        cfg, sc, layout = self.scenario.traffic, self.scenario, self.layout
        if cfg.count == 0:
            return []
        lanes = cfg.lanes if cfg.lanes is not None else [i for i in range(layout.lanes) if i != sc.ego.lane]
        lanes = lanes or [sc.ego.lane]
        length = DIMENSIONS["car"].length_m
        occupied = [(b.lane_index[2], b.position[0], b.LENGTH) for b in self.road.vehicles + self.road.objects]
        rng = self.np_random
        placed: list[ActorVehicle] = []
        for n in range(cfg.count):
            for _ in range(200):
                lane = int(lanes[int(rng.integers(len(lanes)))])
                x = float(self.ego.position[0] + rng.uniform(*cfg.x_range_m))
                if layout.lane_at(lane, x) is None:
                    continue
                if all(lid != lane or abs(x - ox) - (length + olen) / 2 >= cfg.min_spacing_m
                       for lid, ox, olen in occupied):
                    break
            else:
                raise InputError(f"cannot place {cfg.count} vehicles with min_spacing_m={cfg.min_spacing_m:g} "
                                 f"in x_range_m={list(cfg.x_range_m)} (placed {n})", field="traffic.count")
            speed = float(rng.uniform(*cfg.speed_kmh)) * KMH
            pos, heading, index = layout.pose_on_lane(lane, x)
            vehicle = ActorVehicle(self.road, pos, heading, speed, actor_id=f"traffic-{n}", kind="car",
                                   color_rgb=PALETTE[(n + 3) % len(PALETTE)], physics_hz=sc.physics_hz,
                                   behavior="idm", target_lane_index=index, lane_changes=cfg.lane_changes)
            self.road.vehicles.append(vehicle)
            occupied.append((lane, x, length))
            placed.append(vehicle)
        self._scripted_vehicles.extend(placed)
        return placed

    # ------------------------------------------------------------------------------------------- truth

    def _state(self, body) -> VehicleState:
        prev = self._prev_speed.get(body.actor_id, body.speed)
        accel = (body.speed - prev) / self.step_dt if self._step else 0.0
        stationary = body.speed < STOPPED_MS
        if body is self.ego:
            held = stationary and self.brake.level_ms2 > 0.0
        else:
            held = stationary and body.brakes_held
        index = body.lane_index
        return VehicleState(
            actor_id=body.actor_id, kind=body.kind, x_m=float(body.position[0]), y_m=float(body.position[1]),
            heading_rad=float(body.heading), speed_ms=float(body.speed), accel_ms2=float(accel),
            length_m=float(body.LENGTH), width_m=float(body.WIDTH), height_m=float(body.height_m),
            lane_id=int(index[2]), lane_index=(str(index[0]), str(index[1]), int(index[2])),
            brake_light=bool(accel < -BRAKE_LIGHT_DECEL_MS2 or held) and body.kind not in VRU_TYPES,
            indicator=getattr(body, "indicator", "off"), color_rgb=body.color_rgb)

    def _lead(self) -> tuple[Body | None, float, float]:
        """The lead: the nearest body ahead (by bumper gap along the ego's heading) that overlaps the ego's
        straight-ahead path now or is on a collision course within :data:`CONFLICT_HORIZON_S` (crossing,
        cutting in); with its gap [m] and constant-velocity TTC [s] (:func:`time_to_overlap`)."""
        ego = self.ego
        d = ego.direction
        n = np.array([-d[1], d[0]])
        best, best_gap, best_ttc = None, math.inf, math.inf
        for body in self.bodies[1:]:
            rel = body.position - ego.position
            s = float(rel @ d)
            if s <= 0.0:
                continue
            ext_long, ext_lat = _extent(body.LENGTH, body.WIDTH, body.heading - ego.heading)
            gap = max(s - ego.LENGTH / 2 - ext_long, 0.0)
            if gap >= best_gap:
                continue
            ttc = time_to_overlap(ego, body)
            if abs(float(rel @ n)) < ego.WIDTH / 2 + ext_lat or ttc <= CONFLICT_HORIZON_S:
                best, best_gap, best_ttc = body, gap, ttc
        return best, best_gap, best_ttc

    def _make_truth(self) -> StepTruth:
        states = [self._state(b) for b in self.bodies]
        self._prev_speed = {b.actor_id: b.speed for b in self.bodies}
        lead, gap, ttc = self._lead()
        self._lead_body = lead
        return StepTruth(step=self._step, time_s=self._tick / self.scenario.physics_hz, ego=states[0], actors=tuple(states[1:]),
                         lead_id=None if lead is None else lead.actor_id, gap_m=gap, ttc_s=ttc,
                         brake_demand_ms2=self._demand, brake_decel_ms2=self._delivered,
                         driver_decel_ms2=self._driver_decel, collision=self._collision)

    def _observe(self) -> np.ndarray:
        t, ego, lead = self.truth, self.ego, self._lead_body
        closing = 0.0 if lead is None else float((ego.velocity - lead.velocity) @ ego.direction)
        lane = self.road.network.get_lane(ego.lane_index)
        lateral = lane.local_coordinates(ego.position)[1]
        raw = [t.ego.speed_ms, t.gap_m, closing, t.ttc_s, 0.0 if lead is None else lead.speed,
               t.ego.accel_ms2, lateral, t.brake_decel_ms2]
        return np.clip(np.array(raw, dtype=np.float64), OBS_LOW, OBS_HIGH).astype(np.float32)
