"""The synchronisation helper: place a crossing road user so that it meets the ego where and when a test says.

Euro NCAP's VRU and crossing tests give an *impact location* (the point of the vehicle's front the target would
hit, as a percentage of its width) and synchronise the target so that it arrives there exactly when the vehicle
does, had the vehicle not reacted. A scenario writes that location (``path.impact_pct``) instead of distances;
:func:`path_start` computes where the actor starts. The ego is assumed to hold its initial speed (``cruise``, or
``idm`` with nothing ahead), as it does in a baseline run.

Conventions (world frame of :mod:`envs.truth`: x along the road, y to the right of travel):

* impact location: % of the ego's width from the edge on the actor's side: ``near`` (the right, passenger side)
  counts from the right edge, ``far`` from the left; 50 % is the centreline (:func:`impact_lateral_m`);
* conflict: the actor's centre is on the conflict point P (at the impact location) at the time the ego's front
  bumper reaches P less the actor's half-extent along the road, so for a path straight across, first contact is
  at that instant and centred at the impact location (exact for 90°; for other angles a corner may touch first);
* the actor reaches P after ``delay_s`` standing plus its travel time over ``start_m`` (:func:`travel_time_s`),
  and ``lead_s`` before the ego.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from envs.scenario import ActorConfig, CrossingPath, EgoConfig, ObstructionConfig
from envs.vehicles import DIMENSIONS, KMH


def travel_time_s(distance_m: float, speed_ms: float, accel_ms2: float | None = None) -> float:
    """Time to cover ``distance_m`` [m] from a standstill accelerating at ``accel_ms2`` [m/s²] up to ``speed_ms``
    [m/s] and holding it, or at ``speed_ms`` from the start when ``accel_ms2`` is None [s]."""
    if distance_m <= 0.0:
        return 0.0
    if accel_ms2 is None:
        return distance_m / speed_ms
    ramp_m = speed_ms * speed_ms / (2.0 * accel_ms2)
    if distance_m <= ramp_m:
        return math.sqrt(2.0 * distance_m / accel_ms2)
    return distance_m / speed_ms + speed_ms / (2.0 * accel_ms2)


def impact_lateral_m(impact_pct: float, ego_width_m: float, side: str) -> float:
    """Offset of the impact location from the ego's centreline [m], positive to the right: ``impact_pct`` of the
    width from the right edge (``near``) or the left edge (``far``)."""
    from_right = ego_width_m / 2.0 - impact_pct / 100.0 * ego_width_m
    return from_right if side == "near" else -from_right


def impact_pct_of(lateral_m: float, ego_width_m: float, side: str) -> float:
    """The inverse of :func:`impact_lateral_m`: the impact location [%] of an offset from the centreline [m]."""
    from_right = lateral_m if side == "near" else -lateral_m
    return (ego_width_m / 2.0 - from_right) / ego_width_m * 100.0


def lane_lateral_m(actor: ActorConfig, ego_lane: int, lane_width_m: float, ego_width_m: float) -> float:
    """Offset of an actor placed along the road from its lane's centre [m, + right]: ``lateral_m``, or its
    ``impact_pct`` on the front of an ego at the centre of lane ``ego_lane`` (% of the width from the right edge)."""
    if actor.impact_pct is None or actor.lane is None:
        return actor.lateral_m
    return impact_lateral_m(actor.impact_pct, ego_width_m, "near") + (ego_lane - actor.lane) * lane_width_m


def half_extent_m(length_m: float, width_m: float, rel_heading_rad: float) -> tuple[float, float]:
    """Half-extents of a box along and across a reference direction, given its heading relative to it [m]."""
    c, s = abs(math.cos(rel_heading_rad)), abs(math.sin(rel_heading_rad))
    return c * length_m / 2 + s * width_m / 2, s * length_m / 2 + c * width_m / 2


@dataclass(frozen=True)
class PathStart:
    """Where a path actor starts and where it meets the ego.

    :param x_m: start position of its centre along the road [m]
    :param y_m: start position of its centre across the road [m]
    :param heading_rad: its heading, constant along the path [rad]
    :param conflict_x_m: the conflict point along the road [m]
    :param conflict_y_m: the conflict point across the road (the impact location) [m]
    :param conflict_time_s: when its centre reaches the conflict point [s]
    :param ego_time_s: when the cruising ego's front reaches it (``conflict_time_s + lead_s``) [s]
    """

    x_m: float
    y_m: float
    heading_rad: float
    conflict_x_m: float
    conflict_y_m: float
    conflict_time_s: float
    ego_time_s: float


def path_start(path: CrossingPath, speed_ms: float, length_m: float, width_m: float, *, ego_x_m: float,
               ego_y_m: float, ego_heading_rad: float, ego_speed_ms: float, ego_length_m: float,
               ego_width_m: float, ego_pose_at: Callable[[float], tuple[float, float, float]] | None = None) -> PathStart:
    """The start of an actor of this size [m] on ``path`` at ``speed_ms`` [m/s], given the ego's initial pose
    (centre [m], heading [rad]), speed [m/s] and size [m]; see the module docstring for the conventions.
    ``ego_pose_at``: the pose (centre [m], heading [rad]) of an ego that does not drive straight (a ``turn_shape``)
    once it has driven a distance [m]; the path is then placed against the pose the cruising ego has at the
    conflict, as against the initial pose of one driving straight."""
    turn = math.radians(path.angle_deg)
    conflict_s = path.delay_s + travel_time_s(path.start_m, speed_ms, path.accel_ms2)
    ego_s = conflict_s + path.lead_s
    if ego_pose_at is not None:
        ego_x_m, ego_y_m, ego_heading_rad = ego_pose_at(ego_speed_ms * ego_s)
        ego_speed_ms = 0.0  # (the pose is the one at the conflict already)
    heading = ego_heading_rad + (-turn if path.side == "near" else turn)
    along = ego_length_m / 2.0 + ego_speed_ms * ego_s + half_extent_m(length_m, width_m, heading - ego_heading_rad)[0]
    across = impact_lateral_m(path.impact_pct, ego_width_m, path.side)
    c, s = math.cos(ego_heading_rad), math.sin(ego_heading_rad)
    px, py = ego_x_m + along * c - across * s, ego_y_m + along * s + across * c
    return PathStart(x_m=px - path.start_m * math.cos(heading), y_m=py - path.start_m * math.sin(heading),
                     heading_rad=heading, conflict_x_m=px, conflict_y_m=py, conflict_time_s=conflict_s, ego_time_s=ego_s)


def sync_distance_m(ego_distance_m: float, ego_speed_ms: float, speed_ms: float, accel_ms2: float | None = None,
                    lead_s: float = 0.0) -> float:
    """How far from a conflict point another road user must start [m] so that it reaches it ``lead_s`` before
    the ego, which is ``ego_distance_m`` [m] from it at ``ego_speed_ms`` [m/s]; it moves at ``speed_ms`` [m/s]
    from the start, or accelerates from a standstill at ``accel_ms2`` [m/s²] (the inverse of
    :func:`travel_time_s`). :func:`approach_distance_m` places an intersection's crossing car with it."""
    t = ego_distance_m / ego_speed_ms - lead_s
    if t <= 0.0:
        return 0.0
    if accel_ms2 is None:
        return speed_ms * t
    ramp_s = speed_ms / accel_ms2
    if t <= ramp_s:
        return 0.5 * accel_ms2 * t * t
    return speed_ms * (t - ramp_s / 2.0)


