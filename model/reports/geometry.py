"""Contact geometry of two vehicle bodies: the facts a collision report is derived from.

Bodies are oriented rectangles in the world frame of :mod:`envs.truth` (x along the road, y to the right of
travel, heading from +x toward +y). Every function is pure and exact on hand-built geometries, so the report
derivation can be tested without the simulator.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

from envs.truth import VehicleState

# Thresholds on the body, as fractions of the half length / half width (normalised body coordinates).
CORNER_LONG = 0.6  # |u| beyond 60 % of the half length is the front or rear end of the body
CENTRE_LAT = 0.5  # |v| within 50 % of the half width is the bumper's middle, beyond it a corner
SAME_DIRECTION_RAD = math.radians(30.0)  # |Δheading| below this: same direction of travel
OPPOSITE_DIRECTION_RAD = math.radians(150.0)  # |Δheading| above this: opposite directions


def wrap_angle(angle_rad: float) -> float:
    """Angle wrapped to (-π, π] [rad]."""
    wrapped = math.fmod(angle_rad + math.pi, 2.0 * math.pi)
    if wrapped <= 0.0:
        wrapped += 2.0 * math.pi
    return wrapped - math.pi


def to_body(state: VehicleState, x_m: float, y_m: float) -> tuple[float, float]:
    """World point → ``(u, v)`` in the body frame of ``state`` [m]: u forward, v to the right."""
    dx, dy = x_m - state.x_m, y_m - state.y_m
    c, s = math.cos(state.heading_rad), math.sin(state.heading_rad)
    return (c * dx + s * dy, -s * dx + c * dy)


def corners(state: VehicleState) -> list[tuple[float, float]]:
    """The four body corners in the world frame, counter-clockwise in (u, v): front-left first [m]."""
    c, s = math.cos(state.heading_rad), math.sin(state.heading_rad)
    hl, hw = state.length_m / 2.0, state.width_m / 2.0
    out = []
    for u, v in ((hl, -hw), (hl, hw), (-hl, hw), (-hl, -hw)):
        out.append((state.x_m + c * u - s * v, state.y_m + s * u + c * v))
    return out


def _clip(subject: list[tuple[float, float]], clipper: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Sutherland–Hodgman intersection of two convex polygons with the same winding."""

    def side(a, b, p) -> float:
        return (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])

    orientation = 1.0 if sum(side(clipper[0], clipper[1], p) for p in clipper[2:]) > 0 else -1.0
    output = subject
    for i in range(len(clipper)):
        a, b = clipper[i], clipper[(i + 1) % len(clipper)]
        inputs, output = output, []
        for j in range(len(inputs)):
            p, q = inputs[j], inputs[(j + 1) % len(inputs)]
            p_in, q_in = orientation * side(a, b, p) >= 0.0, orientation * side(a, b, q) >= 0.0
            if p_in:
                output.append(p)
            if p_in != q_in:
                sp, sq = side(a, b, p), side(a, b, q)
                t = sp / (sp - sq)
                output.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
        if not output:
            return []
    return output


def _overlap_centroid(a: VehicleState, b: VehicleState) -> tuple[float, float] | None:
    """Centroid of the overlap of the two bodies in the world frame, None when they do not overlap."""
    overlap = _clip(corners(a), corners(b))
    if len(overlap) < 3:
        return None
    area = cx = cy = 0.0
    for i in range(len(overlap)):
        (x0, y0), (x1, y1) = overlap[i], overlap[(i + 1) % len(overlap)]
        cross = x0 * y1 - x1 * y0
        area += cross
        cx += (x0 + x1) * cross
        cy += (y0 + y1) * cross
    if abs(area) < 1e-9:
        return None
    return (cx / (3.0 * area), cy / (3.0 * area))


def contact_point(a: VehicleState, b: VehicleState) -> tuple[float, float]:
    """Where ``b`` touches ``a``, in the body frame of ``a`` [m].

    Overlapping bodies: the centroid of the overlap polygon. Touching or separated bodies (a decision step can
    fall just before or at first contact): ``b`` is moved toward ``a`` along the separating axis of ``a`` until
    they overlap by 1 cm, so the point lies in the middle of the facing strip rather than on a corner.
    """
    centroid = _overlap_centroid(a, b)
    if centroid is not None:
        return to_body(a, *centroid)
    gap_u, gap_v = body_gaps(a, b)
    u, v = to_body(a, b.x_m, b.y_m)
    c, s = math.cos(a.heading_rad), math.sin(a.heading_rad)
    margin = 0.01
    for _ in range(12):
        if gap_u >= gap_v:
            du, dv = -math.copysign(max(gap_u, 0.0) + margin, u), 0.0
        else:
            du, dv = 0.0, -math.copysign(max(gap_v, 0.0) + margin, v)
        moved = replace(b, x_m=b.x_m + c * du - s * dv, y_m=b.y_m + s * du + c * dv)
        centroid = _overlap_centroid(a, moved)
        if centroid is not None:
            return to_body(a, *centroid)
        margin *= 2.0
    raise ValueError("bodies are too far apart to touch")


