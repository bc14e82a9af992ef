"""The part of OpenDRIVE (1.4-1.8) the importer maps: one straight road → our ``highway`` road.

A file maps when it holds one road without junctions whose plan view is straight (``line`` geometries, one
heading), with constant-width lanes in one lane section and no lane offset. The driving lanes on the right of
the reference line (ids -1, -2, ...: the road's own direction under right-hand traffic) become our lanes 0, 1,
...: -1 is the innermost, our leftmost. Lanes on the left (positive ids) carry traffic the other way, which our
one-direction highway has not: they may exist, but no entity may use them. Driving lanes must share one width;
a width above :data:`MAX_LANE_WIDTH_M` (a test-track pad such as Euro NCAP's 28 m lanes) maps to our widest lane
and the scenario says so in its description; lateral positions keep their metres from the lane centre.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from envs.errors import InputError
from envs.openscenario.xmlsafe import Node, parse_xml

MAX_LANE_WIDTH_M = 5.0
"""Widest lane of our roads (:class:`envs.scenario.RoadConfig`)."""
MIN_LANE_WIDTH_M = 2.5
"""Narrowest lane of our roads."""
SPEED_UNITS = {"m/s": 1.0, "km/h": 1.0 / 3.6, "mph": 0.44704}
"""OpenDRIVE speed units → m/s."""


@dataclass(frozen=True)
class StraightRoad:
    """A straight OpenDRIVE road as the importer uses it.

    :param road_id: the road's id (what positions name as ``roadId``)
    :param length_m: road length [m]
    :param lane_width_m: width of its driving lanes in the file [m]
    :param right_lanes: the right-hand driving lane ids, innermost first (-1, -2, ...)
    :param left_lanes: the left-hand driving lane ids (traffic the other way; unusable here)
    :param inner_offset_m: distance from the reference line to the innermost right driving lane [m]
    :param speed_limit_kmh: the road's speed limit if the file gives one
    :param x0_m: start of the reference line, x [m]
    :param y0_m: start of the reference line, y [m]
    :param heading_rad: heading of the reference line [rad]
    """

    road_id: str
    length_m: float
    lane_width_m: float
    right_lanes: tuple[int, ...]
    left_lanes: tuple[int, ...]
    inner_offset_m: float = 0.0
    speed_limit_kmh: float | None = None
    x0_m: float = 0.0
    y0_m: float = 0.0
    heading_rad: float = 0.0

    @property
    def our_lane_width_m(self) -> float:
        """The lane width of our road: the file's, capped at :data:`MAX_LANE_WIDTH_M`."""
        return min(self.lane_width_m, MAX_LANE_WIDTH_M)

    def our_lane(self, lane_id: int) -> int:
        """Our lane index of a right-hand driving lane id (-1 → 0); ``ValueError`` for any other lane."""
        if lane_id not in self.right_lanes:
            kind = "carries traffic the other way (our highway has one direction)" if lane_id in self.left_lanes else \
                "is not a driving lane of the road"
            raise ValueError(f"lane {lane_id} of road {self.road_id} {kind}; driving lanes: "
                             f"{', '.join(map(str, self.right_lanes))}")
        return self.right_lanes.index(lane_id)

    def lane_id(self, our_lane: int) -> int:
        """The OpenDRIVE lane id of our lane index."""
        return self.right_lanes[our_lane]

    def lane_center_t(self, lane_id: int) -> float:
        """Lateral coordinate t of a right driving lane's centre [m] (t grows to the left)."""
        k = self.our_lane(lane_id)
        return -(self.inner_offset_m + (k + 0.5) * self.lane_width_m)

    def locate_t(self, t_m: float) -> tuple[int, float]:
        """The right driving lane id holding lateral coordinate ``t`` and the offset from its centre (+ = left)."""
        depth = -t_m - self.inner_offset_m
        k = int(math.floor(depth / self.lane_width_m))
        if depth < -1e-9 or k >= len(self.right_lanes):
            raise ValueError(f"t = {t_m:g} m is off the right-hand driving lanes of road {self.road_id}")
        k = min(max(k, 0), len(self.right_lanes) - 1)
        lane = self.right_lanes[k]
        return lane, t_m - self.lane_center_t(lane)


