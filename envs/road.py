"""Road builders on highway-env's :class:`RoadNetwork` and lanes: ``highway``, ``merge`` and ``intersection``.

Each builder returns a :class:`RoadLayout`: the highway-env :class:`Road` (static geometry the dashcam draws and
the vehicles drive on) plus the helpers the environment needs to place vehicles by the scenario's coordinates.
World frame is highway-env's: x along the main road, y to the right of travel, lane 0 leftmost.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from highway_env.road.lane import CircularLane, LineType, PolyLaneFixedWidth, SineLane, StraightLane
from highway_env.road.road import LaneIndex, Road, RoadNetwork

from envs.scenario import RoadConfig, Turn, TurnShape
from envs.vehicles import KMH

TURN_STEP_M = 0.25
"""Spacing of the points of a turn shape's lane [m] (:meth:`RoadLayout.add_turn_path`)."""
TURN_END_TOL_M = 0.5
"""How far a turn shape may end off its exit lane's centre line [m]."""
TURN_END_TOL_DEG = 3.0
"""How far a turn shape's end may head off its exit lane [deg]."""

MERGE_CONVERGE_M = 80.0
"""Length of the merge ramp's S-shaped converging section [m]."""

APPROACH_CORNER = {"left": 1, "oncoming": 2, "right": 3}
"""Intersection corner of an actor approaching relative to the ego (which approaches from corner 0, the south)."""

TURN_EXIT = {"straight": 2, "left": 1, "right": -1}
"""Exit corner offset from the entry corner, by turn."""


@dataclass
class RoadLayout:
    """A built road and how scenario coordinates map onto it.

    :param road: the highway-env road (vehicles are added by the environment)
    :param kind: road kind
    :param lanes: main-road lane count
    :param lane_width_m: lane width [m]
    :param segments: for highway/merge: per lane id, the ``(x_start, x_end, lane_index)`` segments along x
    :param inner_radius_m: intersection only: distance from the centre to where the approach lanes end [m]
    """

    road: Road
    kind: str
    lanes: int
    lane_width_m: float
    segments: dict[int, list[tuple[float, float, LaneIndex]]] = field(default_factory=dict)
    inner_radius_m: float = 0.0

    @property
    def network(self) -> RoadNetwork:
        return self.road.network

    @property
    def lane_ids(self) -> list[int]:
        """Valid ``lane`` values of the scenario (merge: the ramp is ``lanes``)."""
        return sorted(self.segments)

    def lane_at(self, lane_id: int, x_m: float) -> LaneIndex | None:
        """highway-env lane index of lane ``lane_id`` at position ``x_m`` along the road, None if it has none."""
        for x0, x1, index in self.segments.get(lane_id, ()):
            if x0 <= x_m < x1:
                return index
        return None

    def pose_on_lane(self, lane_id: int, x_m: float, lateral_m: float = 0.0) -> tuple[np.ndarray, float, LaneIndex]:
        """Position, heading and lane index of a point of lane ``lane_id`` at ``x_m`` [m], ``lateral_m`` to the right."""
        index = self.lane_at(lane_id, x_m)
        if index is None:
            raise ValueError(f"lane {lane_id} has no road at x={x_m:.1f} m")
        lane = self.network.get_lane(index)
        x_start = next(x0 for x0, _, i in self.segments[lane_id] if i == index)
        s = x_m - x_start
        return lane.position(s, lateral_m), float(lane.heading_at(s)), index

    def approach_pose(self, corner: int, distance_m: float, length_m: float) -> tuple[np.ndarray, float, LaneIndex]:
        """Intersection: pose of a vehicle of length ``length_m`` on the approach of ``corner`` whose front bumper is
        ``distance_m`` from the intersection centre."""
        index = (f"o{corner}", f"ir{corner}", 0)
        lane = self.network.get_lane(index)
        s = lane.length - (distance_m + length_m / 2.0 - self.inner_radius_m)
        if not 0.0 <= s <= lane.length:
            raise ValueError(
                f"must be between {self.inner_radius_m:.1f} and {lane.length + self.inner_radius_m - length_m / 2:.1f} m "
                f"from the centre (got {distance_m:g})"
            )
        return lane.position(s, 0.0), float(lane.heading_at(s)), index

    @staticmethod
    def exit_node(corner: int, turn: Turn) -> str:
        """Destination node of the path from ``corner`` taking ``turn``."""
        return f"o{(corner + TURN_EXIT[turn]) % 4}"

    def add_turn_path(self, corner: int, turn: Turn, shape: TurnShape) -> list[LaneIndex]:
        """Intersection: lanes for a vehicle from ``corner`` that takes ``turn`` along ``shape`` instead of our arc
        (:class:`envs.scenario.TurnShape`), and its route over them: straight in along the approach to where the
        shape begins, the shape (the path of the body's centre, ``reference_m`` ahead of the shape's point), then on
        along the exit lane. ``ValueError`` when the shape begins before the approach does or does not end on the
        exit lane of ``turn``."""
        approach = self.network.get_lane((f"o{corner}", f"ir{corner}", 0))
        s0 = approach.length + self.inner_radius_m - shape.start_m
        if s0 < 0.0:
            raise ValueError(f"begins {shape.start_m:g} m from the centre, before the approach does "
                             f"({approach.length + self.inner_radius_m:.1f} m)")
        x0, y0 = (float(v) for v in approach.position(s0, 0.0))
        # (the world frame's y points right of travel: a turn to the driver's left lowers the heading)
        points = clothoid_points(x0, y0, float(approach.heading_at(s0)), [
            (-seg.curvature_start_1pm, -seg.curvature_end_1pm, seg.length_m) for seg in shape.segments], TURN_STEP_M)
        centre = [(x + shape.reference_m * math.cos(h), y + shape.reference_m * math.sin(h)) for x, y, h in points]
        h = points[-1][2]
        exit_node = self.exit_node(corner, turn)
        exit_lane = self.network.get_lane((f"il{int(exit_node[1:])}", exit_node, 0))
        lon, lat = exit_lane.local_coordinates(np.array(centre[-1]))
        off = abs(math.degrees(math.remainder(h - float(exit_lane.heading_at(lon)), math.tau)))
        if abs(lat) > TURN_END_TOL_M or off > TURN_END_TOL_DEG or not 0.0 <= lon < exit_lane.length:
            raise ValueError(f"ends {lat:+.2f} m beside the exit lane of turn {turn}, heading {off:.1f} deg off it "
                             f"({lon:.1f} m along it); it must end on that lane")
        w, none = self.lane_width_m, (LineType.NONE, LineType.NONE)
        a, b = f"tpa{corner}", f"tpb{corner}"
        self.network.add_lane(f"o{corner}", a, StraightLane(approach.position(0.0, 0.0), centre[0], width=w,
                                                             line_types=none, speed_limit=approach.speed_limit))
        self.network.add_lane(a, b, PolyLaneFixedWidth(centre, width=w, line_types=none,
                                                       speed_limit=approach.speed_limit))
        self.network.add_lane(b, exit_node, StraightLane(np.array(centre[-1]), exit_lane.position(exit_lane.length, 0.0),
                                                         width=w, line_types=none, speed_limit=exit_lane.speed_limit))
        return [(f"o{corner}", a, 0), (a, b, 0), (b, exit_node, 0)]


