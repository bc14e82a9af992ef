"""Static ground geometry of a highway-env road: shoulders, lane surfaces, lane markings, street-light pools.

Built once per episode from ``road.network`` (every lane of every edge; straight, circular, sine and poly lanes alike,
through ``lane.position(s, lateral)``), so the dashcam never touches the simulation while rendering. Lane markings
follow highway-env: ``line_types[0]`` is the left edge (lateral ``-width/2``), ``line_types[1]`` the right edge;
``STRIPED`` gives 3 m dashes every 4.33 m anchored at the lane's origin (as in ``highway_env.road.graphics``),
``CONTINUOUS`` and ``CONTINUOUS_LINE`` a solid line, ``NONE`` nothing. A road edge (a solid line) gets a shoulder.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

import numpy as np
from highway_env.road.lane import AbstractLane, LineType, StraightLane
from highway_env.road.road import Road

STRIPE_SPACING_M = 4.33
"""Dash period of a striped line [m] (highway-env's ``LaneGraphics.STRIPE_SPACING``)."""
STRIPE_LENGTH_M = 3.0
"""Dash length [m] (highway-env's ``LaneGraphics.STRIPE_LENGTH``)."""
LINE_WIDTH_M = 0.2
"""Painted line width [m]."""
SHOULDER_M = 2.5
"""Shoulder width beyond a solid road-edge line [m]."""
STREET_LIGHT_SPACING_M = 50.0
"""Distance between street lights along a road edge [m]."""
STREET_LIGHT_POOL_M = 14.0
"""Length of the lit pool under a street light [m]."""
STREET_LIGHT_HEIGHT_M = 8.0
"""Height of a street-light lamp [m]."""
STEP_STRAIGHT_M = 20.0
STEP_CURVED_M = 2.0


class Layer(IntEnum):
    """Ground layers, painted in this order."""

    SHOULDER = 0
    SURFACE = 1
    POOL = 2
    MARKING = 3


@dataclass(frozen=True)
class RoadMesh:
    """Ground quads of a road on the plane z = 0.

    :param quads: corners ``(N, 4, 2)`` (x, y) [m], convex, sorted by layer
    :param layers: :class:`Layer` of each quad ``(N,)``
    :param strips: id of the strip (one lane's surface, one edge line, one dash set, ...) a quad belongs to ``(N,)``;
        quads of one strip never overlap, so they can be filled in one even-odd polygon call
    :param lamps: street-light lamp positions ``(M, 3)`` (x, y, z) [m]
    :param poles: street-light pole foot positions ``(M, 2)`` [m]
    """

    quads: np.ndarray
    layers: np.ndarray
    strips: np.ndarray
    lamps: np.ndarray
    poles: np.ndarray


def _samples(lane: AbstractLane, start: float, end: float) -> np.ndarray:
    """Longitudinal stations [m] from ``start`` to ``end``, finer on curved lanes."""
    step = STEP_STRAIGHT_M if type(lane) is StraightLane else STEP_CURVED_M
    count = max(1, math.ceil((end - start) / step))
    return np.linspace(start, end, count + 1)


def _positions(lane: AbstractLane, stations: np.ndarray, lateral: np.ndarray) -> np.ndarray:
    """``lane.position(s, lateral)`` for arrays of stations and offsets [m] → ``(n, 2)``; vectorised on straight lanes
    (the same formula as ``StraightLane.position``), one call per point on the others."""
    if type(lane) is StraightLane:
        return lane.start + stations[:, None] * lane.direction + lateral[:, None] * lane.direction_lateral
    return np.array([lane.position(s, lat) for s, lat in zip(stations, lateral)], dtype=np.float64)


def _strip(lane: AbstractLane, stations: np.ndarray, lat_a: np.ndarray, lat_b: np.ndarray) -> np.ndarray:
    """Quads ``(len(stations) - 1, 4, 2)`` between lateral offsets ``lat_a`` and ``lat_b`` (per station) [m]."""
    edge_a = _positions(lane, stations, np.asarray(lat_a, dtype=np.float64))
    edge_b = _positions(lane, stations, np.asarray(lat_b, dtype=np.float64))
    return np.stack((edge_a[:-1], edge_a[1:], edge_b[1:], edge_b[:-1]), axis=1)


def _dashes(lane: AbstractLane, edge_sign: float) -> np.ndarray:
    """Dash quads ``(n, 4, 2)`` of a striped line on the lane's left (``edge_sign`` -1) or right (+1) edge."""
    length = float(lane.length)
    starts = np.arange(0.0, length, STRIPE_SPACING_M)
    ends = np.minimum(starts + STRIPE_LENGTH_M, length)
    keep = ends - starts > 0.1
    starts, ends = starts[keep], ends[keep]
    edge = edge_sign * np.array([lane.width_at(s) / 2.0 for s in starts])
    half = LINE_WIDTH_M / 2.0
    inner = (_positions(lane, starts, edge - half), _positions(lane, ends, edge - half))
    outer = (_positions(lane, ends, edge + half), _positions(lane, starts, edge + half))
    return np.stack((*inner, *outer), axis=1)


def _half_widths(lane: AbstractLane, stations: np.ndarray) -> np.ndarray:
    return np.array([lane.width_at(s) / 2.0 for s in stations])


def build_road_mesh(road: Road, street_lights: bool = False) -> RoadMesh:
    """Ground quads of every lane of ``road``; street-light pools and lamps along road edges if ``street_lights``."""
    quads: list[np.ndarray] = []
    layers: list[np.ndarray] = []
    strips: list[np.ndarray] = []
    lamps: list[tuple[float, float, float]] = []
    poles: list[tuple[float, float]] = []

    def add(layer: Layer, block: np.ndarray) -> None:
        if len(block):
            quads.append(block)
            layers.append(np.full(len(block), int(layer), dtype=np.int8))
            strips.append(np.full(len(block), len(strips), dtype=np.int32))

    half_line = LINE_WIDTH_M / 2.0
    for lane in road.network.lanes_list():
        length = float(lane.length)
        stations = _samples(lane, 0.0, length)
        half = _half_widths(lane, stations)
        add(Layer.SURFACE, _strip(lane, stations, -half, half))
        for side, sign in ((0, -1.0), (1, 1.0)):
            kind = lane.line_types[side]
            edge = sign * half
            if kind in (LineType.CONTINUOUS, LineType.CONTINUOUS_LINE):
                add(Layer.MARKING, _strip(lane, stations, edge - half_line, edge + half_line))
                add(Layer.SHOULDER, _strip(lane, stations, edge, edge + sign * SHOULDER_M))
                if street_lights:
                    for s in np.arange(STREET_LIGHT_SPACING_M / 2.0, length, STREET_LIGHT_SPACING_M):
                        w = lane.width_at(s) / 2.0
                        x, y = lane.position(s, sign * (w + SHOULDER_M))
                        poles.append((float(x), float(y)))
                        lx, ly = lane.position(s, sign * (w + SHOULDER_M - 1.5))
                        lamps.append((float(lx), float(ly), STREET_LIGHT_HEIGHT_M))
                        half_pool = STREET_LIGHT_POOL_M / 2
                        pool = _samples(lane, max(0.0, s - half_pool), min(length, s + half_pool))
                        hp = _half_widths(lane, pool)
                        add(Layer.POOL, _strip(lane, pool, sign * (hp + SHOULDER_M), -sign * hp))
            elif kind == LineType.STRIPED:
                add(Layer.MARKING, _dashes(lane, sign))
    if not quads:
        empty = np.empty((0, 4, 2))
        return RoadMesh(empty, np.empty(0, np.int8), np.empty(0, np.int32), np.empty((0, 3)), np.empty((0, 2)))
    all_quads = np.concatenate(quads)
    all_layers = np.concatenate(layers)
    order = np.argsort(all_layers, kind="stable")
    return RoadMesh(
        quads=all_quads[order],
        layers=all_layers[order],
        strips=np.concatenate(strips)[order],
        lamps=np.array(lamps, dtype=np.float64).reshape(-1, 3),
        poles=np.array(poles, dtype=np.float64).reshape(-1, 2),
    )