APPROACH_SIDE = {"left": "far", "right": "near"}
"""Side of an intersection actor crossing from the left or the right, as :func:`impact_lateral_m` takes it (right-hand
traffic: one from the right is on the passenger side)."""


def approach_distance_m(actor: ActorConfig, ego: EgoConfig, lane_width_m: float) -> float:
    """``distance_m`` of an intersection actor (front bumper to the intersection centre along its approach [m]): its
    own, or where its :class:`envs.scenario.ApproachSync` places it.

    The layout of :mod:`envs.road` (right-hand traffic, one lane per direction ``lane_width_m`` wide, every lane
    ``lane_width_m / 2`` right of its road's centreline) puts the path of a car from the left ``w/2`` before the
    centre on the ego's way and that of a car from the right ``w/2`` after it. Both crossing at 90°, with
    ``s`` = +1 from the left and −1 from the right and ``l`` the impact location's offset right of the ego's
    centreline (:func:`impact_lateral_m`):

    * the ego's front reaches the actor's side after ``d_ego − s·w/2 − width/2`` at its initial speed;
    * the actor's centre must then, ``lead_s`` earlier, have covered ``distance_m + length/2 + s·(w/2 + l)``
      (:func:`sync_distance_m` gives that cover at its speed).
    """
    if actor.sync is None:
        assert actor.distance_m is not None  # the actor model requires distance_m or sync with an approach
        return actor.distance_m
    assert actor.approach in APPROACH_SIDE  # the actor model allows sync from the left or the right only
    sign = 1.0 if actor.approach == "left" else -1.0
    dims, ego_width_m = DIMENSIONS[actor.type], DIMENSIONS[ego.type].width_m
    lateral_m = impact_lateral_m(actor.sync.impact_pct, ego_width_m, APPROACH_SIDE[actor.approach])
    ego_to_side_m = ego.distance_m - sign * lane_width_m / 2.0 - dims.width_m / 2.0
    cover_m = sync_distance_m(ego_to_side_m, ego.speed_kmh * KMH, actor.speed_kmh * KMH, lead_s=actor.sync.lead_s)
    return cover_m - dims.length_m / 2.0 - sign * (lane_width_m / 2.0 + lateral_m)


