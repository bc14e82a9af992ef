"""Box models of road users for the dashcam: body parts and lamps in the vehicle's own frame.

Vehicle frame: x forward from the centre [m], y to the right [m], z up from the road [m]. A body is a few axis-aligned
boxes (running gear, lower body, cabin or cargo box) sized from the actor's real length, width and height, plus lamps
that sit on the rear or front face of one box. The lamps are the cues anticipation depends on: tail/brake lights,
a centre high-mounted brake light, turn indicators, headlights.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Literal

import numpy as np

LampRole = Literal["brake", "cbrake", "ind_left", "ind_right", "head"]
Face = Literal["rear", "front"]

RUNNING_GEAR_RGB = (28, 28, 30)
GLASS_RGB = (38, 46, 58)
RIDER_RGB = (45, 45, 55)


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


def _assemble(boxes: np.ndarray, colours: np.ndarray, lamps: list[Lamp]) -> Body:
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
    footprint = np.array(
        (
            (lo[0] - 0.15, lo[2] - 0.15, 0.0),
            (hi[1] + 0.15, lo[2] - 0.15, 0.0),
            (hi[1] + 0.15, hi[3] + 0.15, 0.0),
            (lo[0] - 0.15, hi[3] + 0.15, 0.0),
        )
    )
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


@lru_cache(maxsize=256)
def body_for(kind: str, length_m: float, width_m: float, height_m: float, rgb: tuple[int, int, int]) -> Body:
    """The box model of a road user of this kind, size [m] and body colour (cached: bodies are immutable)."""
    L, W, H = length_m, width_m, height_m
    hl, hw = L / 2.0, W / 2.0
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
    return _assemble(np.array(boxes, dtype=np.float64), np.array(colours, dtype=np.float64), lamps)