def route_pose(network: RoadNetwork, route: list[LaneIndex], position: np.ndarray,
               distance_m: float) -> tuple[float, float, float]:
    """The pose ``(x [m], y [m], heading [rad])`` on a route of lanes ``distance_m`` [m] on from ``position`` (on its
    first lane), along the lanes' centre lines (past the last lane's end: on along it)."""
    lon = float(network.get_lane(route[0]).local_coordinates(position)[0])
    left = distance_m
    for k, index in enumerate(route):
        lane = network.get_lane(index)
        if lon + left <= lane.length or k == len(route) - 1:
            x, y = lane.position(lon + left, 0.0)
            return float(x), float(y), float(lane.heading_at(lon + left))
        left -= lane.length - lon
        lon = 0.0
    raise AssertionError("unreachable: the last lane returns")


def clothoid_points(x_m: float, y_m: float, heading_rad: float, segments: list[tuple[float, float, float]],
                    step_m: float) -> list[tuple[float, float, float]]:
    """``(x [m], y [m], heading [rad])`` along a chain of segments ``(curvature at start, at end [1/m], length [m])``
    from a pose, every ``step_m`` (each segment's end included): midpoint integration of the heading, whose
    curvature changes linearly along each segment (lines, arcs, clothoids)."""
    x, y, h = x_m, y_m, heading_rad
    points = [(x, y, h)]
    for k0, k1, length in segments:
        n = max(1, math.ceil(length / step_m))
        ds = length / n
        for i in range(n):
            k = k0 + (k1 - k0) * (i + 0.5) / n
            mid = h + 0.5 * k * ds
            x, y, h = x + math.cos(mid) * ds, y + math.sin(mid) * ds, h + k * ds
            points.append((x, y, h))
    return points


def build_road(config: RoadConfig, np_random: np.random.Generator) -> RoadLayout:
    """Build the road of a scenario."""
    builders = {"highway": _highway, "merge": _merge, "intersection": _intersection}
    return builders[config.kind](config, np_random)


def _lane_lines(lane_id: int, lanes: int, right_edge: bool = True) -> tuple[int, int]:
    """Line types (left, right) of a lane: solid outer edges, dashed lines between lanes, each line drawn once."""
    left = LineType.CONTINUOUS_LINE if lane_id == 0 else LineType.STRIPED
    right = LineType.CONTINUOUS_LINE if (lane_id == lanes - 1 and right_edge) else LineType.NONE
    return left, right