def approach_start(x_m: float, y_m: float, heading_rad: float, *, ego_x_m: float, ego_y_m: float,
                   ego_heading_rad: float) -> PathStart:
    """The :class:`PathStart` of an intersection actor crossing from the left or the right, for
    :func:`obstruction_poses`: where it starts (its centre [m], heading [rad]) and where its line crosses the ego's
    centreline (the conflict point; its times are not used there and are NaN)."""
    dx, dy = math.cos(heading_rad), math.sin(heading_rad)
    ex, ey = math.cos(ego_heading_rad), math.sin(ego_heading_rad)
    det = ex * dy - ey * dx
    if abs(det) < 1e-9:
        raise ValueError("the actor's way runs along the ego's: no crossing point")
    v = ((x_m - ego_x_m) * dy - (y_m - ego_y_m) * dx) / det   # along the ego's centreline
    return PathStart(x_m=x_m, y_m=y_m, heading_rad=heading_rad, conflict_x_m=ego_x_m + v * ex,
                     conflict_y_m=ego_y_m + v * ey, conflict_time_s=math.nan, ego_time_s=math.nan)


def obstruction_poses(start: PathStart, side: str, obstruction: ObstructionConfig, length_m: float,
                      width_m: float, *, ego_x_m: float, ego_y_m: float, ego_heading_rad: float, ego_speed_ms: float,
                      ego_length_m: float, ego_width_m: float) -> list[tuple[Literal["car", "truck"], float, float, float]]:
    """``(type, centre x [m], centre y [m], heading [rad])`` of the parked vehicles that hide an actor of this size
    [m] crossing from ``side`` (``near``: from the right) (:class:`envs.scenario.ObstructionConfig`): the
    obstruction, then every one ``behind`` it in line, on its centre line, each one's front ``gap_m`` short of the
    rear of the one before it.

    ``along: road``: parallel to the ego's heading on the actor's side, its front ``gap_m`` short of the actor's body
    on its path, its near side ``lateral_m`` beyond the ego's edge. ``along: path``: parallel to the path, heading
    back the way the actor comes, on the side of the path the ego comes from; its rear ``gap_m`` from the conflict
    point along the path, its near side ``lateral_m`` beside the actor's."""
    reach = DIMENSIONS[obstruction.type].length_m
    line = [(obstruction.type, reach / 2.0)]  # (type, from the obstruction's near end to this one's centre [m])
    for car in obstruction.behind.chain() if obstruction.behind is not None else []:
        length = DIMENSIONS[car.type].length_m
        line.append((car.type, reach + car.gap_m + length / 2.0))
        reach += car.gap_m + length
    if obstruction.along == "path":
        return _poses_along_path(start, obstruction, line, width_m, ego_heading_rad)
    dims = DIMENSIONS[obstruction.type]
    c, s = math.cos(ego_heading_rad), math.sin(ego_heading_rad)
    rel_x, rel_y = start.conflict_x_m - ego_x_m, start.conflict_y_m - ego_y_m
    conflict_along = rel_x * c + rel_y * s
    actor_half = half_extent_m(length_m, width_m, start.heading_rad - ego_heading_rad)[0]
    front = conflict_along - actor_half - obstruction.gap_m
    sign = 1.0 if side == "near" else -1.0
    across = sign * (ego_width_m / 2.0 + obstruction.lateral_m + dims.width_m / 2.0)
    return [(kind, ego_x_m + (front - b) * c - across * s, ego_y_m + (front - b) * s + across * c, ego_heading_rad)
            for kind, b in line]


def _poses_along_path(start: PathStart, obstruction: ObstructionConfig, line: list[tuple[Literal["car", "truck"], float]],
                      width_m: float, ego_heading_rad: float) -> list[tuple[Literal["car", "truck"], float, float, float]]:
    """The ``along: path`` poses of :func:`obstruction_poses`: back from the conflict point along the path, beside it
    on the side of the ego's approach (the normal of the path that points against the ego's heading)."""
    dx, dy = math.cos(start.heading_rad), math.sin(start.heading_rad)
    nx, ny = -dy, dx
    if nx * math.cos(ego_heading_rad) + ny * math.sin(ego_heading_rad) > 0.0:
        nx, ny = -nx, -ny
    across = width_m / 2.0 + obstruction.lateral_m + DIMENSIONS[obstruction.type].width_m / 2.0
    heading = math.atan2(-dy, -dx)
    return [(kind, start.conflict_x_m - (obstruction.gap_m + b) * dx + across * nx,
             start.conflict_y_m - (obstruction.gap_m + b) * dy + across * ny, heading) for kind, b in line]
