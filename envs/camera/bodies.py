"""Box models of road users for the dashcam: body parts and lamps in the vehicle's own frame.

Vehicle frame: x forward from the centre [m], y to the right [m], z up from the road [m]. A body is a few axis-aligned
boxes (running gear, lower body, cabin or cargo box) sized from the actor's real length, width and height, plus lamps
that sit on the rear or front face of one box. The lamps are the cues anticipation depends on: tail/brake lights,
a centre high-mounted brake light, turn indicators, headlights.

Vulnerable road users are boxes too: a pedestrian is head, torso, two arms and two legs, a cyclist two wheels, a
frame, handlebars, a rider (torso, head, legs) and the bicycle's lamps (a white front lamp and a red rear lamp,
lit at night). Their limbs move with a gait phase (:func:`gait_phase`, one of :data:`GAIT_PHASES` steps of the
walking or pedalling cycle), so each phase is a body model of its own.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np

LampRole = Literal["brake", "cbrake", "ind_left", "ind_right", "head"]
Face = Literal["rear", "front"]

RUNNING_GEAR_RGB = (28, 28, 30)
GLASS_RGB = (38, 46, 58)
RIDER_RGB = (45, 45, 55)
SKIN_RGB = (214, 168, 136)
TROUSERS_RGB = (52, 56, 70)

GAIT_PHASES = 8
"""Steps of the walking (or pedalling) cycle the dashcam draws; phase -1 is standing still."""
WALK_STRIDE_M = 1.4
"""Distance of one walking cycle (two steps) [m]; running strides are longer (:data:`RUN_STRIDE_M`)."""
RUN_STRIDE_M = 2.4
RUN_SPEED_MS = 2.0
"""Above this speed [m/s] a pedestrian runs (longer stride, wider leg swing)."""
PEDAL_CYCLE_M = 4.5
"""Distance a bicycle travels per crank revolution [m]."""


def gait_phase(kind: str, x_m: float, y_m: float, heading_rad: float, speed_ms: float) -> int:
    """The step of the walking or pedalling cycle of a road user at (x, y) [m] moving at ``heading_rad``: the
    distance along its heading over the stride, in :data:`GAIT_PHASES` steps; -1 when it stands (or is no
    pedestrian or cyclist). On a straight path the distance along the heading is the distance travelled."""
    if kind not in ("pedestrian", "cyclist") or speed_ms < 0.05:
        return -1
    stride = PEDAL_CYCLE_M if kind == "cyclist" else RUN_STRIDE_M if speed_ms > RUN_SPEED_MS else WALK_STRIDE_M
    travelled = x_m * math.cos(heading_rad) + y_m * math.sin(heading_rad)
    return int(math.floor(travelled / stride * GAIT_PHASES)) % GAIT_PHASES


@dataclass(frozen=True)
class Lamp:
    """A lamp on the rear or front face of box ``part``, spanning y ∈ [y0, y1], z ∈ [z0, z1] [m]."""

    part: int
    face: Face
    y0: float
    y1: float
    z0: float
    z1: float
    role: LampRole


_INDICATORS: tuple[tuple[float, LampRole], ...] = ((-1.0, "ind_left"), (1.0, "ind_right"))
"""The indicator lamps of a cluster: (side, role), left first."""

# per face: the axis (0 = x, 1 = y, 2 = z) along its outward normal, and which box bound it lies on
_FACE_AXIS = (0, 0, 1, 1, 2)
_FACE_BOUND = (0, 1, 2, 3, 5)  # index into (x0, x1, y0, y1, z0, z1)
_FACE_SIGN = (-1.0, 1.0, -1.0, 1.0, 1.0)


@dataclass(frozen=True)
class Body:
    """Boxes ``(P, 6)`` = (x0, x1, y0, y1, z0, z1) [m], their colours ``(P, 3)`` RGB, and the lamps, plus the derived
    polygons the dashcam draws, all in the vehicle frame.

    :param faces: face quads ``(5P, 4, 3)``, box by box as rear, front, left, right, top (the bottom is never seen)
    :param face_part: box of each face ``(5P,)``
    :param face_axis: axis of each face's normal ``(5P,)``
    :param face_bound: coordinate of the face plane along that axis ``(5P,)`` [m]
    :param face_sign: +1 when the normal points along +axis ``(5P,)``; a face is seen when
        ``face_sign * (eye[face_axis] - face_bound) > 0``
    :param face_normal: outward normals ``(5P, 3)``
    :param lamp_quads: lamp quads ``(nL, 4, 3)``, 2 cm proud of their face
    :param lamp_face: index into ``faces`` of the face each lamp sits on ``(nL,)``
    :param footprint: the ground shadow quad ``(4, 3)``, 15 cm beyond the body
    """

    boxes: np.ndarray
    colours: np.ndarray
    lamps: tuple[Lamp, ...]
    faces: np.ndarray
    face_part: np.ndarray
    face_axis: np.ndarray
    face_bound: np.ndarray
    face_sign: np.ndarray
    face_normal: np.ndarray
    lamp_quads: np.ndarray
    lamp_face: np.ndarray
    footprint: np.ndarray


def _box_faces(box: np.ndarray) -> np.ndarray:
    """The five visible-side quads ``(5, 4, 3)`` of a box (x0, x1, y0, y1, z0, z1), as rear, front, left, right, top."""
    x0, x1, y0, y1, z0, z1 = box
    return np.array(
        (
            ((x0, y0, z0), (x0, y1, z0), (x0, y1, z1), (x0, y0, z1)),
            ((x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)),
            ((x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)),
            ((x0, y1, z0), (x1, y1, z0), (x1, y1, z1), (x0, y1, z1)),
            ((x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)),
        )
    )


def _assemble(boxes: np.ndarray, colours: np.ndarray, lamps: list[Lamp], shadow: tuple[float, float] | None = None) -> Body:
    """The body of these boxes and lamps; ``shadow``: half-length and half-width [m] of its ground shadow (default:
    the boxes' footprint plus 15 cm)."""
    count = len(boxes)
    faces = np.concatenate([_box_faces(b) for b in boxes])
    axis = np.tile(_FACE_AXIS, count)
    sign = np.tile(_FACE_SIGN, count)
    bound = np.concatenate([b[list(_FACE_BOUND)] for b in boxes])
    normal = np.zeros((5 * count, 3))
    normal[np.arange(5 * count), axis] = sign
    quads = []
    for lamp in lamps:
        x0, x1 = boxes[lamp.part, 0], boxes[lamp.part, 1]
        x = x0 - 0.02 if lamp.face == "rear" else x1 + 0.02
        quads.append(((x, lamp.y0, lamp.z0), (x, lamp.y1, lamp.z0), (x, lamp.y1, lamp.z1), (x, lamp.y0, lamp.z1)))
    lamp_face = np.array([5 * lamp.part + (0 if lamp.face == "rear" else 1) for lamp in lamps], dtype=np.int64)
    lo = boxes.min(axis=0)
    hi = boxes.max(axis=0)
    x0, x1, y0, y1 = lo[0] - 0.15, hi[1] + 0.15, lo[2] - 0.15, hi[3] + 0.15
    if shadow is not None:
        x0, x1, y0, y1 = -shadow[0], shadow[0], -shadow[1], shadow[1]
    footprint = np.array(((x0, y0, 0.0), (x1, y0, 0.0), (x1, y1, 0.0), (x0, y1, 0.0)))
    return Body(
        boxes=boxes,
        colours=colours,
        lamps=tuple(lamps),
        faces=faces,
        face_part=np.repeat(np.arange(count), 5),
        face_axis=axis,
        face_bound=bound,
        face_sign=sign,
        face_normal=normal,
        lamp_quads=np.array(quads, dtype=np.float64).reshape(-1, 4, 3),
        lamp_face=lamp_face,
        footprint=footprint,
    )


def _mix(a: tuple[int, int, int], b: tuple[int, int, int], k: float) -> tuple[float, float, float]:
    """``(1 - k) * a + k * b``."""
    return tuple((1.0 - k) * x + k * y for x, y in zip(a, b))  # type: ignore[return-value]


def _rear_cluster(part: int, half_w: float, z0: float, z1: float, inset: float = 0.03) -> list[Lamp]:
    """Tail/brake lamps with an indicator outboard of each, on the rear face of ``part``."""
    lamps = []
    for side, role in _INDICATORS:
        outer = side * (half_w - inset)
        mid = side * (half_w - inset - 0.14)
        inner = side * (half_w - inset - 0.46)
        lamps.append(Lamp(part, "rear", min(outer, mid), max(outer, mid), z0, z1, role))
        lamps.append(Lamp(part, "rear", min(mid, inner), max(mid, inner), z0, z1, "brake"))
    return lamps


def _front_cluster(part: int, half_w: float, z0: float, z1: float) -> list[Lamp]:
    lamps = []
    for side, role in _INDICATORS:
        outer = side * (half_w - 0.04)
        mid = side * (half_w - 0.16)
        inner = side * (half_w - 0.5)
        lamps.append(Lamp(part, "front", min(outer, mid), max(outer, mid), z0, z1, role))
        lamps.append(Lamp(part, "front", min(mid, inner), max(mid, inner), z0, z1, "head"))
    return lamps


def _pedestrian(L: float, W: float, H: float, rgb: tuple[int, int, int], phase: int) -> tuple[list, list]:
    """Head, torso, arms and legs of a pedestrian ``H`` tall; legs and arms swing with the gait phase."""
    swing = 0.0 if phase < 0 else math.sin(2.0 * math.pi * phase / GAIT_PHASES)
    stride = 0.2 * H * swing  # fore/aft distance between the feet [m]
    hip, shoulder = 0.52 * H, 0.82 * H
    leg_w, arm_w = 0.26 * W, 0.16 * W
    boxes = [
        (-0.35 * L, 0.35 * L, -0.2 * W, 0.2 * W, 0.87 * H, H),  # head
        (-0.5 * L, 0.5 * L, -0.4 * W, 0.4 * W, hip, 0.86 * H),  # torso
    ]
    colours: list[tuple[float, ...]] = [SKIN_RGB, rgb]
    for side, sign in ((-1.0, 1.0), (1.0, -1.0)):  # left leg forward when the right is back; arms opposite
        y0 = side * 0.2 * W - leg_w / 2
        x = sign * stride / 2
        boxes.append((x - 0.3 * L, x + 0.3 * L, y0, y0 + leg_w, 0.0, hip))
        colours.append(TROUSERS_RGB)
        ya = side * (0.4 * W + arm_w / 2) - arm_w / 2
        xa = -sign * 0.6 * stride / 2
        boxes.append((xa - 0.22 * L, xa + 0.22 * L, ya, ya + arm_w, 0.47 * H, shoulder))
        colours.append(_mix(rgb, (0, 0, 0), 0.15))
    return boxes, colours


def _cyclist(L: float, W: float, H: float, rgb: tuple[int, int, int], phase: int) -> tuple[list, list, list]:
    """Wheels, frame, handlebars and carrier of a bicycle ``L`` long, its rider ``H`` tall at the head, and the
    bicycle's front and rear lamps; the rider's legs pedal with the gait phase."""
    hl, r = L / 2.0, 0.34
    crank = 0.0 if phase < 0 else math.sin(2.0 * math.pi * phase / GAIT_PHASES)
    boxes = [
        (-hl, -hl + 2 * r, -0.04, 0.04, 0.0, 2 * r),  # rear wheel
        (hl - 2 * r, hl, -0.04, 0.04, 0.0, 2 * r),  # front wheel
        (-hl + r, hl - r, -0.04, 0.04, 0.42, 0.62),  # frame
        (hl - r - 0.12, hl - r, -W / 2, W / 2, 0.98, 1.04),  # handlebars
        (-hl + 0.05, -hl + 0.3, -0.08, 0.08, 0.72, 0.8),  # carrier (the rear lamp sits on it)
        (-0.3, 0.1, -0.2, 0.2, 1.0, 0.84 * H),  # rider's torso
        (-0.15, 0.1, -0.1, 0.1, 0.84 * H, H),  # rider's head
    ]
    colours: list[tuple[float, ...]] = [RUNNING_GEAR_RGB, RUNNING_GEAR_RGB, _mix(rgb, (200, 200, 200), 0.3), RUNNING_GEAR_RGB,
               RUNNING_GEAR_RGB, rgb, SKIN_RGB]
    for side, sign in ((-1.0, 1.0), (1.0, -1.0)):
        z0 = 0.35 + 0.12 * (1.0 + sign * crank)  # the foot on its pedal, up and down with the crank
        boxes.append((-0.15, 0.05, side * 0.14 - 0.06, side * 0.14 + 0.06, z0, 1.0))
        colours.append(TROUSERS_RGB)
    lamps = [Lamp(3, "front", -0.06, 0.06, 0.9, 0.98, "head"), Lamp(4, "rear", -0.05, 0.05, 0.73, 0.79, "brake")]
    return boxes, colours, lamps


@lru_cache(maxsize=512)
def body_for(kind: str, length_m: float, width_m: float, height_m: float, rgb: tuple[int, int, int],
             phase: int = -1) -> Body:
    """The box model of a road user of this kind, size [m], body colour and gait phase (pedestrians and cyclists:
    :func:`gait_phase`; -1 = standing), cached: bodies are immutable."""
    L, W, H = length_m, width_m, height_m
    hl, hw = L / 2.0, W / 2.0
    shadow: tuple[float, float] | None = None
    boxes: list[tuple[float, ...]] = []
    colours: list[tuple[float, ...]] = []
    lamps: list[Lamp] = []
    if kind == "truck":
        cab_len = min(2.4, 0.3 * L)
        boxes += [(-hl + 0.4, hl - 0.3, -hw + 0.1, hw - 0.1, 0.0, 0.9)]
        colours += [RUNNING_GEAR_RGB]
        boxes += [(hl - cab_len, hl, -hw + 0.05, hw - 0.05, 0.5, 0.82 * H)]
        colours += [_mix(rgb, (0, 0, 0), 0.2)]
        boxes += [(-hl, hl - cab_len - 0.2, -hw, hw, 0.9, H)]
        colours += [_mix(rgb, (215, 215, 210), 0.45)]
        lamps += _rear_cluster(2, hw, 0.95, 1.2)
        lamps += _front_cluster(1, hw - 0.05, 0.6, 0.85)
    elif kind == "motorcycle":
        boxes += [(-hl + 0.1, hl - 0.1, -0.08, 0.08, 0.0, 0.35)]
        colours += [RUNNING_GEAR_RGB]
        boxes += [(-hl + 0.3, hl - 0.2, -0.25 * W, 0.25 * W, 0.35, 0.85)]
        colours += [rgb]
        boxes += [(-0.45, 0.25, -0.22, 0.22, 0.85, H)]
        colours += [RIDER_RGB]
        lamps += [Lamp(1, "rear", -0.08, 0.08, 0.65, 0.78, "brake")]
        lamps += [Lamp(1, "rear", -0.25 * W, -0.25 * W + 0.07, 0.62, 0.72, "ind_left")]
        lamps += [Lamp(1, "rear", 0.25 * W - 0.07, 0.25 * W, 0.62, 0.72, "ind_right")]
        lamps += [Lamp(1, "front", -0.09, 0.09, 0.62, 0.8, "head")]
    elif kind == "obstacle":
        boxes += [(-hl, hl, -hw, hw, 0.0, H)]
        colours += [rgb]
    elif kind == "pedestrian":
        boxes, colours = _pedestrian(L, W, H, rgb, phase)
        shadow = (0.5 * L + 0.12 * H, 0.5 * W)  # under the feet
    elif kind == "cyclist":
        boxes, colours, lamps = _cyclist(L, W, H, rgb, phase)
        shadow = (hl, 0.12)  # a strip under the wheels
    else:  # car (and anything car-like)
        belt = 0.56 * H
        boxes += [(-hl + 0.25, hl - 0.25, -hw + 0.08, hw - 0.08, 0.0, 0.32)]
        colours += [RUNNING_GEAR_RGB]
        boxes += [(-hl, hl, -hw, hw, 0.3, belt)]
        colours += [rgb]
        boxes += [(-hl + 0.2 * L, hl - 0.3 * L, -hw + 0.12, hw - 0.12, belt, H)]
        colours += [_mix(rgb, GLASS_RGB, 0.65)]
        lamps += _rear_cluster(1, hw, belt - 0.22, belt - 0.04)
        lamps += [Lamp(2, "rear", -0.22, 0.22, H - 0.1, H - 0.03, "cbrake")]
        lamps += _front_cluster(1, hw, belt - 0.2, belt - 0.05)
    return _assemble(np.array(boxes, dtype=np.float64), np.array(colours, dtype=np.float64), lamps, shadow)
