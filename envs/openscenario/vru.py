"""Straight VRU paths of OpenSCENARIO files → our ``path`` vocabulary (:class:`envs.scenario.CrossingPath`).

Euro NCAP's VRU files move a pedestrian or a bicycle along a ``FollowTrajectoryAction`` (a polyline across the
road) and synchronise it to the ego with a ``SynchronizeAction`` (it reaches ``TargetPosition`` when the ego
reaches ``TargetPositionMaster``). Our format writes such a crossing as a straight path at an angle with an
impact location; this module holds the geometry of that translation, in the road frame of
:mod:`envs.openscenario.opendrive` (s along the road, t to the left). The importer reads the elements.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

STRAIGHT_TOL_M = 1e-3
"""How far a polyline vertex may lie off the line through the first and the last one [m]."""
ON_PATH_TOL_M = 0.05
"""How far a synchronisation target may lie off the entity's straight path [m]."""
MIN_ANGLE_DEG, MAX_ANGLE_DEG = 30.0, 150.0
"""The angles between a path and the ego's heading our ``path`` takes [deg] (:class:`envs.scenario.CrossingPath`)."""


@dataclass(frozen=True)
class Line:
    """A straight path in the road frame: a point (s, t) [m] and a unit direction (ds, dt)."""

    s_m: float
    t_m: float
    ds: float
    dt: float

    @property
    def side(self) -> str:
        """``near`` when it runs to the left (it starts right of the ego: the passenger side), else ``far``."""
        return "near" if self.dt > 0 else "far"

    @property
    def angle_deg(self) -> float:
        """The angle between the path and the road's direction of travel [deg] (0..180)."""
        return math.degrees(math.atan2(abs(self.dt), self.ds))

    def at(self, u_m: float) -> tuple[float, float]:
        """The point ``u_m`` [m] along the line from its point."""
        return self.s_m + u_m * self.ds, self.t_m + u_m * self.dt

    def along_m(self, s_m: float, t_m: float) -> float:
        """Distance of a point's projection along the line from its point [m]."""
        return (s_m - self.s_m) * self.ds + (t_m - self.t_m) * self.dt

    def off_m(self, s_m: float, t_m: float) -> float:
        """Distance of a point from the line [m]."""
        return abs(-(s_m - self.s_m) * self.dt + (t_m - self.t_m) * self.ds)


def polyline(points: list[tuple[float, float]]) -> Line:
    """The line of a straight polyline (first point, direction to the last); ``ValueError`` when it is not one
    straight line run in one direction (a turn, a kink, a reversal, repeated points)."""
    if len(points) < 2:
        raise ValueError("a polyline needs at least two vertices")
    (s0, t0), (s1, t1) = points[0], points[-1]
    length = math.hypot(s1 - s0, t1 - t0)
    if length < STRAIGHT_TOL_M:
        raise ValueError("the polyline has no length")
    line = Line(s0, t0, (s1 - s0) / length, (t1 - t0) / length)
    last = -math.inf
    for k, (s, t) in enumerate(points):
        off = line.off_m(s, t)
        if off > STRAIGHT_TOL_M:
            raise ValueError(f"the trajectory is not straight: vertex {k} lies {off:.3g} m off the line through the "
                             "first and the last vertex (our road users move along one straight line)")
        u = line.along_m(s, t)
        if k and u <= last + STRAIGHT_TOL_M:
            raise ValueError(f"the trajectory turns back or repeats a point at vertex {k}")
        last = u
    return line


def timed_speed_ms(points: list[tuple[float, float]], times_s: list[float]) -> float:
    """The constant speed of a polyline whose vertices carry times [s] (m/s); ``ValueError`` when the segments'
    speeds differ (our path actors move at one speed)."""
    speeds = []
    for k in range(1, len(points)):
        dt = times_s[k] - times_s[k - 1]
        if dt <= 0:
            raise ValueError(f"vertex {k}'s time does not follow vertex {k - 1}'s")
        speeds.append(math.dist(points[k], points[k - 1]) / dt)
    if max(speeds) - min(speeds) > 1e-6 * max(speeds):
        raise ValueError(f"the vertex times give speeds from {min(speeds):.4g} to {max(speeds):.4g} m/s; our road "
                         "users move along a path at one speed")
    return speeds[0]


def sync_accel_ms2(distance_m: float, speed_ms: float, time_s: float) -> float:
    """The constant acceleration from a standstill up to ``speed_ms`` [m/s] that covers ``distance_m`` [m] in
    ``time_s`` [s], reaching the speed before the end (the inverse of :func:`envs.sync.travel_time_s`);
    ``ValueError`` when none does."""
    spare = time_s - distance_m / speed_ms
    if spare <= 1e-9:
        raise ValueError(f"it must cover {distance_m:.4g} m in {time_s:.4g} s, faster than its final speed "
                         f"{speed_ms:.4g} m/s allows")
    accel = speed_ms / (2.0 * spare)
    if speed_ms * speed_ms / (2.0 * accel) > distance_m + 1e-9:
        raise ValueError(f"it cannot reach its final speed {speed_ms:.4g} m/s over {distance_m:.4g} m with one "
                         "acceleration and still arrive on time")
    return accel


MAX_START_ACCEL_MS2 = 8.0
"""Hardest start of a synchronised entity from a standstill [m/s²] (our path and ``cross`` accelerations)."""


@dataclass(frozen=True)
class Profile:
    """How a synchronised entity that stands at the start reaches its target: it stands until ``delay_s``, then
    accelerates at ``accel_ms2`` to its final speed and holds it (:func:`stand_accelerate_hold`).

    :param accel_ms2: its constant acceleration [m/s²]
    :param delay_s: when it sets off [s]
    :param late_s: how long after the synchronised time it arrives [s] (0: on time)
    :param steady_m: over how many metres before the target it holds the final speed [m]
    """

    accel_ms2: float
    delay_s: float
    late_s: float
    steady_m: float


def stand_accelerate_hold(distance_m: float, speed_ms: float, steady_m: float, arrive_s: float,
                          earliest_s: float = 0.0) -> Profile:
    """The profile of an entity standing ``distance_m`` [m] from its target that must arrive there at
    ``arrive_s`` [s] at ``speed_ms`` [m/s], holding that speed over the last ``steady_m`` [m] (OpenSCENARIO's
    ``TargetDistanceSteadyState``), setting off no earlier than ``earliest_s`` [s].

    The file's own profile: it accelerates at one rate over the rest of the way and stands until it must go. When
    it would have to set off before ``earliest_s``, it sets off then, harder, and reaches the final speed sooner (a
    longer steady state: the synchronisation still meets the master, as the action asks); only when even that is
    impossible (or harder than :data:`MAX_START_ACCEL_MS2`) does it keep the file's rate and arrive late."""
    accel = speed_ms * speed_ms / (2.0 * (distance_m - steady_m))
    delay = arrive_s - (steady_m + 2.0 * (distance_m - steady_m)) / speed_ms
    if delay >= earliest_s - 1e-9:
        return Profile(accel, max(delay, earliest_s), 0.0, steady_m)
    try:
        harder = sync_accel_ms2(distance_m, speed_ms, arrive_s - earliest_s)
    except ValueError:
        harder = math.inf
    if harder <= MAX_START_ACCEL_MS2:
        return Profile(harder, earliest_s, 0.0, distance_m - speed_ms * speed_ms / (2.0 * harder))
    return Profile(accel, earliest_s, earliest_s - delay, steady_m)