def body_gaps(a: VehicleState, b: VehicleState) -> tuple[float, float]:
    """Signed gaps between the bodies along ``a``'s forward and lateral axes [m] (negative = overlapping).

    The larger of the two is the bumper-to-body distance when the bodies are apart in one direction.
    """
    u, v = to_body(a, b.x_m, b.y_m)
    rel = b.heading_rad - a.heading_rad
    c, s = abs(math.cos(rel)), abs(math.sin(rel))
    ext_u = c * b.length_m / 2.0 + s * b.width_m / 2.0  # b's half extent along a's u axis
    ext_v = s * b.length_m / 2.0 + c * b.width_m / 2.0  # ... along a's v axis
    gap_u = abs(u) - (a.length_m / 2.0 + ext_u)
    gap_v = abs(v) - (a.width_m / 2.0 + ext_v)
    return gap_u, gap_v


def approach_axis(a: VehicleState, b: VehicleState) -> Literal["longitudinal", "lateral"]:
    """Which pair of ``a``'s faces ``b`` came through: its ends (longitudinal) or its sides (lateral).

    Separating-axis test on ``a``'s two body axes: the axis with the larger signed gap (largest separation, or
    least penetration once overlapping) is the one the bodies approached along.
    """
    gap_u, gap_v = body_gaps(a, b)
    return "longitudinal" if gap_u >= gap_v else "lateral"


def damage_area(a: VehicleState, point: tuple[float, float], axis: str) -> str:
    """OL 316 damage area of ``a`` struck at body point ``(u, v)`` through its ends or its sides.

    Ends: bumper when the point is in the middle half of the width, else the corner on that side. Sides: corner
    in the end 20 % of the length, else the front door (driver side left, passenger side right) or rear door.
    """
    un = point[0] / (a.length_m / 2.0)
    vn = point[1] / (a.width_m / 2.0)
    left = vn < 0.0
    if axis == "longitudinal":
        front = un >= 0.0
        if abs(vn) <= CENTRE_LAT:
            return "front_bumper" if front else "rear_bumper"
        if front:
            return "left_front_corner" if left else "right_front_corner"
        return "left_rear" if left else "right_rear"
    if un > CORNER_LONG:
        return "left_front_corner" if left else "right_front_corner"
    if un < -CORNER_LONG:
        return "left_rear" if left else "right_rear"
    if un >= 0.0:
        return "front_driver_side" if left else "front_passenger_side"
    return "left_rear_passenger" if left else "right_rear_passenger"


def collision_type(a: VehicleState, b: VehicleState, axis: str) -> str:
    """OL 316 type of collision between ``a`` and ``b`` (``axis`` from :func:`approach_axis` on ``a``).

    Objects → hit object, a pedestrian → vehicle/pedestrian. Otherwise (cyclists too) by relative heading:
    within 30° (same direction) end contact is a rear end and side contact a side swipe; beyond 150° (opposite
    directions) end contact is head-on and side contact a side swipe; in between the bodies cross: broadside.
    """
    if b.kind == "obstacle" or a.kind == "obstacle":
        return "hit_object"
    if "pedestrian" in (a.kind, b.kind):
        return "vehicle_pedestrian"
    rel = abs(wrap_angle(b.heading_rad - a.heading_rad))
    if rel <= SAME_DIRECTION_RAD:
        return "rear_end" if axis == "longitudinal" else "side_swipe"
    if rel >= OPPOSITE_DIRECTION_RAD:
        return "head_on" if axis == "longitudinal" else "side_swipe"
    return "broadside"


@dataclass(frozen=True)
class Contact:
    """Derived contact facts for a pair of bodies at first contact.

    :param collision_type: OL 316 type of collision
    :param damage_a: damage area of body a
    :param damage_b: damage area of body b
    :param point_a_m: contact point in a's body frame (u forward, v right) [m]
    """

    collision_type: str
    damage_a: str
    damage_b: str
    point_a_m: tuple[float, float]


def analyse_contact(a: VehicleState, b: VehicleState, *,
                    approach: tuple[VehicleState, VehicleState] | None = None) -> Contact:
    """Collision type and both damage areas for bodies ``a`` and ``b`` at (or just after) first contact.

    :param approach: the same two bodies a step before contact; the approach axis is read there when given,
        because overlap after a coarse decision step can be deeper than the bodies are wide
    """
    pa, pb = approach if approach is not None else (a, b)
    axis_a = approach_axis(pa, pb)
    axis_b = approach_axis(pb, pa)
    point_a = contact_point(a, b)
    point_b = contact_point(b, a)
    return Contact(
        collision_type=collision_type(a, b, axis_a),
        damage_a=damage_area(a, point_a, axis_a),
        damage_b=damage_area(b, point_b, axis_b),
        point_a_m=point_a,
    )
