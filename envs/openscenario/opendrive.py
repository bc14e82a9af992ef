"""The part of OpenDRIVE (1.4-1.8) the importer maps: one straight road → our ``highway`` road, one 4-way
junction of straight arms → our ``intersection`` road.

A file maps when it holds one road without junctions whose plan view is straight (``line`` geometries, one
heading), with constant-width lanes in one lane section and no lane offset. The driving lanes on the right of
the reference line (ids -1, -2, ...: the road's own direction under right-hand traffic) become our lanes 0, 1,
...: -1 is the innermost, our leftmost. Lanes on the left (positive ids) carry traffic the other way, which our
one-direction highway has not: they may exist, but no entity may use them. Driving lanes must share one width;
a width above :data:`MAX_LANE_WIDTH_M` (a test-track pad such as Euro NCAP's 28 m lanes) maps to our widest lane
and the scenario says so in its description; lateral positions keep their metres from the lane centre.

An X-intersection maps when the file holds one junction and four straight roads that end at it, meet at right
angles, point at one centre and have one driving lane each way of one width (driving lanes beyond the innermost one
of each side, as Euro NCAP's own X-intersection has, are not ours: nothing may start on them); the junction's connecting roads are
not driven, since our intersection lays its own paths (straight across, a right and a left turn arc). Positions on
an approach keep their distance to the intersection centre, which sets the conflict timing. Points of the file
(a synchronisation's target positions) may also lie on a straight connecting road or be world coordinates:
:meth:`XIntersection.point_xy` places a lane position of any straight road of the file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from envs.errors import InputError
from envs.openscenario.xmlsafe import Node, parse_xml

MAX_LANE_WIDTH_M = 5.0
"""Widest lane of our roads (:class:`envs.scenario.RoadConfig`)."""
MIN_LANE_WIDTH_M = 2.5
"""Narrowest lane of our roads."""
SPEED_UNITS = {"m/s": 1.0, "km/h": 1.0 / 3.6, "mph": 0.44704}
"""OpenDRIVE speed units → m/s."""


class _BadNumber(ValueError):
    """A malformed number in an OpenDRIVE attribute (turned into an :class:`InputError` by :func:`load_road`)."""

    def __init__(self, node: Node, attr: str, text: str) -> None:
        super().__init__(attr)
        self.node, self.attr, self.text = node, attr, text


def _num(node: Node, attr: str, default: str = "0") -> float:
    """A finite number attribute."""
    text = node.attrs.get(attr, default)
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise _BadNumber(node, attr, str(text)) from None
    if not math.isfinite(value):
        raise _BadNumber(node, attr, str(text))
    return value


def _int(node: Node, attr: str) -> int:
    """An integer attribute (a lane id)."""
    value = _num(node, attr)
    if value != int(value):
        raise _BadNumber(node, attr, node.attrs.get(attr, ""))
    return int(value)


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
    :param lane_t_m: every lane id (driving or not: sidewalks, borders, shoulders) → lateral coordinate t of its
        centre [m], where a road user standing off the driving lanes may start (:meth:`any_lane_center_t`)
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
    lane_t_m: dict[int, float] = field(default_factory=dict)
    street_lamps: int = 0
    """Lit street lamps beside it (OpenDRIVE objects of type ``streetLamp`` whose subtype does not say Off)."""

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

    def any_lane_center_t(self, lane_id: int) -> float:
        """Lateral coordinate t of the centre of any lane of the road [m]: a driving lane, or a sidewalk, border,
        shoulder ... beside them (``ValueError`` for an id the road has not)."""
        if lane_id in self.right_lanes:
            return self.lane_center_t(lane_id)
        if lane_id not in self.lane_t_m:
            raise ValueError(f"lane {lane_id} is not a lane of road {self.road_id} (lanes: "
                             f"{', '.join(map(str, sorted(self.lane_t_m) or self.right_lanes))})")
        return self.lane_t_m[lane_id]

    def locate_left_t(self, t_m: float) -> int | None:
        """The left-hand (other direction) driving lane id holding lateral coordinate ``t``; None if none does."""
        for lid in self.left_lanes:
            centre = self.lane_t_m.get(lid)
            if centre is not None and abs(t_m - centre) <= self.lane_width_m / 2 + 1e-9:
                return lid
        return None

    def locate_t(self, t_m: float) -> tuple[int, float]:
        """The right driving lane id holding lateral coordinate ``t`` and the offset from its centre (+ = left)."""
        depth = -t_m - self.inner_offset_m
        k = int(math.floor(depth / self.lane_width_m))
        if depth < -1e-9 or k >= len(self.right_lanes):
            raise ValueError(f"t = {t_m:g} m is off the right-hand driving lanes of road {self.road_id}")
        k = min(max(k, 0), len(self.right_lanes) - 1)
        lane = self.right_lanes[k]
        return lane, t_m - self.lane_center_t(lane)


@dataclass(frozen=True)
class Arm:
    """One approach of an X-intersection: a straight road with one driving lane each way.

    :param road_id: the arm road's id
    :param junction_at_end: whether the arm meets the junction at s = length (else at s = 0)
    :param length_m: the arm road's length [m]
    :param end_to_centre_m: distance from the arm's junction end to the intersection centre [m]
    :param outward: unit vector from the centre out along the arm
    """

    road_id: str
    junction_at_end: bool
    length_m: float
    end_to_centre_m: float
    outward: tuple[float, float]

    @property
    def approach_lane(self) -> int:
        """The lane id that drives toward the junction (right-hand traffic: -1 along s, 1 against it)."""
        return -1 if self.junction_at_end else 1

    def to_centre_m(self, s_m: float) -> float:
        """Distance along the arm from s to the intersection centre [m]."""
        return (self.length_m - s_m if self.junction_at_end else s_m) + self.end_to_centre_m


@dataclass(frozen=True)
class RoadLine:
    """A road of the file whose plan view is one straight line, with constant-width lanes in one lane section.

    :param x0_m: start of the reference line, x [m]
    :param y0_m: start of the reference line, y [m]
    :param heading_rad: heading of the reference line [rad]
    :param length_m: road length [m]
    :param lane_t_m: lane id → lateral coordinate t of the lane's centre [m] (t grows to the left)
    """

    x0_m: float
    y0_m: float
    heading_rad: float
    length_m: float
    lane_t_m: dict[int, float]

    def point_xy(self, lane_id: int, s_m: float, offset_m: float = 0.0) -> tuple[float, float]:
        """World coordinates [m] of a lane position (``offset_m`` from the lane centre, + = left)."""
        if lane_id not in self.lane_t_m:
            raise ValueError(f"lane {lane_id} is not a lane of the road (lanes: "
                             f"{', '.join(map(str, sorted(self.lane_t_m)))})")
        if not -1e-9 <= s_m <= self.length_m + 1e-9:
            raise ValueError(f"s = {s_m:g} m is off the road (0..{self.length_m:g} m)")
        return self.at_xy(s_m, self.lane_t_m[lane_id] + offset_m)

    def at_xy(self, s_m: float, t_m: float) -> tuple[float, float]:
        """World coordinates [m] of road coordinates (s along the reference line, t to its left) [m]."""
        c, n = math.cos(self.heading_rad), math.sin(self.heading_rad)
        return self.x0_m + s_m * c - t_m * n, self.y0_m + s_m * n + t_m * c


@dataclass(frozen=True)
class XIntersection:
    """An OpenDRIVE junction of four perpendicular straight arms with one lane each way → our ``intersection``.

    :param centre_xy: the intersection centre in the file's world coordinates [m]
    :param lines: road id → its straight line, for every straight road of the file (the arms, and connecting roads
        of one line and constant lanes), so that :meth:`point_xy` can place lane positions on them
    """

    junction_id: str
    arms: dict[str, Arm]
    lane_width_m: float
    speed_limit_kmh: float | None = None
    centre_xy: tuple[float, float] = (0.0, 0.0)
    lines: dict[str, RoadLine] = field(default_factory=dict)

    def point_xy(self, road_id: str, lane_id: int, s_m: float, offset_m: float = 0.0) -> tuple[float, float]:
        """World coordinates [m] of a lane position on a straight road of the file; ``ValueError`` for a road that
        is unknown or not one straight line."""
        if road_id not in self.lines:
            known = ", ".join(sorted(self.lines))
            raise ValueError(f"road {road_id} is not a straight road of the file (straight roads: {known})")
        return self.lines[road_id].point_xy(lane_id, s_m, offset_m)

    @property
    def approach_length_m(self) -> float:
        """The shortest arm [m] (our approaches are all as long)."""
        return min(a.length_m for a in self.arms.values())

    def arm(self, road_id: str) -> Arm:
        if road_id not in self.arms:
            raise ValueError(f"road {road_id} is not an approach of junction {self.junction_id} "
                             f"(approaches: {', '.join(self.arms)})")
        return self.arms[road_id]

    def relation(self, ego_road: str, other_road: str) -> str:
        """Where another approach lies seen by the ego driving in: ``left``, ``right``, ``oncoming`` or ``same``."""
        e, a = self.arm(ego_road).outward, self.arm(other_road).outward
        dot = e[0] * a[0] + e[1] * a[1]
        if dot > 0.5:
            return "same"
        if dot < -0.5:
            return "oncoming"
        left = (e[1], -e[0])  # left of the ego's heading (-e), rotated +90 degrees
        return "left" if a[0] * left[0] + a[1] * left[1] > 0.5 else "right"

    def turn(self, entry_road: str, exit_road: str) -> str:
        """The turn from one approach to the exit of another: ``straight``, ``left`` or ``right``."""
        side = self.relation(entry_road, exit_road)
        if side == "same":
            raise ValueError("a route back out of its own approach (a U-turn) does not map")
        return {"oncoming": "straight", "left": "left", "right": "right"}[side]


def _x_intersection(root: Node, junction: Node, no) -> XIntersection:
    """Map one junction with four straight arms (and its connecting roads, whose geometry ours replaces)."""
    jid = junction.attrs.get("id", "")
    jp = f"OpenDRIVE/junction[{jid}]"
    arms: dict[str, tuple[Arm, tuple[float, float]]] = {}
    widths: set[float] = set()
    lines = {rid: line for rid, line in ((r.attrs.get("id", ""), _road_line(r)) for r in root.all("road"))
             if line is not None}
    for road in root.all("road"):
        if road.attrs.get("junction", "-1") != "-1":
            continue  # a connecting road inside the junction: our intersection lays its own paths
        rp = f"OpenDRIVE/road[{road.attrs.get('id', '')}]"
        link = road.child("link")
        ends = [e for e in (link.children if link is not None else [])
                if e.attrs.get("elementType") == "junction" and e.attrs.get("elementId") == jid]
        if len(ends) != 1:
            raise no(road, rp, f"every road outside the junction must be an approach of junction {jid}")
        plan_view = road.child("planView")
        geometries = plan_view.all("geometry") if plan_view is not None else []
        if len(geometries) != 1 or [c.tag for c in geometries[0].children] != ["line"]:
            raise no(road, f"{rp}/planView", "an approach must be one straight line")
        g = geometries[0]
        x0, y0, h = (_num(g, k) for k in ("x", "y", "hdg"))
        length = _num(road, "length")
        at_end = ends[0].tag == "successor"
        lanes = road.child("lanes")
        section = lanes.child("laneSection") if lanes is not None else None
        if lanes is None or section is None or len(lanes.all("laneSection")) != 1:
            raise no(road, f"{rp}/lanes", "an approach needs exactly one laneSection")
        # our approaches have one lane each way: the innermost driving lane of each side (Euro NCAP's own
        # X-intersection has a wider outer driving lane beside it, where nothing of ours drives)
        right, _, wr = _side(section.child("right"), -1, f"{rp}/lanes/laneSection/right", no, innermost=True)
        left, _, wl = _side(section.child("left"), 1, f"{rp}/lanes/laneSection/left", no, innermost=True)
        if right != [-1] or left != [1]:
            raise no(section, f"{rp}/lanes/laneSection",
                     "our intersection has one driving lane each way on every approach")
        widths.update((round(wr, 6), round(wl, 6)))
        d = (math.cos(h), math.sin(h))
        point = (x0 + length * d[0], y0 + length * d[1]) if at_end else (x0, y0)
        outward = (-d[0], -d[1]) if at_end else d
        arms[road.attrs.get("id", "")] = (Arm(road.attrs.get("id", ""), at_end, length, 0.0, outward), point)
    if len(arms) != 4:
        raise no(junction, jp, f"our intersection has four approaches (found {len(arms)})")
    if len(widths) != 1:
        raise no(junction, jp, "the approaches' lanes must share one width")
    cx = sum(p[0] for _, p in arms.values()) / 4
    cy = sum(p[1] for _, p in arms.values()) / 4
    out: dict[str, Arm] = {}
    for rid, (arm, (px, py)) in arms.items():
        off_axis = (px - cx) * arm.outward[1] - (py - cy) * arm.outward[0]
        if abs(off_axis) > 0.5:
            raise no(junction, jp, f"approach {rid} does not point at the intersection centre")
        out[rid] = Arm(rid, arm.junction_at_end, arm.length_m, math.hypot(px - cx, py - cy), arm.outward)
    vectors = [a.outward for a in out.values()]
    for v in vectors:
        if sum(1 for u in vectors if abs(u[0] * v[0] + u[1] * v[1]) < 1e-3) != 2:
            raise no(junction, jp, "the four approaches must meet at right angles")
    width = widths.pop()
    if not MIN_LANE_WIDTH_M <= width <= MAX_LANE_WIDTH_M:
        raise no(junction, jp, f"lanes of {width:g} m do not map "
                               f"(our lanes are {MIN_LANE_WIDTH_M:g}..{MAX_LANE_WIDTH_M:g} m)")
    limits = [_speed_limit(r) for r in root.all("road") if r.attrs.get("junction", "-1") == "-1"]
    return XIntersection(jid, out, width, next((v for v in limits if v is not None), None), (cx, cy), lines)


def _road_line(road: Node) -> RoadLine | None:
    """The :class:`RoadLine` of a road whose plan view is one line and whose lanes (one lane section) have constant
    widths; None for any other road (positions on it do not map)."""
    plan_view = road.child("planView")
    geometries = plan_view.all("geometry") if plan_view is not None else []
    lanes = road.child("lanes")
    sections = lanes.all("laneSection") if lanes is not None else []
    if len(geometries) != 1 or [c.tag for c in geometries[0].children] != ["line"] or len(sections) != 1:
        return None
    if lanes is not None and any(abs(_num(off, k)) > 1e-9 for off in lanes.all("laneOffset") for k in "abcd"):
        return None
    lane_t = _lane_centres(sections[0])
    if lane_t is None:
        return None
    g = geometries[0]
    return RoadLine(_num(g, "x"), _num(g, "y"), _num(g, "hdg"), _num(road, "length"), lane_t)


def _lane_centres(section: Node) -> dict[int, float] | None:
    """Lane id → t of its centre [m] for every lane of a lane section, or None when a width is not constant."""
    lane_t: dict[int, float] = {}
    for side, sign in (("right", -1), ("left", 1)):
        node = section.child(side)
        edge = 0.0
        for lane in sorted(node.all("lane") if node is not None else [], key=lambda n: abs(_int(n, "id"))):
            records = lane.all("width")
            if len(records) != 1 or any(abs(_num(records[0], k)) > 1e-9 for k in "bcd"):
                return None
            w = _num(records[0], "a")
            lane_t[_int(lane, "id")] = sign * (edge + w / 2)
            edge += w
    return lane_t


def load_road(path: Path) -> StraightRoad | XIntersection:
    """Read an OpenDRIVE file and map it to a :class:`StraightRoad`, or raise an :class:`InputError` saying why
    it cannot be (a junction, a curve, lanes of several widths ...)."""
    root = parse_xml(path, "OpenDRIVE")
    fname = str(path)

    def no(node: Node, where: str, reason: str) -> InputError:
        return InputError(reason, file=fname, field=f"{where} (line {node.line})")

    try:
        return _load(root, fname, no)
    except _BadNumber as err:
        raise no(err.node, f"OpenDRIVE/{err.node.tag}@{err.attr}",
                 f"needs a finite number (got {err.text[:60]!r})") from None


def _load(root: Node, fname: str, no) -> StraightRoad | XIntersection:
    """:func:`load_road` on the parsed file."""

    if root.tag != "OpenDRIVE":
        raise InputError(f"not an OpenDRIVE file (root element {root.tag!r})", file=fname)
    roads = root.all("road")
    junctions = root.all("junction")
    if len(junctions) == 1:
        return _x_intersection(root, junctions[0], no)
    if junctions or len(roads) != 1:
        node = junctions[0] if junctions else root
        raise no(node, "OpenDRIVE/junction" if junctions else "OpenDRIVE",
                 "only one straight road, or one 4-way junction of straight arms, maps to our roads "
                 f"(found {len(roads)} roads, {len(junctions)} junctions)")
    road = roads[0]
    rp = f"OpenDRIVE/road[{road.attrs.get('id', '')}]"
    length = _num(road, "length", "nan")
    if length <= 0:
        raise no(road, rp, f"needs a positive length (got {road.attrs.get('length')!r})")
    plan_view = road.child("planView")
    geometries = plan_view.all("geometry") if plan_view is not None else []
    if not geometries:
        raise no(road, f"{rp}/planView", "needs a planView geometry")
    headings = set()
    for g in geometries:
        kinds = [c.tag for c in g.children]
        if kinds != ["line"]:
            raise no(g, f"{rp}/planView/geometry",
                     f"only straight roads map to our highway (got {', '.join(kinds) or 'nothing'})")
        headings.add(round(_num(g, "hdg"), 9))
    if len(headings) != 1:
        raise no(road, f"{rp}/planView", "the line geometries turn; only one straight line maps to our highway")
    lanes = road.child("lanes")
    if lanes is None or len(lanes.all("laneSection")) != 1:
        raise no(lanes or road, f"{rp}/lanes",
                 "needs exactly one laneSection (lanes that change along the road do not map)")
    for off in lanes.all("laneOffset"):
        if any(abs(_num(off, k)) > 1e-9 for k in "abcd"):
            raise no(off, f"{rp}/lanes/laneOffset", "a lane offset does not map to our highway")
    section = lanes.child("laneSection")
    assert section is not None  # checked above: exactly one laneSection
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
                        speed_limit_kmh=_speed_limit(road), x0_m=_num(first, "x"),
                        y0_m=_num(first, "y"), heading_rad=_num(first, "hdg"), lane_t_m=_lane_centres(section) or {},
                        street_lamps=_lit_street_lamps(road))


def _lit_street_lamps(road: Node) -> int:
    """How many lit street lamps a road's ``objects`` hold (type ``streetLamp``, a subtype not ending in Off)."""
    objects = road.child("objects")
    return sum(1 for o in (objects.all("object") if objects is not None else [])
               if o.attrs.get("type") == "streetLamp" and not str(o.attrs.get("subtype", "")).lower().endswith("off"))


def _side(side: Node | None, sign: int, where: str, no, innermost: bool = False) -> tuple[list[int], float, float]:
    """Driving lane ids of one side (innermost first), the width of non-driving lanes inside them, their width;
    ``innermost``: only the innermost driving lane (the lanes beyond it are not ours)."""
    if side is None:
        return [], 0.0, 0.0
    lanes = sorted(side.all("lane"), key=lambda n: abs(_int(n, "id")))
    driving: list[int] = []
    inner = 0.0
    widths: set[float] = set()
    for lane in lanes:
        lid = _int(lane, "id")
        records = lane.all("width")
        if len(records) != 1 or any(abs(_num(records[0], k)) > 1e-9 for k in "bcd"):
            raise no(lane, f"{where}/lane[{lid}]", "only lanes of constant width map (one width record, b = c = d = 0)")
        w = _num(records[0], "a")
        if lane.attrs.get("type") == "driving":
            if driving and innermost:
                break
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
            return _num(speed, "max") * SPEED_UNITS.get(speed.attrs.get("unit", "m/s"), 1.0) * 3.6
    return None