def load_road(path: Path) -> StraightRoad:
    """Read an OpenDRIVE file and map it to a :class:`StraightRoad`, or raise an :class:`InputError` saying why
    it cannot be (a junction, a curve, lanes of several widths ...)."""
    root = parse_xml(path, "OpenDRIVE")
    fname = str(path)

    def no(node: Node, where: str, reason: str) -> InputError:
        return InputError(reason, file=fname, field=f"{where} (line {node.line})")

    if root.tag != "OpenDRIVE":
        raise InputError(f"not an OpenDRIVE file (root element {root.tag!r})", file=fname)
    roads = root.all("road")
    junctions = root.all("junction")
    if junctions or len(roads) != 1:
        node = junctions[0] if junctions else root
        raise no(node, "OpenDRIVE/junction" if junctions else "OpenDRIVE",
                 "intersections are not supported yet (crossing tests such as CCFtap, CCCscp): only one straight "
                 f"road without junctions maps to our highway road (found {len(roads)} roads, "
                 f"{len(junctions)} junctions)")
    road = roads[0]
    rp = f"OpenDRIVE/road[{road.attrs.get('id', '')}]"
    try:
        length = float(road.attrs.get("length", "nan"))
    except ValueError:
        length = math.nan
    if not math.isfinite(length) or length <= 0:
        raise no(road, rp, f"needs a positive length (got {road.attrs.get('length')!r})")
    geometries = road.child("planView").all("geometry") if road.child("planView") is not None else []
    if not geometries:
        raise no(road, f"{rp}/planView", "needs a planView geometry")
    headings = set()
    for g in geometries:
        kinds = [c.tag for c in g.children]
        if kinds != ["line"]:
            raise no(g, f"{rp}/planView/geometry",
                     f"only straight roads map to our highway (got {', '.join(kinds) or 'nothing'})")
        headings.add(round(float(g.attrs.get("hdg", "0")), 9))
    if len(headings) != 1:
        raise no(road, f"{rp}/planView", "the line geometries turn; only one straight line maps to our highway")
    lanes = road.child("lanes")
    if lanes is None or len(lanes.all("laneSection")) != 1:
        raise no(lanes or road, f"{rp}/lanes",
                 "needs exactly one laneSection (lanes that change along the road do not map)")
    for off in lanes.all("laneOffset"):
        if any(abs(float(off.attrs.get(k, "0"))) > 1e-9 for k in "abcd"):
            raise no(off, f"{rp}/lanes/laneOffset", "a lane offset does not map to our highway")
    section = lanes.child("laneSection")
    right, inner_offset, width = _side(section.child("right"), -1, f"{rp}/lanes/laneSection/right", no)
    left, _, left_width = _side(section.child("left"), 1, f"{rp}/lanes/laneSection/left", no)
    if not right:
        raise no(section, f"{rp}/lanes/laneSection", "no driving lane on the right of the reference line")
    if width < MIN_LANE_WIDTH_M:
        raise no(section, f"{rp}/lanes/laneSection/right",
                 f"lanes of {width:g} m are narrower than our narrowest ({MIN_LANE_WIDTH_M:g} m)")
    first = geometries[0]
    return StraightRoad(road_id=road.attrs.get("id", ""), length_m=length, lane_width_m=width,
                        right_lanes=tuple(right), left_lanes=tuple(left), inner_offset_m=inner_offset,
                        speed_limit_kmh=_speed_limit(road), x0_m=float(first.attrs.get("x", "0")),
                        y0_m=float(first.attrs.get("y", "0")), heading_rad=float(first.attrs.get("hdg", "0")))


def _side(side: Node | None, sign: int, where: str, no) -> tuple[list[int], float, float]:
    """Driving lane ids of one side (innermost first), the width of non-driving lanes inside them, their width."""
    if side is None:
        return [], 0.0, 0.0
    lanes = sorted(side.all("lane"), key=lambda n: abs(int(n.attrs.get("id", "0"))))
    driving: list[int] = []
    inner = 0.0
    widths: set[float] = set()
    for lane in lanes:
        lid = int(lane.attrs.get("id", "0"))
        records = lane.all("width")
        if len(records) != 1 or any(abs(float(records[0].attrs.get(k, "0"))) > 1e-9 for k in "bcd"):
            raise no(lane, f"{where}/lane[{lid}]", "only lanes of constant width map (one width record, b = c = d = 0)")
        w = float(records[0].attrs.get("a", "0"))
        if lane.attrs.get("type") == "driving":
            if driving and abs(lid) != abs(driving[-1]) + 1:
                raise no(lane, f"{where}/lane[{lid}]", "a non-driving lane between driving lanes does not map")
            driving.append(lid)
            widths.add(round(w, 6))
        elif not driving:
            inner += w
    if len(widths) > 1:
        shown = ", ".join(f"{w:g}" for w in sorted(widths))
        raise no(side, where, f"driving lanes of several widths ({shown} m) do not map")
    return driving, inner, widths.pop() if widths else 0.0


def _speed_limit(road: Node) -> float | None:
    for t in road.all("type"):
        speed = t.child("speed")
        if speed is not None and speed.attrs.get("max") not in (None, "no limit", "undefined"):
            try:
                return float(speed.attrs["max"]) * SPEED_UNITS.get(speed.attrs.get("unit", "m/s"), 1.0) * 3.6
            except ValueError:
                return None
    return None