def _highway(config: RoadConfig, np_random: np.random.Generator) -> RoadLayout:
    net = RoadNetwork()
    w, limit = config.lane_width_m, config.speed_limit_kmh * KMH
    segments: dict[int, list] = {}
    for i in range(config.lanes):
        lane = StraightLane(
            [0.0, i * w], [config.length_m, i * w], width=w, line_types=_lane_lines(i, config.lanes), speed_limit=limit
        )
        net.add_lane("0", "1", lane)
        segments[i] = [(0.0, config.length_m, ("0", "1", i))]
    return RoadLayout(Road(network=net, np_random=np_random), "highway", config.lanes, w, segments)


def _merge(config: RoadConfig, np_random: np.random.Generator) -> RoadLayout:
    """Main road a→b→c→d; the ramp j→k (straight), k→b (S-curve) becomes the acceleration lane ``lanes`` on b→c."""
    net = RoadNetwork()
    n, w, limit = config.lanes, config.lane_width_m, config.speed_limit_kmh * KMH
    x_b, x_c, x_d = config.ramp_x_m, config.ramp_x_m + config.accel_lane_m, config.length_m
    segments: dict[int, list] = {i: [] for i in range(n + 1)}
    for i in range(n):
        for (a, b), (x0, x1), right_edge in (
            (("a", "b"), (0.0, x_b), True),
            (("b", "c"), (x_b, x_c), False),
            (("c", "d"), (x_c, x_d), True),
        ):
            net.add_lane(a, b, StraightLane([x0, i * w], [x1, i * w], width=w,
                                            line_types=_lane_lines(i, n, right_edge), speed_limit=limit))
            segments[i].append((x0, x1, (a, b, i)))
    amplitude = w
    y_accel = n * w
    x_k = x_b - MERGE_CONVERGE_M
    c, s = LineType.CONTINUOUS_LINE, LineType.STRIPED
    net.add_lane("j", "k", StraightLane([0.0, y_accel + 2 * amplitude], [x_k, y_accel + 2 * amplitude], width=w,
                                        line_types=[c, c], speed_limit=limit))
    net.add_lane("k", "b", SineLane([x_k, y_accel + amplitude], [x_b, y_accel + amplitude], amplitude,
                                    np.pi / MERGE_CONVERGE_M, np.pi / 2, width=w, line_types=[c, c], speed_limit=limit))
    net.add_lane("b", "c", StraightLane([x_b, y_accel], [x_c, y_accel], width=w, line_types=[s, c], speed_limit=limit))
    segments[n] = [(0.0, x_k, ("j", "k", 0)), (x_k, x_b, ("k", "b", 0)), (x_b, x_c, ("b", "c", n))]
    return RoadLayout(Road(network=net, np_random=np_random), "merge", n, w, segments)


def _rotation(corner: int) -> np.ndarray:
    angle = np.radians(90.0 * corner)
    return np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])


def _intersection(config: RoadConfig, np_random: np.random.Generator) -> RoadLayout:
    """A 4-way crossing with one lane per direction, laid out as highway-env's intersection: corner 0 is the
    south approach (driving toward -y), corners count counter-clockwise on the screen (1 west, 2 north, 3 east).
    Nodes: ``o{c}`` outer end, ``ir{c}`` entry, ``il{c}`` exit of corner c."""
    net = RoadNetwork()
    w, limit, access = config.lane_width_m, config.speed_limit_kmh * KMH, config.length_m
    right_radius = w + 5.0
    left_radius = right_radius + w
    outer = right_radius + w / 2.0
    c, s, n = LineType.CONTINUOUS, LineType.STRIPED, LineType.NONE
    for corner in range(4):
        rot = _rotation(corner)
        angle = np.radians(90.0 * corner)
        ir, il = f"ir{corner}", f"il{corner}"
        net.add_lane(f"o{corner}", ir, StraightLane(rot @ [w / 2, access + outer], rot @ [w / 2, outer], width=w,
                                                     line_types=[s, c], speed_limit=limit))
        net.add_lane(il, f"o{corner}", StraightLane(rot @ [-w / 2, outer], rot @ [-w / 2, access + outer], width=w,
                                                     line_types=[n, c], speed_limit=limit))
        net.add_lane(ir, f"il{(corner + 2) % 4}", StraightLane(rot @ [w / 2, outer], rot @ [w / 2, -outer], width=w,
                                                                line_types=[s, n], speed_limit=limit))
        net.add_lane(ir, f"il{(corner - 1) % 4}", CircularLane(rot @ [outer, outer], right_radius, angle + np.pi,
                                                                angle + 1.5 * np.pi, width=w, line_types=[n, c],
                                                                speed_limit=limit))
        net.add_lane(ir, f"il{(corner + 1) % 4}", CircularLane(rot @ [-left_radius + w / 2, left_radius - w / 2],
                                                                left_radius, angle, angle - 0.5 * np.pi,
                                                                clockwise=False, width=w, line_types=[n, n],
                                                                speed_limit=limit))
    return RoadLayout(Road(network=net, np_random=np_random), "intersection", 1, w, inner_radius_m=outer)

