"""OpenSCENARIO 1.x → our scenario format: one file (or a distribution over one) → suite data.

:func:`import_suite_data` returns the same mapping a YAML suite file holds (``suite``, ``description``,
``scenarios``), which :func:`envs.suite.parse_suite` validates into :class:`envs.scenario.Scenario` s; so an
imported file and the YAML written from it (``testbed scenarios import``) are the same scenarios, hash for hash.

What maps (everything else is one ``FILE: element/path (line N): reason`` error, never a silently different
scenario):

* Entities: the ego is the entity named ``Ego`` (any case) or the one ``ego=`` names; vehicles of category car
  and van are our ``car``, truck, bus and trailers ``truck``, motorbike ``motorcycle``, bicycle ``cyclist``, a
  ``Pedestrian`` our ``pedestrian`` (a child below 1.4 m), a ``MiscObject`` an
  ``obstacle``. Our bodies keep our dimensions for their type; the file's bounding boxes (reference point,
  length) set the bumper-to-bumper gaps, so gaps and conflict timing are the file's.
* Init: ``TeleportAction`` to a ``LanePosition``, ``RelativeLanePosition``, ``RoadPosition``,
  ``RelativeRoadPosition``, ``RelativeObjectPosition`` or ``WorldPosition`` on the straight road
  (:mod:`envs.openscenario.opendrive`); a step ``SpeedAction``; an ``EnvironmentAction`` → ``conditions``.
  At an X-intersection (our ``intersection`` road): a ``LanePosition`` on an approach lane (or a ``RoadPosition``
  or ``WorldPosition`` on its centre line, heading in) gives the approach
  (left, right, oncoming: as seen by the ego) and the front bumper's distance to the centre; an
  ``AssignRouteAction`` gives the turn (the road of its last waypoint; straight without one); an actor speeding
  up sets off along its path (``cross``). A car crossing straight from the left or the right that a
  ``SynchronizeAction`` times to the ego from the start (Euro NCAP's CCCscp: ``TargetPositionMaster`` and
  ``TargetPosition`` a ``LanePosition`` on any straight road of the file, a connecting road included, or a
  ``WorldPosition``; ``FinalSpeed`` absolute) gets our ``sync`` (:class:`envs.scenario.ApproachSync`): the
  impact location where the file's synchronisation makes the two meet, both holding their speeds
  (:meth:`_Builder._approach_sync`). It holds ``FinalSpeed`` from the start; when the file starts it elsewhere
  or at another speed (leaving the profile to the simulator), the description says so. A
  ``FollowTrajectoryAction`` polyline straight on along a car's own lane is the way our car crosses anyway
  (:meth:`_Builder._crossing_trajectory`); a turning or timed one does not map.
* Storyboard: actor ``SpeedAction`` (linear, by rate, time or distance) → ``brake`` / ``accelerate``, a step one
  → ``set_speed`` (a crossing road user's step start from a standstill → its path's ``delay_s`` without
  ``accel_ms2``; at an intersection a step does not map);
  ``LongitudinalDistanceAction`` (not continuous, at the start) → the actor's start gap; ``LaneChangeAction`` →
  ``change_lane``; ``LightStateAction`` on indicators or warning lights → ``signal``; ``VariableAction`` s feed
  ``VariableCondition`` s. Start triggers: ``SimulationTimeCondition``, ``StoryboardElementStateCondition`` on an
  element whose time is known, ``ParameterCondition``, ``VariableCondition``, ``TraveledDistanceCondition`` of
  an actor, ``RelativeDistanceCondition`` (freespace, longitudinal) and ``TimeToCollisionCondition`` between the
  ego and the actor, the ego's ``SpeedCondition`` — at most one condition that depends on the run per event.
* Road users crossing (:mod:`envs.openscenario.vru`): an entity moved by a ``FollowTrajectoryAction`` (a
  straight ``Polyline``) and/or a ``SynchronizeAction`` to the ego becomes a ``path`` actor: side, angle and
  impact location (at our ego's width, the file's metres) from its line and the synchronisation's
  ``TargetPosition``; timing from the synchronisation (``TargetPositionMaster``, ``FinalSpeed``), vertex times or
  a ``SpeedAction``; a parked vehicle beside the path becomes its ``obstruction``; an ego traveled distance in
  the stop trigger that has passed every path ends the test. A trajectory within :data:`ALONG_TOL_DEG` of the
  road's direction (Euro NCAP's CPLA, CBLA) is a road user along its lane instead: placed where Init puts it, at
  the one speed of its vertex times or with its SpeedActions as our events (:meth:`_Builder._walks_along`).
* Euro NCAP's own files (Vector's OSC-NCAP-scenarios; ``docs/openscenario-ncap.md``): a road user placed by an Init
  ``FollowTrajectoryAction`` (on its polyline's first vertex), a ``TrajectoryPosition`` target, a final speed with
  a ``TargetDistanceSteadyState`` / ``TargetTimeSteadyState`` (a stand-accelerate-hold profile in closed form);
  a vehicle that starts heading against the road is our ``oncoming`` actor (CCFhos), the road's lanes of the other
  direction then drawn as our leftmost lanes; CCFhol's synchronisation at the target's own speed (its start moved
  to keep it, noted), its ``ClothoidSpline`` swerve (an oncoming ``change_lane``, :meth:`_Builder._oncoming_swerve`)
  and the car Init keeps at a distance from it; a second parked vehicle in line behind an obstruction
  (``obstruction.behind``); the ego's low beams; lit street lamps at night (``night_lit``).
* Bicycles at a junction (Euro NCAP's CBNA, CBFA, CBNAO): at the X-intersection a pedestrian or cyclist moved by a
  ``SynchronizeAction`` or a trajectory is a path actor too, placed in the ego's frame (:meth:`_Builder._free_place`)
  where the straight-road path mapping applies unchanged; ``RoutePosition`` s on a route straight across the
  junction (:meth:`_Builder._route_line`: ``pathS`` along it, ``laneId`` in its direction) place the ego, the road
  user and the cars parked beside it, which become its obstruction ``along: path``; a synchronisation target on the
  road user's own route counts its distance along it; a stop on its traveled distance ends the test once it has
  crossed.
* Crossings placed by trajectories (Euro NCAP's 2026 CCCscp, CMCscp): a vehicle that Init sets on a straight polyline
  across the junction starts at its ``initialDistanceOffset`` (:meth:`_Builder._place_on_crossing_trajectories`);
  ``TrajectoryPosition`` synchronisation targets; cars parked off the ego's approach lane on the crossing car's side
  become its obstruction and ``behind`` chain; a ``DeleteEntityAction`` at the start leaves the entity out.
* Stop trigger: a ``SimulationTimeCondition`` gives ``duration_s``; the end-of-test conditions of Euro NCAP files
  (collision, ego standstill, ego slower than a speed or than the target, ego past the target) end our episodes
  too (contact, standstill) or come after everything scored. Without a time, ``duration_s`` is the time the ego
  would take to reach the nearest actor ahead without braking, plus :data:`DURATION_MARGIN_S` (at least
  :data:`MIN_DURATION_S`), or the last event plus :data:`DURATION_MARGIN_S` when nothing is ahead.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from envs.errors import InputError
from envs.openscenario.distribution import Distribution, read_distribution
from envs.openscenario.expr import Value
from envs.openscenario.ncap import classify, find_test
from envs.openscenario.opendrive import StraightRoad, XIntersection, load_road
from envs.openscenario.params import (
    Catalogs,
    Resolver,
    Scope,
    attr_value,
    coerce_like,
    compare,
    declare,
    fail,
    number_value,
    typed,
)
from envs.openscenario.vru import (
    MAX_ANGLE_DEG,
    MIN_ANGLE_DEG,
    ON_PATH_TOL_M,
    Line,
    Profile,
    polyline,
    stand_accelerate_hold,
    sync_accel_ms2,
    timed_speed_ms,
)
from envs.openscenario.xmlsafe import Node, parse_xml
from envs.road import clothoid_points
from envs.sync import APPROACH_SIDE, half_extent_m, impact_pct_of, travel_time_s
from envs.vehicles import DIMENSIONS

KMH_PER_MS = 3.6
DURATION_MARGIN_S = 5.0
"""Time added after the predicted contact (or the last event) when the stop trigger gives no time [s]: room for
an intervention that slows the ego to meet the target later (episodes end at ego standstill anyway)."""
MIN_DURATION_S = 5.0
"""Shortest duration the importer gives a scenario without a time in its stop trigger [s]."""
MAX_DURATION_S = 600.0
"""Longest episode of our format [s]."""
SWERVE_TOL_M = 0.1
"""How far an oncoming vehicle's clothoid swerve may end from a lane centre to map onto our lane change [m]."""
ALONG_TOL_DEG = 1.0
"""Largest angle [deg] between the road and a road user's trajectory that maps as walking (riding) along it."""
APPROACH_TOL_M = 0.01
"""How far a world or road position may lie off an approach lane's centre line at an intersection [m]."""
EDGE_TOL_M = 0.05
"""How far beyond our ego's edge a road user's path may meet it and map as striking its corner [m] (Euro NCAP's
bodies are up to 1.85 m wide, ours 1.8 m)."""
MAX_OBSTRUCTION_GAP_M = 40.0
"""Farthest a parked vehicle may stand from a crossing path and still map as its obstruction [m] (our
:class:`envs.scenario.ObstructionConfig` ``gap_m``)."""
VRU_BODIES = ("pedestrian", "cyclist")
"""Our road users who cross on a path at an intersection too (a car there keeps its approach)."""
VEHICLE_TYPES = {"car": "car", "van": "car", "truck": "truck", "bus": "truck", "trailer": "truck",
                 "semitrailer": "truck", "motorbike": "motorcycle", "bicycle": "cyclist"}
"""OpenSCENARIO vehicle categories → our actor types (a ``Pedestrian`` entity is our ``pedestrian``)."""
CHILD_HEIGHT_M = 1.4
"""A ``Pedestrian`` whose bounding box is lower than this [m] is our child target (Euro NCAP's EPTc: 1.15 m)."""
_ID_CHARS = re.compile(r"[^A-Za-z0-9_.\-]")


# --------------------------------------------------------------------------------------------- entry points


def is_distribution(root: Node) -> bool:
    """Whether a parsed OpenSCENARIO file is a ``ParameterValueDistribution``."""
    return root.child("ParameterValueDistribution") is not None


def import_suite_data(path: Path, ego: str | None = None) -> dict:
    """The suite data (as a YAML suite file holds it) of an OpenSCENARIO scenario or distribution file."""
    root = _read(path)
    suite_id = _safe_id(path.stem)[:100] or "openscenario"
    dist_node = root.child("ParameterValueDistribution")
    if dist_node is not None:  # is_distribution(root)
        dist = read_distribution(dist_node, path.parent)
        scenario_root = _read(dist.scenario_file)
        if is_distribution(scenario_root):
            raise InputError("the ScenarioFile of a distribution is itself a distribution",
                             file=str(dist.scenario_file))
        entries = [_scenario_entry(scenario_root, dist.scenario_file, ego, values, _set_id(path, dist, values, k))
                   for k, values in enumerate(dist.sets)]
        kind = "test runs drawn (Stochastic)" if dist.stochastic else "parameter sets"
        description = f"Imported from {path.name}: {len(entries)} {kind} of {dist.scenario_file.name}"
    else:
        entries = [_scenario_entry(root, path, ego, {}, suite_id)]
        description = f"Imported from {path.name}"
    return {"suite": suite_id, "description": description, "scenarios": entries}


def _read(path: Path) -> Node:
    root = parse_xml(path, "OpenSCENARIO")
    if root.tag != "OpenSCENARIO":
        raise InputError(f"not an OpenSCENARIO file (root element {root.tag!r})", file=str(path))
    if root.child("Catalog") is not None:
        raise InputError("a catalog file, not a scenario: catalogs are read through a scenario's CatalogLocations",
                         file=str(path))
    return root


def _off_road_rad(off_rad: float) -> float:
    """How far a heading ``off_rad`` off the road's direction turns from it [rad], 0..pi (pi: the other way)."""
    return abs((off_rad + math.pi) % (2 * math.pi) - math.pi)


def _id_text(value: object) -> str:
    """An id attribute (``roadId``) as text: a parameter of a number type resolves to a float, ``0.0`` naming
    road ``0``."""
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)


def _safe_id(text: str) -> str:
    return _ID_CHARS.sub("_", text).strip("._-")


def _set_id(path: Path, dist: Distribution, values: dict[str, str], index: int) -> str:
    """A parameter set's scenario id: ``NAMEVALUE`` of every varying parameter, or the file's stem. A stochastic
    test run's id starts ``runK`` (two runs may draw the same values) and shows its numbers to 4 significant
    digits (the scenario holds them to :data:`envs.openscenario.distribution.DRAW_DECIMALS` decimals)."""
    if dist.stochastic:
        width = len(str(len(dist.sets) - 1))
        parts = [f"run{index:0{width}d}", *(f"{name}{_short(values[name])}" for name in values)]
        return _safe_id("-".join(parts))[:200]
    parts = [f"{name}{values[name]}" for name in dist.varying if name in values]
    return _safe_id("-".join(parts))[:200] or _safe_id(path.stem)[:200]


def _short(text: str) -> str:
    """A drawn value for an id: a number to 4 significant digits, anything else as written."""
    try:
        return f"{float(text):.4g}"
    except ValueError:
        return text


# ----------------------------------------------------------------------------------------------- model


@dataclass(frozen=True)
class Body:
    """An entity as the importer needs it: our type and the file's bounding box.

    :param center_x_m: x of the bounding box centre relative to the entity's reference point [m]
    """

    name: str
    type: str
    length_m: float
    width_m: float
    center_x_m: float
    center_y_m: float
    size: str | None = None


@dataclass
class Place:
    """Where an entity starts: road lane id, reference point s and t [m], speed [m/s], road id."""

    lane_id: int
    s_m: float
    t_m: float
    speed_ms: float = 0.0
    road_id: str = ""


@dataclass(frozen=True)
class PathGeom:
    """Where a road user's straight path meets the ego's (file frame; at an intersection the ego's frame): the
    conflict point of its centre (s, t) [m], its side, its half-extent along the road [m], when the ego's front
    reaches it [s], the path's unit direction (ds, dt) and what parked cars that hide it stand parallel to
    (``road`` or ``path``: :class:`envs.scenario.ObstructionConfig` ``along``)."""

    conflict_s_m: float
    conflict_t_m: float
    side: str
    half_along_m: float
    ego_s: float
    ds: float = 1.0
    dt: float = 0.0
    parked_along: str = "road"


@dataclass(frozen=True)
class Cond:
    """A condition (or trigger) reduced to what our format can express.

    ``kind``: ``static`` (``value``: bool, decided by parameters), ``time`` (``value``: the simulation time [s] it
    fires at), ``run`` (``value``: a tuple naming a condition on the run: ``("gap", a, b, m)``,
    ``("ttc", a, b, s)``, ``("ego_speed_below", m/s)``) or ``end`` (an end-of-test condition: stop triggers only).
    """

    kind: str
    value: Any = None


NEVER, ALWAYS = Cond("static", False), Cond("static", True)


@dataclass
class Element:
    """A storyboard element (story, act, maneuverGroup, maneuver, event, action) and its parent."""

    type: str
    node: Node
    path: str
    parent: Element | None = None
    actors: tuple[str, ...] = ()
    children: list[Element] = field(default_factory=list)

    @property
    def owner(self) -> Element:
        """The parent of an element below a story (``_Builder._index_storyboard`` gives each one its parent)."""
        assert self.parent is not None  # only stories and the storyboard stand-in have none
        return self.parent


# ------------------------------------------------------------------------------------------------ scenario


def _scenario_entry(root: Node, path: Path, ego: str | None, overrides: dict[str, str], sid: str) -> dict:
    """One scenario entry of the suite data."""
    fname = str(path)
    top = declare(root.child("ParameterDeclarations"), Scope(), "OpenSCENARIO/ParameterDeclarations", overrides,
                  "the distribution's value")
    catalogs = Catalogs.from_locations(root.child("CatalogLocations"), top, path.parent,
                                       "OpenSCENARIO/CatalogLocations")
    resolver = Resolver(catalogs, top)
    body = [c for c in root.children if c.tag not in ("ParameterDeclarations", "CatalogLocations", "FileHeader")]
    resolved = [resolver.tree(c, top, f"OpenSCENARIO/{c.label}") for c in body]
    doc = {c.tag: c for c in resolved}
    for tag in ("RoadNetwork", "Entities", "Storyboard"):
        if tag not in doc:
            raise InputError(f"an OpenSCENARIO scenario needs {tag}", file=fname, field="OpenSCENARIO")
    road = _road(doc["RoadNetwork"], path)
    header = root.child("FileHeader")
    builder = _Builder(fname, road, top, doc["Entities"], doc["Storyboard"], ego,
                       root.child("VariableDeclarations"))
    entry = builder.build()
    params = {name: _plain(top.values[name]) for name in overrides}
    header_text = str(header.attrs.get("description", "")) if header is not None else ""
    test = find_test([str(v) for v in top.values.values() if isinstance(v, str)] + [path.stem, header_text])
    ncap = classify(test, "2026" in header_text or "2026" in path.name)
    entry = {"id": sid, "family": ncap[1] if ncap else "custom", **entry}
    entry["description"] = _describe(ncap[0] if ncap else None, entry, path, builder.notes)
    entry["params"] = params
    entry["expect"] = {"baseline": "collision", **({"ncap": {"kpi": ncap[2]}} if ncap else {})}
    return entry


def _road(network: Node, path: Path) -> StraightRoad | XIntersection:
    logic = network.child("LogicFile")
    p = "OpenSCENARIO/RoadNetwork/LogicFile"
    if logic is None or not logic.attrs.get("filepath"):
        raise fail(network, p, "needs a LogicFile naming the OpenDRIVE road (our roads are built from it)")
    file = Path(str(logic.attrs["filepath"]))
    return load_road(file if file.is_absolute() else path.parent / file)


def _describe(label: str | None, entry: dict, path: Path, notes: list[str]) -> str:
    """A short description: the Euro NCAP test and its values, the source file, any mapping notes."""
    parts = []
    if label:
        ego = entry["ego"]["speed_kmh"]
        bits = [f"ego {ego:g} km/h"]
        for a in entry["actors"][:1]:
            sets_off = [ev["do"]["cross"]["speed_kmh"] for ev in a.get("events", []) if "cross" in ev["do"]]
            speed = f"0 to {sets_off[0]:g}" if sets_off and not a["speed_kmh"] else f"{a['speed_kmh']:g}"
            bits.append(f"{a['id']} {speed} km/h")
            if a.get("gap_m") is not None:
                bits.append(f"gap {a['gap_m']:g} m")
            for ev in a.get("events", []):
                if "brake" in ev["do"]:
                    bits.append(f"{ev['do']['brake']['decel_ms2']:g} m/s2")
            if a.get("lateral_m"):
                bits.append(f"lateral {a['lateral_m']:+g} m")
        parts.append(f"Euro NCAP {label}: {', '.join(bits)}.")
    parts.append(f"Imported from {path.name}.")
    parts.extend(notes)
    return " ".join(parts)


def _plain(v: Value) -> Value:
    if isinstance(v, float) and v.is_integer() and abs(v) < 1e15:
        return int(v)
    return v


def _r(x: float, nd: int = 6) -> float:
    """A number rounded for the scenario (6 decimals: µm, µs), without negative zero."""
    return round(x, nd) + 0.0


class _Builder:
    """Maps one resolved scenario onto a scenario entry (see the module docs)."""

    def __init__(self, fname: str, road: StraightRoad | XIntersection, scope: Scope, entities: Node, storyboard: Node,
                 ego: str | None, variables: Node | None) -> None:
        self.fname, self.road, self.scope = fname, road, scope
        self.storyboard = storyboard
        self.notes: list[str] = []
        self.bodies = self._bodies(entities)
        self.ego = self._ego_name(entities, ego)
        self.ids = self._actor_ids()
        self.variables = self._variables(variables)
        self.elements: dict[tuple[str, str], Element] = {}
        self.events: list[Element] = []
        self._starts: dict[int, Cond] = {}
        self._ends: dict[int, float] = {}
        self._busy: set[int] = set()
        self.places: dict[str, Place] = {}
        self.turns: dict[str, str] = {}
        self.syncs: dict[str, tuple[Node, str]] = {}
        self.crossing = isinstance(road, XIntersection)
        self.conditions: dict[str, str] = {}
        self._index_storyboard()
        self.setters = self._setters()
        self.path_actors = self._path_actor_names()
        self.vru: dict[str, dict[str, Any]] = {name: {"speeds": [], "lon": []} for name in self.path_actors}
        self.along: set[str] = set()
        self.free = set(self.bodies) - {self.ego} if self.path_actors else set()
        self.sync_starts: dict[str, float] = {}
        """At an intersection, when each synchronisation of :attr:`syncs` starts [s]."""
        self.ego_shape: dict[str, Any] | None = None
        """At an intersection, the ego's ``turn_shape`` when Init sets it on a turning spline (:meth:`_ego_turn`)."""
        self.ego_path_s0 = 0.0
        self.frame: tuple[float, float, float] | None = None
        """Beside an ego on a turning spline: the pose (x [m], y [m], heading [rad]) of its reference point where a
        road user crossing its way is synchronised to it (:meth:`_ego_frame`), and how far along the spline from its
        start that is [m] (:attr:`frame_path_m`)."""
        self.frame_path_m = 0.0
        """Where on that spline the ego starts [m] (its ``initialDistanceOffset``)."""
        self.deleted: set[str] = set()
        """Entities a ``DeleteEntityAction`` removes at the start (:meth:`_deletes`): not in our scenario."""
        self.parked = self._parked_names()
        """Cars and trucks that never move (no Init speed or route, no story action): at an intersection they may
        stand off the approach lanes (obstructions)."""
        self.oncoming: set[str] = set()
        self.headings: dict[str, float] = {}
        """At an intersection, per entity placed in the ego's frame (:meth:`_free_place`): its heading in the file's
        world frame [rad]."""
        self.routes: dict[str, float] = {}
        """At an intersection, per road user crossing on a path along an assigned route: the route's heading [rad]."""
        self.followers: dict[str, list[str]] = {}
        """Per vehicle, the actors that Init keeps at a distance from it (they move with it)."""
        self.lane_shift = 0
        """Our lanes left of the file's right-hand driving lanes: its lanes of the other direction, drawn when an
        actor comes that way (set by :meth:`_entry`)."""

    @property
    def straight(self) -> StraightRoad:
        """The road on the paths of a straight road (``not self.crossing``)."""
        assert isinstance(self.road, StraightRoad)  # the callers run only when self.crossing is false
        return self.road

    @property
    def crossroad(self) -> XIntersection:
        """The road on the paths of an intersection (``self.crossing``)."""
        assert isinstance(self.road, XIntersection)  # the callers run only when self.crossing is true
        return self.road

    # ---------------------------------------------------------------------------------------- entities

    def _bodies(self, entities: Node) -> dict[str, Body]:
        bodies: dict[str, Body] = {}
        for obj in entities.children:
            p = f"OpenSCENARIO/Entities/{obj.label}"
            if obj.tag == "EntitySelection":
                raise fail(obj, p, "entity selections are not supported")
            name = str(obj.attrs.get("name", ""))
            if not name or not obj.children:
                raise fail(obj, p, "a ScenarioObject needs a name and an object")
            bodies[name] = self._body(name, obj.children[0], f"{p}/{obj.children[0].tag}")
        if not bodies:
            raise fail(entities, "OpenSCENARIO/Entities", "no entities")
        return bodies

    def _body(self, name: str, obj: Node, p: str) -> Body:
        if obj.tag == "Vehicle":
            category = str(obj.attrs.get("vehicleCategory", "car"))
            if category not in VEHICLE_TYPES:
                raise fail(obj, p, f"vehicleCategory {category!r} does not map (car, van, truck, bus, trailer, "
                                   "semitrailer, motorbike, bicycle)")
            kind = VEHICLE_TYPES[category]
        elif obj.tag == "MiscObject":
            kind = "obstacle"
        elif obj.tag == "Pedestrian":
            kind = "pedestrian"
        else:
            raise fail(obj, p, f"{obj.tag} entities are not supported (Vehicle, Pedestrian, MiscObject)")
        box = obj.child("BoundingBox")
        dims = box.child("Dimensions") if box is not None else None
        if box is None or dims is None:
            raise fail(obj, f"{p}/BoundingBox", "needs a BoundingBox with Dimensions")
        center = box.child("Center")
        num = self._num
        size = None
        if kind == "pedestrian" and dims.attrs.get("height") is not None:
            size = "child" if num(dims, "height", p) < CHILD_HEIGHT_M else "adult"
        return Body(name, kind, num(dims, "length", p), num(dims, "width", p),
                    num(center, "x", p) if center is not None else 0.0,
                    num(center, "y", p) if center is not None else 0.0, size)

    def _ego_name(self, entities: Node, ego: str | None) -> str:
        names = list(self.bodies)
        wanted = [n for n in names if n == ego] if ego else [n for n in names if n.lower() == "ego"]
        if len(wanted) != 1:
            how = f"named {ego!r} (--ego)" if ego else "named Ego (any case); pass --ego NAME"
            raise fail(entities, "OpenSCENARIO/Entities", f"no single entity {how} (entities: {', '.join(names)})")
        if self.bodies[wanted[0]].type not in ("car", "truck"):
            raise fail(entities, "OpenSCENARIO/Entities", f"the ego {wanted[0]!r} must be a car or a truck")
        return wanted[0]

    def _actor_ids(self) -> dict[str, str]:
        ids: dict[str, str] = {self.ego: "ego"}
        for name in self.bodies:
            if name == self.ego:
                continue
            aid = _safe_id(name)[:64] or "actor"
            if aid.lower() == "ego" or aid in ids.values():
                aid = f"{aid}_{len(ids)}"
            ids[name] = aid
        return ids

    def _variables(self, decls: Node | None) -> dict[str, Value]:
        out: dict[str, Value] = {}
        for d in decls.all("VariableDeclaration") if decls is not None else []:
            p = f"OpenSCENARIO/VariableDeclarations/VariableDeclaration[{d.attrs.get('name', '')}]"
            out[d.attrs.get("name", "")] = typed(attr_value(d.attrs.get("value", ""), self.scope, d, p),
                                                 d.attrs.get("variableType", "double"), d, p)
        return out

    # ------------------------------------------------------------------------------------------ values

    def _num(self, node: Node, attr: str, p: str, default: float | None = None) -> float:
        """A numeric attribute (already resolved) as a finite float."""
        if attr not in node.attrs:
            if default is not None:
                return default
            raise fail(node, p, f"needs {attr}")
        return number_value(node.attrs[attr], node, p, attr)

    def _flag(self, node: Node, attr: str, default: bool) -> bool:
        v = node.attrs.get(attr, default)
        return v if isinstance(v, bool) else str(v).strip().lower() in ("true", "1")

    def _actor(self, name: str, node: Node, p: str) -> str:
        """Our id of an entity named by ``entityRef``."""
        if name not in self.bodies:
            raise fail(node, p, f"unknown entity {name!r} (entities: {', '.join(self.bodies)})")
        return name

    # ---------------------------------------------------------------------------------------- build

    def build(self) -> dict:
        init = self.storyboard.child("Init")
        self._init(init)
        actor_events = self._story_events()
        duration = self._duration(actor_events)
        return self._entry(actor_events, duration)

    def _entry(self, actor_events: dict[str, list[dict]], duration: float) -> dict:
        road = self.road
        if isinstance(road, XIntersection):  # self.crossing
            return self._crossing_entry(road, actor_events, duration)
        # an actor coming the other way: the road's lanes of the other direction are drawn too (our leftmost lanes)
        self.lane_shift = len(road.left_lanes) if self.oncoming else 0
        roadcfg = {"kind": "highway", "lanes": len(road.right_lanes) + self.lane_shift,
                   "lane_width_m": _r(road.our_lane_width_m), "length_m": _r(road.length_m)}
        if road.speed_limit_kmh is not None:
            roadcfg["speed_limit_kmh"] = _r(road.speed_limit_kmh)
        if road.lane_width_m > road.our_lane_width_m:
            self.notes.append(f"The file's {road.lane_width_m:g} m lanes are our widest, {road.our_lane_width_m:g} m.")
        if road.street_lamps and self.conditions.get("lighting") == "night_unlit":
            self.conditions["lighting"] = "night_lit"
            self.notes.append(f"Night on a road with {road.street_lamps} lit street lamps: our night_lit road, whose "
                              "street lights stand where ours do.")
        eb, ep = self.bodies[self.ego], self.places[self.ego]
        ego_lane = road.our_lane(ep.lane_id) + self.lane_shift
        for events in actor_events.values():
            for e in events:
                if "change_lane" in e["do"]:
                    e["do"]["change_lane"]["to_lane"] += self.lane_shift
        if abs(ep.t_m - road.lane_center_t(ep.lane_id)) > 1e-6:
            raise InputError("the ego must start on its lane centre (a lateral offset of the ego does not map)",
                             file=self.fname, field="Storyboard/Init")
        ego_x = ep.s_m + eb.center_x_m
        entry: dict[str, Any] = {
            "duration_s": duration,
            "road": roadcfg,
            "conditions": dict(self.conditions),
            "ego": {"lane": ego_lane, "speed_kmh": _r(ep.speed_ms * KMH_PER_MS), "x_m": _r(ego_x), "driver": "cruise",
                    "type": eb.type},
            "actors": [],
        }
        paths = {name: self._path_entry(name, body, eb, actor_events.get(name, []))
                 for name, body in self._placed_actors() if name in self.path_actors and name not in self.along}
        hidden = self._obstructions(paths)
        for name, body in self._placed_actors():
            if name in paths:
                entry["actors"].append(paths[name][0])
            elif name not in hidden:
                if self.places[name].lane_id == 0:
                    raise InputError(f"entity {name!r} stands off the driving lanes and hides no crossing road user "
                                     "(a parked car or truck maps there as an obstruction: on the path's side, its "
                                     "front 0..40 m short of the path, its side 0.2..10 m beside the ego's)",
                                     file=self.fname, field="Storyboard/Init")
                entry["actors"].append(self._actor_entry(name, body, eb, ego_x, actor_events.get(name, [])))
        return entry

    def _placed_actors(self) -> Iterator[tuple[str, Body]]:
        """(name, body) of every entity but the ego and those deleted at the start; one that Init never places is an
        error."""
        for name, body in self.bodies.items():
            if name == self.ego or name in self.deleted:
                continue
            if name not in self.places:
                raise InputError(f"entity {name!r} is never placed (it needs a TeleportAction in Init)",
                                 file=self.fname, field="Storyboard/Init")
            yield name, body

    def _crossing_entry(self, road: XIntersection, actor_events: dict[str, list[dict]], duration: float) -> dict:
        """The entry on our intersection road (``road``): approaches, turns and distances to the centre."""
        roadcfg: dict[str, Any] = {"kind": "intersection", "lane_width_m": _r(road.lane_width_m),
                                   "length_m": _r(road.approach_length_m)}
        if road.speed_limit_kmh is not None:
            roadcfg["speed_limit_kmh"] = _r(road.speed_limit_kmh)
        ep = self.places[self.ego]
        entry: dict[str, Any] = {
            "duration_s": duration, "road": roadcfg, "conditions": dict(self.conditions),
            "ego": {"speed_kmh": _r(ep.speed_ms * KMH_PER_MS), "distance_m": self._to_centre(self.ego),
                    "turn": self.turns.get(self.ego, "straight"), "driver": "cruise",
                    "type": self.bodies[self.ego].type, **({"turn_shape": self.ego_shape} if self.ego_shape else {})},
            "actors": [],
        }
        eb = self.bodies[self.ego]
        crossers = {name: self._path_entry(name, body, eb, actor_events.get(name, []))
                    for name, body in self._placed_actors() if name in self.path_actors}
        entries: dict[str, dict] = {name: e for name, (e, _geom) in crossers.items()}
        for name, body in self._placed_actors():
            if name in crossers or name in self.free:
                continue
            place = self.places[name]
            side = road.relation(ep.road_id, place.road_id)
            if side == "same":
                raise InputError(f"{name!r} starts on the ego's own approach; our intersection actors come from the "
                                 "left, the right or ahead", file=self.fname, field="Storyboard/Init")
            a: dict[str, Any] = {"id": self.ids[name], "type": body.type, "approach": side,
                                 "turn": self.turns.get(name, "straight"), "distance_m": self._to_centre(name),
                                 "speed_kmh": _r(place.speed_ms * KMH_PER_MS)}
            if name in self.syncs and self.ego_shape is not None:
                self._turn_sync(name, actor_events.get(name, []), a)
            elif name in self.syncs:
                self._approach_sync(name, side, actor_events.get(name, []), a)
            if body.type != "obstacle":
                a["events"] = actor_events.get(name, [])
            entries[name] = a
            if side in APPROACH_SIDE and a["turn"] == "straight":
                crossers[name] = (a, self._approach_geom(name, side))
        hidden = self._obstructions(crossers)
        for name, _body in self._placed_actors():
            if name in entries:
                entry["actors"].append(entries[name])
            elif name not in hidden:
                raise InputError(f"{name!r} stands off the approach lanes and hides no road user crossing the "
                                 "ego's way (a parked car or truck maps there as its obstruction: beside a road "
                                 "user's path, parallel to it, where it comes from, on the ego's side; or along the "
                                 "ego's approach on the side a car crosses from, its front 0..40 m short of the "
                                 "car's path, its side 0.2..10 m beyond the ego's)", file=self.fname,
                                 field="Storyboard/Init")
        return entry

    def _approach_geom(self, name: str, side: str) -> PathGeom:
        """Where a car crossing straight from the left or the right meets the ego's way, in the ego's frame
        (:meth:`_ego_line`): its lane's line across, its half-extent along the ego's way (its half width)."""
        body, ep = self.bodies[name], self._ego_line()
        s_line = self._ego_frame(self._place_xy(name))[0] + (body.center_y_m if side == "left" else -body.center_y_m)
        dt = -1.0 if side == "left" else 1.0  # from the left it drives to the ego's right (t falls)
        return PathGeom(s_line, ep.t_m + self.bodies[self.ego].center_y_m, APPROACH_SIDE[side], body.width_m / 2,
                        0.0, 0.0, dt, "road")

    def _final_speed(self, sync: Node, p: str) -> tuple[Node, float]:
        """The ``FinalSpeed/AbsoluteSpeed`` of a car's SynchronizeAction at an intersection and its value [m/s] (> 0)."""
        final = sync.child("FinalSpeed")
        absolute = final.child("AbsoluteSpeed") if final is not None else None
        if absolute is None:
            raise fail(sync, p, "needs FinalSpeed/AbsoluteSpeed, the speed it crosses at "
                                "(RelativeSpeedToMaster does not map)")
        v = self._num(absolute, "value", f"{p}/FinalSpeed/AbsoluteSpeed")
        if v <= 0:
            raise fail(absolute, f"{p}/FinalSpeed/AbsoluteSpeed", f"needs a final speed > 0 (got {v:g} m/s)")
        return absolute, v

    def _turn_sync(self, name: str, events: list[dict], entry: dict[str, Any]) -> None:
        """The SynchronizeAction of a car driving straight through the junction while the ego turns on its spline
        (Euro NCAP's CCFtap, CMFtap: the oncoming target): its reference point reaches ``TargetPosition`` when the
        ego's reaches ``TargetPositionMaster`` along the spline (the ego cruising). Standing at the start with a
        steady-state final speed (the files' way): it stays where the file puts it and sets off with our ``cross``
        event, the stand-accelerate-hold profile in closed form; otherwise our ``distance_m`` puts it where, holding
        its final speed from the start, it meets the ego so (noted)."""
        sync, p = self.syncs[name]
        if entry["turn"] != "straight" or any(k in e["do"] for e in events for k in ("brake", "cross", "accelerate")):
            raise fail(sync, p, f"{name!r} must drive straight through at its final speed beside an ego on a turning "
                                "spline (a turn or a speed change of its own does not map)")
        absolute, v = self._final_speed(sync, p)
        body, place = self.bodies[name], self.places[name]
        along, right = self._arm_frame(place.road_id, self._junction_xy(sync.child("TargetPosition"), f"{p}/TargetPosition"))
        if abs(right - self.crossroad.lane_width_m / 2.0) > ON_PATH_TOL_M:
            raise fail(sync, f"{p}/TargetPosition", f"lies {abs(right - self.crossroad.lane_width_m / 2.0):.3g} m off "
                                                    f"the lane of {name!r} straight through the junction")
        if self.places[self.ego].speed_ms <= 0:
            raise fail(sync, p, "a synchronisation to the ego needs a moving ego (it is timed by the ego's speed)")
        arrive_s = self._master_path_m(sync, p) / self.places[self.ego].speed_ms
        steady = self._steady_m(absolute, v, f"{p}/FinalSpeed/AbsoluteSpeed")
        u = -self._arm_frame(place.road_id, self._place_xy(name))[0] + along  # from its start to its target [m]
        if place.speed_ms <= 1e-9 and steady is not None and 0.0 <= steady < u:
            profile = stand_accelerate_hold(u, v, steady, arrive_s, self._sync_start_s(name))
            self._profile_note(name, profile, steady)
            entry["speed_kmh"] = 0.0
            events.append({"when": {"time_s": _r(profile.delay_s)},
                           "do": {"cross": {"speed_kmh": _r(v * KMH_PER_MS), "accel_ms2": _r(profile.accel_ms2)}}})
            return
        entry["distance_m"] = _r(-along - body.center_x_m - body.length_m / 2 + v * arrive_s)
        entry["speed_kmh"] = _r(v * KMH_PER_MS)
        self.notes.append(f"{self.ids[name]} holds its synchronisation's final speed, {v * KMH_PER_MS:.4g} km/h, from the "
                          "start, placed where it meets the turning ego as the file's SynchronizeAction makes it (the "
                          f"file starts it {self._to_centre(name):g} m from the centre at {place.speed_ms * KMH_PER_MS:.4g} "
                          "km/h and leaves the speed profile to the simulator).")

    def _profile_note(self, name: str, profile: Profile, steady_m: float) -> None:
        """Say so in the description when a synchronised entity cannot keep the file's steady state
        (:func:`envs.openscenario.vru.stand_accelerate_hold`): it reaches its final speed sooner, or arrives late."""
        if profile.late_s > 0.0:
            note = (f"{self.ids[name]} cannot reach its synchronisation target in time, even setting off at once "
                    f"harder than the file's steady state asks: it keeps that profile and arrives {profile.late_s:.3g} "
                    "s late.")
        elif profile.steady_m > steady_m + 1e-6:
            note = (f"{self.ids[name]} cannot keep the file's steady state ({steady_m:.4g} m) and arrive in time: it "
                    f"sets off at {profile.delay_s:g} s, harder, holding its final speed over the last "
                    f"{profile.steady_m:.4g} m, and meets the ego as the synchronisation says.")
        else:
            return
        if note not in self.notes:
            self.notes.append(note)

    def _sync_start_s(self, name: str) -> float:
        """When the synchronisation of an intersection car starts [s] (:meth:`_crossing_sync`)."""
        return self.sync_starts.get(name, 0.0)

    def _to_centre(self, name: str) -> float:
        """Front bumper to intersection centre along the approach [m] (the file's bounding box)."""
        body, place = self.bodies[name], self.places[name]
        return _r(self.crossroad.arm(place.road_id).to_centre_m(place.s_m) - body.center_x_m - body.length_m / 2)

    def _actor_entry(self, name: str, body: Body, eb: Body, ego_x: float, events: list[dict]) -> dict:
        place, road = self.places[name], self.straight
        facing = -1.0 if name in self.oncoming else 1.0  # an oncoming body's box lies behind its reference point
        centre_s = place.s_m + facing * body.center_x_m
        centre_t = place.t_m + facing * body.center_y_m
        if place.lane_id in road.left_lanes:
            if name not in self.oncoming:
                raise InputError(f"{name!r} starts on a lane of the other direction heading along the road (a "
                                 "vehicle there must come toward the ego)", file=self.fname, field="Storyboard/Init")
            lane, lateral = 0, 0.0
        else:
            lane = road.our_lane(place.lane_id) + self.lane_shift
            lateral = -(centre_t - road.lane_center_t(place.lane_id))
        if self.lane_shift and (place.lane_id in road.left_lanes or abs(lateral) > road.lane_width_m / 2):
            k, centre = self._nearest_lane(centre_t)  # on (or offset into) a lane of the other direction
            if k < 0 and abs(centre_t - centre) <= road.lane_width_m / 2:
                lane, lateral = k + self.lane_shift, -(centre_t - centre)
        d = centre_s - ego_x
        half = (eb.length_m + body.length_m) / 2
        a: dict[str, Any] = {"id": self.ids[name], "type": body.type, **({"size": body.size} if body.size else {}),
                             "lane": lane, **({"oncoming": True} if name in self.oncoming else {})}
        if lane == road.our_lane(self.places[self.ego].lane_id) + self.lane_shift or abs(d) >= half:
            a["gap_m"] = _r(d - half if d >= 0 else d + half)
        else:
            a["offset_m"] = _r(d)
        a["lateral_m"] = _r(lateral)
        a["speed_kmh"] = _r(place.speed_ms * KMH_PER_MS)
        if body.type == "obstacle":
            if place.speed_ms or events:
                raise InputError(f"{name!r} is a MiscObject: it must stand still (our obstacles are static)",
                                 file=self.fname, field="Storyboard")
        else:
            a["events"] = events
        return a

    # ------------------------------------------------------------------------------------------ init

    def _init(self, init: Node | None) -> None:
        actions = init.child("Actions") if init is not None else None
        if actions is None:
            raise InputError("needs Init actions placing the entities", file=self.fname, field="Storyboard/Init")
        pending: list[tuple[str, Node, str]] = []
        for node in actions.children:
            p = f"Storyboard/Init/Actions/{node.label}"
            if node.tag == "GlobalAction":
                self._init_global(node, p)
            elif node.tag == "Private":
                name = self._actor(str(node.attrs.get("entityRef", "")), node, p)
                for k, pa in enumerate(node.all("PrivateAction")):
                    pending.append((name, pa, f"{p}/PrivateAction[{k}]"))
            else:
                raise fail(node, p, f"{node.tag} in Init is not supported")
        teleports = [t for t in pending if t[1].child("TeleportAction") is not None]
        others = [t for t in pending if t[1].child("TeleportAction") is None]
        self._place_on_crossing_trajectories({name for name, _pa, _p in teleports})
        todo = list(teleports)
        for _ in range(len(todo) + 1):  # relative positions may name an entity placed later in the file
            left = []
            for name, pa, p in todo:
                teleport = pa.child("TeleportAction")
                assert teleport is not None  # todo holds only the teleports
                pos = self._position(teleport, name, f"{p}/TeleportAction")
                if pos is None:
                    left.append((name, pa, p))
                else:
                    self.places[name] = pos
            todo = left
        for name, pa, p in others:
            routing = pa.child("RoutingAction")
            if name == self.ego and name not in self.places and routing is not None \
                    and routing.child("FollowTrajectoryAction") is not None:
                raise fail(pa, p, "an ego that Init sets on a trajectory does not map (Euro NCAP's turning tests: "
                                  "CCFtap, CPTA, CMFtap): our ego keeps its lane and turns along our "
                                  "intersection's own arcs (an AssignRouteAction gives the turn)")
        if todo:
            name, pa, p = todo[0]
            raise fail(pa, p, "its position refers to an entity that is never placed")
        self._place_on_init_trajectories()
        for name, pa, p in others:
            if name not in self.places:
                raise fail(pa, p, f"{name!r} needs a TeleportAction in Init before anything else")
            self._init_private(name, pa, p)
        if self.ego not in self.places:
            raise fail(actions, "Storyboard/Init/Actions", f"the ego {self.ego!r} needs a TeleportAction in Init")

    def _place_on_crossing_trajectories(self, teleported: set[str]) -> None:
        """At an intersection, place a vehicle that Init sets on a trajectory without teleporting it (Euro NCAP's
        2026 CCCscp: the ego and the target on straight polylines across the junction): where its
        ``initialDistanceOffset`` puts it along the polyline, on an approach lane heading in (the trajectory itself
        is checked to run straight on along that lane: :meth:`_crossing_trajectory`). Nothing on a straight road."""
        for name, pa, p in self._init_private_actions() if self.crossing else []:
            routing = pa.child("RoutingAction")
            fta = routing.child("FollowTrajectoryAction") if routing is not None else None
            if fta is None or name in teleported or name in self.free or name in self.places:
                continue
            fp = f"{p}/RoutingAction/FollowTrajectoryAction"
            if name == self.ego and _spline(fta) is not None:
                self.places[name] = self._ego_turn(fta, fp)
                continue
            try:
                line = self._polyline(fta, fp, offset_ok=True)
            except InputError:
                if name != self.ego:
                    raise
                raise fail(pa, p, "an ego that Init sets on a turning trajectory does not map (Euro NCAP's turning "
                                  "tests: CCFtap, CPTA, CMFtap): our ego keeps its lane and turns along our "
                                  "intersection's own arcs (an AssignRouteAction gives the turn)") from None
            points = [self._junction_xy(v.child("Position"), f"{fp}/Trajectory/Shape/Polyline/Vertex[{k}]/Position")
                      for k, v in enumerate(line.all("Vertex"))]
            offset = self._num(fta, "initialDistanceOffset", fp, 0.0)
            xy = _along_polyline(points, offset)
            if xy is None:
                raise fail(fta, fp, f"initialDistanceOffset {offset:g} m lies off its trajectory (0.."
                                    f"{sum(math.dist(a, b) for a, b in zip(points, points[1:])):.4g} m)")
            self.places[name] = self._approach_at(xy, fta, fp)

    def _place_on_init_trajectories(self) -> None:
        """Place a road user that Init moves along a trajectory without teleporting it on the trajectory's first
        vertex (Euro NCAP's VRU files)."""
        for name, (fta, p) in self._init_trajectories().items():
            if name in self.places or name not in self.path_actors:
                continue
            vertex = next(iter(self._polyline(fta, p).all("Vertex")), None)
            place = self._position(vertex, name, f"{p}/Trajectory/Shape/Polyline/Vertex[0]") if vertex else None
            if place is not None:
                self.places[name] = place

    def _init_global(self, node: Node, p: str) -> None:
        env = node.child("EnvironmentAction")
        if env is None:
            inner = node.children[0].tag if node.children else "nothing"
            raise fail(node, p, f"GlobalAction {inner} is not supported in Init")
        environment = env.child("Environment")
        if environment is None:
            raise fail(env, f"{p}/EnvironmentAction", "needs an Environment (or a CatalogReference to one)")
        self.conditions = self._environment(environment, f"{p}/EnvironmentAction/Environment")

    def _init_private(self, name: str, pa: Node, p: str) -> None:
        if not pa.children:
            raise fail(pa, p, "an empty PrivateAction")
        act = pa.children[0]
        sa = act.child("SpeedAction") if act.tag == "LongitudinalAction" else None
        if sa is not None:
            dyn = sa.child("SpeedActionDynamics")
            if dyn is not None and dyn.attrs.get("dynamicsShape") != "step":
                raise fail(sa, f"{p}/LongitudinalAction/SpeedAction",
                           "an Init SpeedAction must be a step (our actors start at their speed)")
            self.places[name].speed_ms = self._speed_target(sa, name, f"{p}/LongitudinalAction/SpeedAction",
                                                            self.places[name].speed_ms)
            return
        if act.tag in ("ControllerAction", "ActivateControllerAction") and name == self.ego:
            return  # the ego is driven by the testbed's driver and the policy under test
        lda = act.child("LongitudinalDistanceAction") if act.tag == "LongitudinalAction" else None
        if lda is not None and name != self.ego and self._flag(lda, "continuous", False):
            self._keeps_distance(lda, name, f"{p}/LongitudinalAction/LongitudinalDistanceAction")
            return
        if act.tag == "RoutingAction" and act.child("FollowTrajectoryAction") is not None and name in self.path_actors:
            rec = self.vru[name]
            if "traj" in rec:
                raise fail(act, p, f"a second FollowTrajectoryAction of {name!r} does not map (one straight path)")
            rec["traj"] = (act.child("FollowTrajectoryAction"), f"{p}/RoutingAction/FollowTrajectoryAction", 0.0)
            return
        if act.tag == "RoutingAction" and name in self.free and self.crossing:
            self._free_route(name, act, f"{p}/RoutingAction")
            return
        if act.tag == "RoutingAction" and self.crossing and (fta := act.child("FollowTrajectoryAction")) is not None:
            if name != self.ego or self.ego_shape is None:  # (the ego's turning spline is its turn_shape)
                self._crossing_trajectory(fta, name, f"{p}/RoutingAction/FollowTrajectoryAction", offset_ok=True)
            return
        if act.tag == "RoutingAction":
            self._route(name, act, f"{p}/RoutingAction")
            return
        raise fail(act, f"{p}/{act.tag}", f"{act.tag} in Init is not supported"
                   + (" (only TeleportAction and a step SpeedAction)" if name != self.ego else ""))

    def _keeps_distance(self, lda: Node, name: str, p: str) -> None:
        """An Init ``LongitudinalDistanceAction`` held throughout (continuous) to a vehicle that keeps one speed
        (CCFhol's second oncoming car): it is placed at that distance and drives at that speed, which keeps it."""
        ref = self._actor(str(lda.attrs.get("entityRef", "")), lda, p)
        if ref == self.ego or any(self._changes_speed(ev, ref) for ev in self.events if ref in ev.actors):
            raise fail(lda, p, "a distance kept throughout maps only to an actor that keeps one speed (ours do not "
                               "follow at a distance)")
        self.followers.setdefault(ref, []).append(name)
        self.places[name].speed_ms = self.places[ref].speed_ms
        self._distance(lda, name, 0.0, p, held=True)

    def _speed_target(self, sa: Node, name: str, p: str, current: float) -> float:
        target = sa.child("SpeedActionTarget")
        t = target.children[0] if target is not None and target.children else None
        if t is None:
            raise fail(sa, p, "needs a SpeedActionTarget")
        if t.tag == "AbsoluteTargetSpeed":
            v = self._num(t, "value", f"{p}/AbsoluteTargetSpeed")
        elif t.tag == "RelativeTargetSpeed":
            if self._flag(t, "continuous", False):
                raise fail(t, f"{p}/RelativeTargetSpeed", "a continuous relative speed does not map")
            ref = self._actor(str(t.attrs.get("entityRef", "")), t, f"{p}/RelativeTargetSpeed")
            base = self.places[ref].speed_ms if ref in self.places else 0.0
            value = self._num(t, "value", f"{p}/RelativeTargetSpeed")
            v = base * value if t.attrs.get("speedTargetValueType") == "factor" else base + value
        else:
            raise fail(t, f"{p}/{t.tag}", f"unknown speed target {t.tag}")
        if v < 0:
            raise fail(t, p, f"a negative speed does not map (got {v:g} m/s)")
        return v

    # ------------------------------------------------------------------------------------- positions

    def _position(self, teleport: Node, name: str, p: str) -> Place | None:  # noqa: C901 - one branch per position kind
        """The start place of a TeleportAction (None: it refers to an entity not placed yet)."""
        pos = teleport.child("Position")
        if pos is None or not pos.children:
            raise fail(teleport, p, "needs a Position")
        node = pos.children[0]
        pp = f"{p}/Position/{node.tag}"
        road = self.road
        if isinstance(road, XIntersection):  # self.crossing
            if name not in self.free and name in self.parked and (node.tag == "RelativeObjectPosition" or (
                    node.tag == "LanePosition" and abs(self._num(node, "offset", pp, 0.0)) > 1e-6)):
                self.free.add(name)  # parked off the approach lanes, beside the ego's approach: an obstruction
            return self._free_place(node, name, pp) if name in self.free else self._crossing_position(node, pp)
        orient = node.child("Orientation")
        free = name in self.free
        if orient is not None and name not in self.path_actors:
            h = self._num(orient, "h", pp, 0.0)
            along = road.heading_rad if orient.attrs.get("type") == "absolute" else 0.0
            self._heading(h - along, name, orient, pp)
        try:
            if node.tag == "LanePosition":
                self._road_id(node, pp)
                lane = int(self._num(node, "laneId", pp))
                s = self._num(node, "s", pp)
                offset = self._num(node, "offset", pp, 0.0)
                if free and lane not in road.right_lanes:  # a road user on a sidewalk, a parked car on the shoulder
                    return self._place_t(s, road.any_lane_center_t(lane) + offset, node, pp, free)
                if lane in road.left_lanes and name in self.oncoming:  # an oncoming vehicle's own lane
                    return self._place(lane, s, road.lane_t_m[lane] + offset, node, pp)
                return self._place(lane, s, road.lane_center_t(lane) + offset, node, pp)
            if node.tag == "RoadPosition":
                self._road_id(node, pp)
                return self._place_t(self._num(node, "s", pp), self._num(node, "t", pp), node, pp, free)
            if node.tag == "WorldPosition":
                dx, dy = self._num(node, "x", pp) - road.x0_m, self._num(node, "y", pp) - road.y0_m
                c, s_ = math.cos(road.heading_rad), math.sin(road.heading_rad)
                h = self._num(node, "h", pp, road.heading_rad)
                if name not in self.path_actors:
                    self._heading(h - road.heading_rad, name, node, pp)
                return self._place_t(dx * c + dy * s_, -dx * s_ + dy * c, node, pp, free)
            if node.tag in ("RelativeLanePosition", "RelativeRoadPosition", "RelativeObjectPosition"):
                ref = self._actor(str(node.attrs.get("entityRef", "")), node, pp)
                if ref not in self.places:
                    return None
                base = self.places[ref]
                if node.tag == "RelativeLanePosition":
                    if "dsLane" in node.attrs and "ds" not in node.attrs:
                        ds = self._num(node, "dsLane", pp)
                    else:
                        ds = self._num(node, "ds", pp)
                    k = road.our_lane(base.lane_id) - int(self._num(node, "dLane", pp))
                    if not 0 <= k < len(road.right_lanes):
                        raise ValueError(f"dLane leaves the driving lanes of road {road.road_id}")
                    lane = road.lane_id(k)
                    t = road.lane_center_t(lane) + self._num(node, "offset", pp, 0.0)
                    return self._place(lane, base.s_m + ds, t, node, pp)
                if node.tag == "RelativeRoadPosition":
                    ds, dt = self._num(node, "ds", pp), self._num(node, "dt", pp)
                    return self._place_t(base.s_m + ds, base.t_m + dt, node, pp, free)
                dx, dy = self._num(node, "dx", pp), self._num(node, "dy", pp)
                if ref in self.oncoming:  # dx, dy are in the reference's own frame: it faces the other way
                    dx, dy = -dx, -dy
                    if orient is None and name not in self.path_actors:
                        self.oncoming.add(name)  # its orientation is relative to the reference's: it comes that way too
                return self._place_t(base.s_m + dx, base.t_m + dy, node, pp, free)
            if node.tag == "TrajectoryPosition":
                return self._trajectory_position(node, name, pp)
        except ValueError as err:
            raise fail(node, pp, str(err)) from None
        raise fail(node, pp, f"{node.tag} does not map (LanePosition, RelativeLanePosition, RoadPosition, "
                             "RelativeRoadPosition, RelativeObjectPosition, WorldPosition, TrajectoryPosition)")

    def _position_polyline(self, node: Node, pp: str) -> Node:
        """The ``Polyline`` of a ``TrajectoryPosition``'s ``TrajectoryRef`` (resolved from its catalog)."""
        ref = node.child("TrajectoryRef")
        traj = ref.child("Trajectory") if ref is not None else None
        shape = traj.child("Shape") if traj is not None else None
        line = shape.child("Polyline") if shape is not None else None
        if line is None:
            raise fail(node, pp, "needs a TrajectoryRef to a Polyline trajectory (or a CatalogReference to one)")
        return line

    def _trajectory_position(self, node: Node, name: str, pp: str) -> Place | None:
        """A ``TrajectoryPosition`` on a straight road: ``s`` [m] along its (polyline) trajectory from the first
        vertex, ``t`` [m] to the left of it (Euro NCAP's VRU files give their synchronisation targets so)."""
        line = self._position_polyline(node, pp)
        points = []
        for k, vertex in enumerate(line.all("Vertex")):
            place = self._position(vertex, name, f"{pp}/TrajectoryRef/Trajectory/Shape/Polyline/Vertex[{k}]")
            if place is None:
                return None
            points.append((place.s_m, place.t_m))
        if len(points) < 2:
            raise fail(line, pp, "a polyline needs at least two vertices")
        s, t = self._num(node, "s", pp), self._num(node, "t", pp, 0.0)
        for (s0, t0), (s1, t1) in zip(points, points[1:]):
            length = math.hypot(s1 - s0, t1 - t0)
            if s <= length + 1e-9 or (s1, t1) == points[-1]:
                if length < 1e-9:
                    raise fail(line, pp, "a polyline segment has no length")
                ds, dt = (s1 - s0) / length, (t1 - t0) / length
                return self._place_t(s0 + s * ds - t * dt, t0 + s * dt + t * ds, node, pp, name in self.free)
            s -= length
        raise AssertionError("unreachable: the last segment returns")

    def _heading(self, off_rad: float, name: str, node: Node, pp: str) -> None:
        """Check a start heading ``off_rad`` off the road's direction: along it, or (an actor, not the ego) the
        other way: an oncoming actor (Euro NCAP's CCFhos)."""
        off = _off_road_rad(off_rad)
        if off <= 1e-6:
            self.oncoming.discard(name)
        elif abs(off - math.pi) <= 1e-6 and name != self.ego:
            self.oncoming.add(name)
        else:
            raise fail(node, pp, "a heading off the road does not map (our vehicles drive along their lane, "
                                 "or against it toward the ego)")

    def _crossing_position(self, node: Node, pp: str) -> Place:
        """A position on an approach lane of the X-intersection: a ``LanePosition`` on it, or a ``RoadPosition`` /
        ``WorldPosition`` / ``RoutePosition`` at its centre line (:meth:`_approach_at`)."""
        if node.tag in ("WorldPosition", "RoutePosition"):
            if node.tag == "WorldPosition":
                xy = (self._num(node, "x", pp), self._num(node, "y", pp))
                heading = self._num(node, "h", pp) if "h" in node.attrs else None
            else:
                xy, heading = self._route_xy(node, pp)
            place = self._approach_at(xy, node, pp)
            if heading is not None:
                off = math.remainder(heading - self._way_in_rad(place.road_id), math.tau)
                if abs(off) > 1e-3:
                    raise fail(node, pp, f"heads {math.degrees(off):+.3g} deg off its approach lane; our intersection "
                                         "vehicles start driving in along it")
            return place
        if node.tag == "RoadPosition":
            rid = _id_text(node.attrs.get("roadId", ""))
            if rid not in self.crossroad.lines:
                raise fail(node, pp, f"road {rid} is not a straight road of the file")
            xy = self.crossroad.lines[rid].at_xy(self._num(node, "s", pp), self._num(node, "t", pp))
            return self._approach_at(xy, node, pp)
        if node.tag != "LanePosition":
            raise fail(node, pp, f"{node.tag} does not map at an intersection (a LanePosition, RoadPosition or "
                                 "WorldPosition on an approach lane)")
        rid = _id_text(node.attrs.get("roadId", ""))
        lane, s = int(self._num(node, "laneId", pp)), self._num(node, "s", pp)
        try:
            arm = self.crossroad.arm(rid)
        except ValueError as err:
            raise fail(node, pp, str(err)) from None
        if lane != arm.approach_lane:
            raise fail(node, pp, f"lane {lane} of road {rid} leaves the intersection; our vehicles start on the "
                                 f"approach lane ({arm.approach_lane})")
        if abs(self._num(node, "offset", pp, 0.0)) > 1e-6:
            raise fail(node, pp, "a lateral offset does not map at an intersection")
        if not 0.0 <= s <= arm.length_m:
            raise fail(node, pp, f"s = {s:g} m is off road {rid} (0..{arm.length_m:g} m)")
        return Place(lane, s, 0.0, road_id=rid)

    def _way_in_rad(self, road_id: str) -> float:
        """The heading [rad, file's world frame] of a vehicle driving in along an approach."""
        out = self.crossroad.arm(road_id).outward
        return math.atan2(-out[1], -out[0])

    def _free_place(self, node: Node, name: str, pp: str) -> Place | None:
        """At an intersection, the place of a road user crossing on a path or of a vehicle parked beside one: in
        the ego's frame (``s`` along the ego's way from the intersection centre, ``t`` to its left, :meth:`_ego_frame`),
        its heading kept in :attr:`headings`; None until the ego (or the entity it refers to) is placed."""
        if self.ego not in self.places:
            return None
        if node.tag == "RelativeObjectPosition":
            ref = self._actor(str(node.attrs.get("entityRef", "")), node, pp)
            if ref not in self.places:
                return None
            if ref not in self.headings:
                raise fail(node, pp, f"is relative to {ref!r}; beside a crossing road user at an intersection a "
                                     "relative position maps relative to another entity beside it")
            base, heading, phi = self.places[ref], self.headings[ref], self._rel_heading(ref)
            dx, dy = self._num(node, "dx", pp), self._num(node, "dy", pp)
            s = base.s_m + dx * math.cos(phi) - dy * math.sin(phi)
            t = base.t_m + dx * math.sin(phi) + dy * math.cos(phi)
        else:
            xy, heading = self._world_pose(node, pp)
            along, right = self._ego_frame(xy)
            s, t = along, -right
        orient = node.child("Orientation")
        if orient is not None and node.tag != "RoutePosition":  # (a route's orientation is in its pose already)
            h = self._num(orient, "h", pp, 0.0)
            heading = h if orient.attrs.get("type") == "absolute" else heading + h
        self.headings[name] = heading
        return Place(0, s, t)

    def _world_pose(self, node: Node, pp: str) -> tuple[tuple[float, float], float]:
        """World point [m] and heading [rad] of a position at the X-intersection: a ``RoutePosition`` on a route
        straight across, a ``LanePosition`` or ``RoadPosition`` on a straight road of the file (an approach, or a
        straight connecting road through the junction; heading along its lane, along the road), a
        ``TrajectoryPosition`` on a polyline (:meth:`_trajectory_xy`; heading not used), a ``WorldPosition``."""
        road = self.crossroad
        try:
            if node.tag == "RoutePosition":
                return self._route_xy(node, pp)
            if node.tag == "TrajectoryPosition":
                return self._trajectory_xy(node, pp), math.nan
            if node.tag == "WorldPosition":
                return (self._num(node, "x", pp), self._num(node, "y", pp)), self._num(node, "h", pp, 0.0)
            if node.tag in ("LanePosition", "RoadPosition"):
                rid = _id_text(node.attrs.get("roadId", ""))
                if rid not in road.lines:
                    raise ValueError(f"road {rid} is not a straight road of the file")
                line = road.lines[rid]
                if node.tag == "RoadPosition":
                    return line.at_xy(self._num(node, "s", pp), self._num(node, "t", pp)), line.heading_rad
                lane = int(self._num(node, "laneId", pp))
                xy = road.point_xy(rid, lane, self._num(node, "s", pp), self._num(node, "offset", pp, 0.0))
                return xy, line.heading_rad + (0.0 if lane < 0 else math.pi)
        except ValueError as err:
            raise fail(node, pp, str(err)) from None
        raise fail(node, pp, f"{node.tag} does not map at an intersection (a RoutePosition, LanePosition, RoadPosition, "
                             "TrajectoryPosition, WorldPosition, or beside a crossing road user a RelativeObjectPosition)")

    def _route_xy(self, node: Node, pp: str) -> tuple[tuple[float, float], float]:
        """World point [m] and heading [rad] of a ``RoutePosition``: ``pathS`` along the route's line from its first
        waypoint (:meth:`_route_line`), at a lane of the route's direction (``laneId``: -1 the first lane right of
        it, right-hand traffic) plus ``laneOffset`` (``FromLaneCoordinates``) or at ``t`` left of its reference line
        (``FromRoadCoordinates``); the heading is the route's, turned by a relative ``Orientation``."""
        ref = node.child("RouteRef")
        route = ref.child("Route") if ref is not None else None
        inner = node.child("InRoutePosition")
        where = inner.children[0] if inner is not None and inner.children else None
        if route is None or where is None:
            raise fail(node, pp, "needs a RouteRef to a Route (or a CatalogReference to one) and an InRoutePosition")
        (x0, y0), heading, lanes_t = self._route_line(route, f"{pp}/RouteRef/Route")
        wp = f"{pp}/InRoutePosition/{where.tag}"
        s = self._num(where, "pathS", wp)
        if where.tag == "FromLaneCoordinates":
            lane = int(self._num(where, "laneId", wp))
            if lane not in lanes_t:
                raise fail(where, wp, f"the route has no lane {lane} (lanes: {', '.join(map(str, sorted(lanes_t)))})")
            t = lanes_t[lane] + self._num(where, "laneOffset", wp, 0.0)
        elif where.tag == "FromRoadCoordinates":
            t = self._num(where, "t", wp)
        else:
            raise fail(where, wp, f"{where.tag} does not map (FromLaneCoordinates or FromRoadCoordinates)")
        c, n = math.cos(heading), math.sin(heading)
        orient = node.child("Orientation")
        if orient is not None:
            h = self._num(orient, "h", pp, 0.0)
            heading = h if orient.attrs.get("type") == "absolute" else heading + h
        return (x0 + s * c - t * n, y0 + s * n + t * c), heading

    def _route_line(self, route: Node, p: str) -> tuple[tuple[float, float], float, dict[int, float]]:
        """The line of a route straight across the X-intersection: from its first waypoint (on the reference line of
        the waypoint's road), the heading of the waypoint's lane (right-hand traffic: a negative lane drives along
        the road), and the lanes' centres to the left of that line [m], by lane id in the route's direction; every
        later waypoint must lie ahead on the same line (a route that turns does not map as a position)."""
        road = self.crossroad
        ends: list[tuple[tuple[float, float], float, Node, str]] = []
        first_lanes: dict[int, float] = {}
        for k, point in enumerate(route.all("Waypoint")):
            wpp = f"{p}/Waypoint[{k}]"
            pos = point.child("Position")
            lp = pos.children[0] if pos is not None and pos.children else None
            if lp is None or lp.tag != "LanePosition":
                raise fail(point, wpp, "a waypoint of a route that places an entity needs a LanePosition")
            rid = _id_text(lp.attrs.get("roadId", ""))
            if rid not in road.lines:
                raise fail(lp, f"{wpp}/LanePosition", f"road {rid} is not a straight road of the file")
            line, lane = road.lines[rid], int(self._num(lp, "laneId", wpp))
            along = lane < 0
            if not ends:
                first_lanes = {(k if along else -k): (t if along else -t) for k, t in line.lane_t_m.items()}
            ends.append((line.at_xy(self._num(lp, "s", wpp), 0.0), line.heading_rad + (0.0 if along else math.pi),
                         lp, f"{wpp}/LanePosition"))
        if not ends:
            raise fail(route, p, "a Route needs waypoints")
        (x0, y0), heading, _lp, _wp = ends[0]
        c, n = math.cos(heading), math.sin(heading)
        last = 0.0
        for (x, y), h, lp, wpp in ends[1:]:
            ahead, left = (x - x0) * c + (y - y0) * n, -(x - x0) * n + (y - y0) * c
            if abs(left) > APPROACH_TOL_M or abs(math.remainder(h - heading, math.tau)) > 1e-6 or ahead < last - 1e-9:
                raise fail(lp, wpp, "the route turns here (or runs back); a position on a route maps on a route "
                                    "straight across the intersection")
            last = ahead
        return (x0, y0), heading, first_lanes

    def _approach_at(self, xy: tuple[float, float], node: Node, pp: str) -> Place:
        """The place on an approach lane whose centre line holds world point ``xy`` (within
        :data:`APPROACH_TOL_M`): its arm, lane and s."""
        road = self.crossroad
        for rid, arm in road.arms.items():
            along, right = self._arm_frame(rid, xy)
            out = -along  # from the centre out along the arm; its approach lane lies right of the way in
            if out >= arm.end_to_centre_m - 1e-9 and abs(right - road.lane_width_m / 2.0) <= APPROACH_TOL_M:
                s = arm.length_m + arm.end_to_centre_m - out if arm.junction_at_end else out - arm.end_to_centre_m
                if not -1e-9 <= s <= arm.length_m + 1e-9:
                    raise fail(node, pp, f"lies {out:.4g} m out on road {rid}, past its end")
                return Place(arm.approach_lane, min(max(s, 0.0), arm.length_m), 0.0, road_id=rid)
        hint = ("; along a route it lands here when the road's arms are shorter or longer than the file's parameters "
                "assume (another revision of the road?)" if node.tag == "RoutePosition" else "")
        raise fail(node, pp, f"({xy[0]:g}, {xy[1]:g}) is not on the centre of an approach lane; our intersection "
                             f"vehicles start on one (no lateral offset, not inside the junction){hint}")

    def _route(self, name: str, ra: Node, p: str) -> None:
        """An AssignRouteAction: the turn at the intersection, from the road of the route's last waypoint."""
        if not self.crossing:
            raise fail(ra, p, "a route maps only at an intersection (it sets the turn)")
        assign = ra.child("AssignRouteAction")
        route = assign.child("Route") if assign is not None else None
        points = route.all("Waypoint") if route is not None else []
        if not points:
            inner = ra.children[0].tag if ra.children else "nothing"
            raise fail(ra, p, f"{inner} does not map (an AssignRouteAction with Waypoints sets the turn)")
        pos = points[-1].child("Position")
        last = pos.children[0] if pos is not None and pos.children else None
        if last is None or "roadId" not in last.attrs:
            raise fail(points[-1], p, "the last Waypoint needs a LanePosition or RoadPosition naming a road")
        try:
            self.turns[name] = self.crossroad.turn(self.places[name].road_id, _id_text(last.attrs["roadId"]))
        except ValueError as err:
            raise fail(last, p, str(err)) from None

    def _ego_line(self) -> Place:
        """The ego's place in the frame of the crossing paths: its own on a straight road; at an intersection in the
        ego's frame (``s`` along its way from the centre, ``t`` to its left: :meth:`_free_place`)."""
        ep = self.places[self.ego]
        if not self.crossing:
            return ep
        if self.frame is not None:  # an ego straight along the heading it has there, reaching it when the turning one does
            return Place(ep.lane_id, -self.frame_path_m, 0.0, ep.speed_ms, ep.road_id)
        along, right = self._ego_frame(self._place_xy(self.ego))
        return Place(ep.lane_id, along, -right, ep.speed_ms, ep.road_id)

    def _free_route(self, name: str, ra: Node, p: str) -> None:
        """The AssignRouteAction of a road user crossing on a path at an intersection: a route straight across
        (:meth:`_route_line`), along which it moves; its heading is kept in :attr:`routes`."""
        assign = ra.child("AssignRouteAction")
        route = assign.child("Route") if assign is not None else None
        if route is None:
            inner = ra.children[0].tag if ra.children else "nothing"
            raise fail(ra, p, f"{inner} does not map (an AssignRouteAction with a Route)")
        heading = self._route_line(route, f"{p}/AssignRouteAction/Route")[1]
        if name in self.headings and abs(math.remainder(heading - self.headings[name], math.tau)) > 1e-6:
            raise fail(route, p, f"{name!r} is placed heading another way than its route runs")
        self.routes[name] = heading

    def _road_id(self, node: Node, pp: str) -> None:
        road_id = self.straight.road_id
        rid = _id_text(node.attrs.get("roadId", road_id))
        if rid != road_id:
            raise fail(node, pp, f"unknown road {rid!r} (the OpenDRIVE file has road {road_id!r})")

    def _place(self, lane: int, s: float, t: float, node: Node, pp: str) -> Place:
        road = self.straight
        if lane not in road.left_lanes:  # (a lane of the other direction only holds oncoming vehicles: callers)
            road.our_lane(lane)
        if not 0.0 <= s <= road.length_m:
            raise fail(node, pp, f"s = {s:g} m is off the road (0..{road.length_m:g} m)")
        return Place(lane, s, t)

    def _place_t(self, s: float, t: float, node: Node, pp: str, free: bool = False) -> Place:
        """A place at (s, t); ``free``: it may lie off the driving lanes (lane id 0: a road user at the kerb, a
        parked car), which the entry then maps or refuses."""
        try:
            lane, _ = self.straight.locate_t(t)
        except ValueError:
            if not free and t > 0 and (left := self.straight.locate_left_t(t)) is not None:
                return self._place(left, s, t, node, pp)  # a lane of the other direction (an oncoming one's, CCFhol)
            if not free:
                raise
            lane = 0
        if lane == 0:
            road = self.straight
            if not 0.0 <= s <= road.length_m:
                raise fail(node, pp, f"s = {s:g} m is off the road (0..{road.length_m:g} m)")
            return Place(0, s, t)
        return self._place(lane, s, t, node, pp)

    # ----------------------------------------------------------------------------------- environment

    def _environment(self, env: Node, p: str) -> dict[str, str]:
        """Weather, sun and road condition → our ``conditions``."""
        out = {"weather": "clear", "lighting": "day", "surface": "dry"}
        weather = env.child("Weather")
        if weather is not None:
            precip, fog, sun = weather.child("Precipitation"), weather.child("Fog"), weather.child("Sun")
            if precip is not None:
                kind = str(precip.attrs.get("precipitationType", "dry"))
                amount = self._num(precip, "precipitationIntensity", p, self._num(precip, "intensity", p, 1.0))
                if kind in ("rain", "snow") and amount > 0:
                    out["weather"] = kind
            if out["weather"] == "clear" and fog is not None and self._num(fog, "visualRange", p, 1e9) < 1000:
                out["weather"] = "fog"
            if sun is not None:
                lux = self._num(sun, "illuminance", p, self._num(sun, "intensity", p, 100000.0))
                out["lighting"] = "day" if lux >= 1000 else "dusk" if lux >= 10 else "night_unlit"
        cond = env.child("RoadCondition")
        if cond is not None:
            mu = self._num(cond, "frictionScaleFactor", p, 1.0)
            out["surface"] = "dry" if mu >= 0.8 else "wet" if mu >= 0.5 else "snow" if mu >= 0.25 else "ice"
            if str(cond.attrs.get("wetness", "dry")) not in ("dry", "") and out["surface"] == "dry":
                out["surface"] = "wet"
        return out

    # ------------------------------------------------------------------------------------ storyboard

    def _index_storyboard(self) -> None:
        for story in self.storyboard.all("Story"):
            sp = f"Storyboard/{story.label}"
            s_el = self._add("story", story, sp, None)
            for act in story.all("Act"):
                ap = f"{sp}/{act.label}"
                a_el = self._add("act", act, ap, s_el)
                for group in act.all("ManeuverGroup"):
                    gp = f"{ap}/{group.label}"
                    actors_node = group.child("Actors")
                    actors = tuple(self._actor(str(e.attrs.get("entityRef", "")), e, gp)
                                   for e in (actors_node.all("EntityRef") if actors_node is not None else []))
                    if actors_node is not None and self._flag(actors_node, "selectTriggeringEntities", False):
                        raise fail(actors_node, gp, "selectTriggeringEntities does not map; name the actors")
                    g_el = self._add("maneuverGroup", group, gp, a_el, actors)
                    for man in group.all("Maneuver"):
                        mp = f"{gp}/{man.label}"
                        m_el = self._add("maneuver", man, mp, g_el, actors)
                        for event in man.all("Event"):
                            ep = f"{mp}/{event.label}"
                            e_el = self._add("event", event, ep, m_el, actors)
                            self.events.append(e_el)
                            for action in event.all("Action"):
                                self._add("action", action, f"{ep}/{action.label}", e_el, actors)

    def _add(self, kind: str, node: Node, p: str, parent: Element | None, actors: tuple[str, ...] = ()) -> Element:
        el = Element(kind, node, p, parent, actors)
        if parent is not None:
            parent.children.append(el)
        self.elements.setdefault((kind, str(node.attrs.get("name", ""))), el)
        return el

    def _setters(self) -> dict[str, list[tuple[Element, Value]]]:
        """Per variable, the events whose ``VariableAction`` sets it, and the value set."""
        out: dict[str, list[tuple[Element, Value]]] = {}
        for ev in self.events:
            for action in ev.node.all("Action"):
                g = action.child("GlobalAction")
                va = g.child("VariableAction") if g is not None else None
                if va is None:
                    continue
                name = str(va.attrs.get("variableRef", ""))
                if name not in self.variables:
                    raise fail(va, f"{ev.path}/{action.label}", f"unknown variable {name!r}")
                setter = va.child("SetAction")
                if setter is None:
                    raise fail(va, f"{ev.path}/{action.label}", "only a VariableAction's SetAction maps")
                p = f"{ev.path}/{action.label}/VariableAction"
                value = coerce_like(setter.attrs.get("value", ""), self.variables[name], setter, p)
                out.setdefault(name, []).append((ev, value))
        return out

    # -------------------------------------------------------------------------------- element timing

    def start(self, el: Element, allow_end: bool = False) -> Cond:
        """When a storyboard element starts."""
        key = id(el)
        if key in self._starts:
            return self._starts[key]
        if key in self._busy:
            raise fail(el.node, el.path, "its start depends on itself (a cycle of storyboard element conditions)")
        self._busy.add(key)
        if el.type == "story":
            cond = Cond("time", 0.0)
        elif el.type in ("maneuverGroup", "maneuver", "action"):
            cond = self.start(el.owner, allow_end)
        else:  # act, event: the parent's start, then its own trigger
            parent = self.start(el.owner, allow_end)
            trig = el.node.child("StartTrigger")
            own = self.trigger(trig, el, allow_end) if trig is not None else ALWAYS
            cond = self._after(parent, own, el)
        self._busy.discard(key)
        self._starts[key] = cond
        return cond

    def _after(self, parent: Cond, own: Cond, el: Element) -> Cond:
        """``own`` evaluated once ``parent`` has started."""
        if parent == NEVER or own == NEVER:
            return NEVER
        if own == ALWAYS:
            return parent
        if parent.kind == "time" and own.kind == "time":
            return Cond("time", max(parent.value, own.value))
        if parent.kind == "time" and parent.value <= 1e-9:
            return own
        if own.kind == "end" or parent.kind == "end":
            return Cond("end")
        raise fail(el.node, el.path, "its start needs two conditions on the run one after the other "
                                     "(our events have one trigger)")

    def end_time(self, el: Element) -> float:
        """When a storyboard element ends [s]; an error if that depends on the run."""
        key = id(el)
        if key in self._ends:
            return self._ends[key]
        if key in self._busy:
            raise fail(el.node, el.path, "its end depends on itself")
        self._busy.add(key)
        if el.type == "action":
            start = self.start(el)
            if start.kind != "time":
                raise fail(el.node, el.path, "a condition waits for this element's end, which depends on the run "
                                             "(our triggers cannot express it)")
            end = start.value + self._action_duration(el, start.value)
        else:
            ends = [self.end_time(c) for c in el.children if self.start(c) != NEVER]
            end = max(ends) if ends else self._start_time(el)
        self._busy.discard(key)
        self._ends[key] = end
        return end

    def _start_time(self, el: Element) -> float:
        s = self.start(el)
        if s.kind != "time":
            raise fail(el.node, el.path, "a condition waits for this element, whose time depends on the run")
        return s.value

    def _action_duration(self, el: Element, t: float) -> float:
        """How long an action runs [s] (0 for instantaneous ones)."""
        node = el.node
        private = node.child("PrivateAction")
        if private is None:
            return 0.0
        sync = private.child("SynchronizeAction")
        if sync is not None and el.actors:
            return max(self._sync_arrival_s(sync, el.path) - t, 0.0)
        lon, lat = private.child("LongitudinalAction"), private.child("LateralAction")
        speed = lon.child("SpeedAction") if lon is not None else None
        change = lat.child("LaneChangeAction") if lat is not None else None
        if speed is not None and el.actors:
            spec = self._speed_change(speed, el.actors[0], t, el.path)
            return 0.0 if spec is None or math.isinf(spec[0]) else abs(spec[1] - spec[2]) / spec[0]
        if change is not None and el.actors:
            return self._lane_change_duration(change, el.actors[0], t, el.path)
        return 0.0

    # ------------------------------------------------------------------------------------ conditions

    def trigger(self, trig: Node, el: Element, allow_end: bool) -> Cond:
        """A StartTrigger / StopTrigger: OR of condition groups, AND inside one."""
        groups = []
        for k, group in enumerate(trig.all("ConditionGroup")):
            conds = [self.condition(c, f"{el.path}/{trig.tag}/ConditionGroup[{k}]/{c.label}", el, allow_end)
                     for c in group.all("Condition")]
            groups.append(self._all_of(conds, group, el.path))
        if not groups:
            return NEVER if trig.tag == "StopTrigger" else ALWAYS
        return self._any_of(groups, trig, el.path)

    def _all_of(self, conds: list[Cond], node: Node, p: str) -> Cond:
        if any(c == NEVER for c in conds):
            return NEVER
        conds = [c for c in conds if c != ALWAYS]
        if not conds:
            return ALWAYS
        if any(c.kind == "end" for c in conds):
            return Cond("end")  # (with an ego traveled distance beside it, it ends the test later still)
        if any(c.kind == "ego_travel" for c in conds):
            raise fail(node, p, "a stop on the ego's traveled distance before it has passed where every actor "
                                "ahead started (or its crossing) does not map (it depends on the intervention)")
        times = [c.value for c in conds if c.kind == "time"]
        runs = [c for c in conds if c.kind == "run"]
        if len(runs) > 1:
            raise fail(node, p, "a condition group with two conditions on the run does not map "
                                "(our events have one trigger)")
        if runs and times and max(times) > 1e-9:
            raise fail(node, p, "a condition on the run together with a later time does not map")
        return runs[0] if runs else Cond("time", max(times))

    def _any_of(self, groups: list[Cond], node: Node, p: str) -> Cond:
        if any(g == ALWAYS for g in groups):
            return ALWAYS
        groups = [g for g in groups if g != NEVER]
        if not groups:
            return NEVER
        times = [g.value for g in groups if g.kind == "time"]
        ends = [g for g in groups if g.kind == "end"]
        runs = [g for g in groups if g.kind == "run"]
        if times:
            return Cond("time", min(times))  # an end-of-test condition can only end the episode earlier
        if ends and not runs:
            return Cond("end")
        if len(runs) == 1 and not ends:
            return runs[0]
        raise fail(node, p, "several alternative conditions on the run do not map (our events have one trigger)")

    def condition(self, c: Node, p: str, el: Element, allow_end: bool) -> Cond:
        """One ``Condition``: its delay and edge applied."""
        delay = self._num(c, "delay", p, 0.0)
        edge = str(c.attrs.get("conditionEdge", "none"))
        inner = c.child("ByValueCondition") or c.child("ByEntityCondition")
        if inner is None:
            raise fail(c, p, "needs a ByValueCondition or a ByEntityCondition")
        if inner.tag == "ByValueCondition":
            cond = self._by_value(inner.children[0] if inner.children else inner, p, el, allow_end)
        else:
            cond = self._by_entity(inner, p, el, allow_end)
        if cond.kind == "static":
            if edge != "none":
                return NEVER  # a value that never changes has no edge
            return Cond("time", delay) if cond.value and delay > 0 else cond
        if edge not in ("none", "rising"):
            raise fail(c, p, f"conditionEdge {edge} does not map (none or rising)")
        if cond.kind == "time":
            return Cond("time", cond.value + delay)
        if delay > 0 and cond.kind == "run":
            raise fail(c, p, "a delay after a condition on the run does not map")
        return cond

    def _by_value(self, v: Node, p: str, el: Element, allow_end: bool) -> Cond:
        p = f"{p}/{v.tag}"
        if v.tag == "SimulationTimeCondition":
            t = self._num(v, "value", p)
            rule = str(v.attrs.get("rule", ""))
            if rule in ("greaterThan", "greaterOrEqual", "equalTo"):
                return Cond("time", max(t, 0.0))
            if rule in ("lessThan", "lessOrEqual"):
                return ALWAYS if t > 0 else NEVER
            raise fail(v, p, f"rule {rule!r} does not map")
        if v.tag == "ParameterCondition":
            name = str(v.attrs.get("parameterRef", ""))
            try:
                value = self.scope.lookup(name)
            except KeyError:
                raise fail(v, p, f"unknown parameter {name!r}") from None
            return Cond("static", compare(str(v.attrs.get("rule", "")), value,
                                          coerce_like(v.attrs.get("value", ""), value, v, p), v, p))
        if v.tag == "VariableCondition":
            return self._variable(v, p, el, allow_end)
        if v.tag == "StoryboardElementStateCondition":
            return self._element_state(v, p)
        raise fail(v, p, f"{v.tag} does not map")

    def _variable(self, v: Node, p: str, el: Element, allow_end: bool) -> Cond:
        name = str(v.attrs.get("variableRef", ""))
        if name not in self.variables:
            raise fail(v, p, f"unknown variable {name!r}")
        rule, initial = str(v.attrs.get("rule", "")), self.variables[name]
        target = coerce_like(v.attrs.get("value", ""), initial, v, p)
        now = compare(rule, initial, target, v, p)
        setters = self.setters.get(name, [])
        if not setters:
            return Cond("static", now)
        if now:
            raise fail(v, p, f"variable {name!r} holds at the start and is set later; that does not map")
        fires = [self.start(ev, allow_end=True) for ev, value in setters if compare(rule, value, target, v, p)]
        return self._any_of(fires, v, p) if fires else NEVER

    def _element_state(self, v: Node, p: str) -> Cond:
        kind, ref = str(v.attrs.get("storyboardElementType", "")), str(v.attrs.get("storyboardElementRef", ""))
        state = str(v.attrs.get("state", ""))
        el = self.elements.get((kind, ref))
        if el is None:
            raise fail(v, p, f"no {kind} named {ref!r} in the storyboard")
        if state in ("startTransition", "runningState"):
            s = self.start(el)
            if s.kind not in ("time", "static"):
                raise fail(v, p, f"the start of {kind} {ref!r} depends on the run; waiting for it does not map")
            return s
        if state in ("endTransition", "completeState", "stopTransition"):
            if self.start(el) == NEVER:
                return NEVER
            return Cond("time", self.end_time(el))
        raise fail(v, p, f"state {state!r} does not map (startTransition, runningState, endTransition, completeState)")

    def _by_entity(self, b: Node, p: str, el: Element, allow_end: bool) -> Cond:  # noqa: C901 - one branch per condition kind
        te = b.child("TriggeringEntities")
        named = te.all("EntityRef") if te is not None else []
        refs = [self._actor(str(e.attrs.get("entityRef", "")), e, p) for e in named]
        ec = b.child("EntityCondition")
        if len(refs) != 1 or ec is None or not ec.children:
            raise fail(b, p, "needs one triggering entity and an EntityCondition")
        who, c = refs[0], ec.children[0]
        p = f"{p}/{c.tag}"
        rule = str(c.attrs.get("rule", "lessThan"))
        if c.tag == "CollisionCondition":
            if not allow_end:
                raise fail(c, p, "a collision only ends the test (stop triggers, variables they read)")
            return Cond("end")
        if c.tag == "StandStillCondition" and who == self.ego and allow_end:
            return Cond("end")
        if c.tag == "SpeedCondition" and who == self.ego:
            value = self._num(c, "value", p)
            v0 = self.places[self.ego].speed_ms
            if rule in ("greaterThan", "greaterOrEqual"):  # the ego never speeds up: true at the start or never
                return Cond("time", 0.0) if compare(rule, v0, value, c, p) else NEVER
            if rule in ("lessThan", "lessOrEqual"):
                if value <= 0:
                    return NEVER
                if allow_end:
                    return Cond("end")
                return Cond("time", 0.0) if v0 < value else Cond("run", ("ego_speed_below", value))
            raise fail(c, p, f"rule {rule!r} does not map")
        if c.tag == "RelativeSpeedCondition" and allow_end:
            other = self._actor(str(c.attrs.get("entityRef", "")), c, p)
            # the ego slower than the target (its speed relative to the ego's above a value, or the ego's
            # relative to it below one): it can no longer reach the target, the end of the test
            ego_slower = (who == self.ego and rule in ("lessThan", "lessOrEqual")) or \
                (other == self.ego and rule in ("greaterThan", "greaterOrEqual"))
            if ego_slower:
                return Cond("end")
        if c.tag == "RelativeDistanceCondition":
            other = self._actor(str(c.attrs.get("entityRef", "")), c, p)
            if rule in ("greaterThan", "greaterOrEqual") and allow_end:
                return Cond("end")
            longitudinal = c.attrs.get("relativeDistanceType", "longitudinal") == "longitudinal"
            if not self._flag(c, "freespace", False) or not longitudinal:
                raise fail(c, p, "only a freespace longitudinal distance maps (our gap is bumper to bumper)")
            if rule not in ("lessThan", "lessOrEqual"):
                raise fail(c, p, f"rule {rule!r} does not map (lessThan)")
            return Cond("run", ("gap", who, other, self._num(c, "value", p)))
        if c.tag == "TimeToCollisionCondition":
            target = c.child("TimeToCollisionConditionTarget")
            ent = target.child("EntityRef") if target is not None else None
            if ent is None or rule not in ("lessThan", "lessOrEqual"):
                raise fail(c, p, "only a TTC to an entity below a value maps")
            other = self._actor(str(ent.attrs.get("entityRef", "")), ent, p)
            return Cond("run", ("ttc", who, other, self._num(c, "value", p)))
        if c.tag == "TraveledDistanceCondition" and who in self.path_actors and allow_end:
            return self._crossed(who, c, p)
        if c.tag == "TraveledDistanceCondition" and allow_end and who in self.syncs and self.crossing:
            return self._car_crossed(who, c, p)
        if c.tag == "TraveledDistanceCondition" and who != self.ego:
            speed = self.places[who].speed_ms
            if speed <= 0 or any(self._changes_speed(ev, who) for ev in self.events):
                raise fail(c, p, "the traveled distance of an actor maps to a time only while it keeps its start speed")
            return Cond("time", self._num(c, "value", p) / speed)
        if c.tag == "TraveledDistanceCondition" and allow_end and (self.path_actors or (self.crossing and self.syncs)):
            return self._past_the_paths(c, p)
        if c.tag == "TraveledDistanceCondition" and allow_end and not self.crossing:
            return self._past_the_starts(c, p)
        if c.tag == "TraveledDistanceCondition" and allow_end:
            raise fail(c, p, "a stop on the ego's traveled distance at an intersection maps beside road users or cars "
                             "crossing its way (it ends the test once the ego has passed them)")
        if c.tag == "TraveledDistanceCondition":
            raise fail(c, p, "the ego's traveled distance depends on the intervention; it does not map")
        raise fail(c, p, f"{c.tag} of {who!r} does not map here")

    def _changes_speed(self, ev: Element, who: str, speed_only: bool = False) -> bool:
        """Whether an event changes the actor's longitudinal motion (``speed_only``: by a SpeedAction)."""
        for a in ev.node.all("Action"):
            pa = a.child("PrivateAction")
            lon = pa.child("LongitudinalAction") if pa is not None else None
            if who in ev.actors and lon is not None and (not speed_only or lon.child("SpeedAction") is not None):
                return True
        return False

    # -------------------------------------------------------------------------------- story → events

    def _story_events(self) -> dict[str, list[dict]]:
        """Our events per actor entity name."""
        out: dict[str, list[dict]] = {}
        signals: dict[str, tuple[dict, float | None]] = {}
        timeline: list[tuple[float, int, Element, Node]] = []
        for order, ev in enumerate(self.events):
            actions = ev.node.all("Action")
            if all(self._is_variable(a) for a in actions) or self._ego_lights_only(ev, actions):
                continue
            start = self.start(ev)
            if start == NEVER:
                continue
            if start.kind == "end":
                raise fail(ev.node, ev.path, "an event that waits for the end of the test does not map")
            for el in (ev, ev.owner.owner):  # the event and its maneuver group
                if self._num(el.node, "maximumExecutionCount", el.path, 1.0) > 1:
                    raise fail(el.node, el.path, "maximumExecutionCount > 1 does not map (our events happen once)")
            for action in actions:
                if not self._is_variable(action):
                    timeline.append((start.value if start.kind == "time" else math.inf, order, ev, action))
        timeline.sort(key=lambda t: (t[0], t[1]))
        for _t, _o, ev, action in timeline:
            start = self.start(ev)
            self._map_action(ev, action, start, out, signals)
        for name in sorted(self.path_actors):
            if self._walks_along(name):
                self.along.add(name)
                out[name] = self._along_events(name)
        return out

    def _walks_along(self, name: str) -> bool:
        """Whether a road user's trajectory (without a synchronisation) runs along the road in its direction of
        travel (Euro NCAP's CPLA, CBLA): then it is an actor along its lane, not a crossing path."""
        rec = self.vru[name]
        if "traj" not in rec or "sync" in rec:
            return False
        fta, p, _t = rec["traj"]
        line, _speed = self._trajectory(fta, name, p)
        angle = line.angle_deg
        if angle > 180.0 - ALONG_TOL_DEG:
            raise fail(fta, p, "a trajectory along the road against the ego's direction does not map (our road users "
                               "along the road move the ego's way)")
        return angle <= ALONG_TOL_DEG

    def _along_events(self, name: str) -> list[dict]:
        """The events of a road user whose trajectory runs along the road: its SpeedActions as our events, or the
        one speed of its vertex times from the start."""
        rec, place = self.vru[name], self.places[name]
        fta, p, t0 = rec["traj"]
        if place.lane_id == 0:
            raise fail(fta, p, f"{name!r} walks along the road off the driving lanes; our road users along the road "
                               "move on a lane (a sidewalk walker is no conflict)")
        _line, speed = self._trajectory(fta, name, p)
        events: list[dict] = []
        if speed is not None:
            if t0 > 1e-9 or rec["lon"] or place.speed_ms not in (0.0, speed):
                raise fail(fta, p, "a timed trajectory along the road maps followed from the start, at its one speed, "
                                   "with no SpeedAction beside it")
            place.speed_ms = speed
            return events
        for lon, start, lp in rec["lon"]:
            self._longitudinal(lon, name, start, start.value, lp, events)
        return events

    def _ego_lights_only(self, ev: Element, actions: list[Node]) -> bool:
        """Whether an event only switches the ego's own lights other than its headlights (Euro NCAP's turning tests
        flash its indicator): nothing of ours sees them (not its dashcam, not our scripted actors), so the event is
        left out, whatever starts it (noted)."""
        if ev.actors != (self.ego,) or not actions:
            return False
        for action in actions:
            private = action.child("PrivateAction")
            kind = private.children[0] if private is not None and private.children else None
            if kind is None or _light_type(kind) in (None, "lowBeam", "highBeam"):
                return False
        note = "The ego's own indicator (or other lights) is not mapped: nothing of ours sees it."
        if note not in self.notes:
            self.notes.append(note)
        return True

    def _is_variable(self, action: Node) -> bool:
        g = action.child("GlobalAction")
        return g is not None and g.child("VariableAction") is not None

    def _when(self, start: Cond, who: str, node: Node, p: str) -> dict:
        """Our trigger for an actor's event."""
        if start.kind == "time":
            return {"time_s": _r(start.value)}
        kind = start.value[0]
        if kind == "ego_speed_below":
            return {"ego_speed_kmh_below": _r(start.value[1] * KMH_PER_MS)}
        _, a, b, x = start.value
        if who not in (a, b):
            raise fail(node, p, f"its trigger is a condition between {a!r} and {b!r}; our events trigger on the "
                                "actor's own distance or TTC")
        other = b if a == who else a
        if kind == "ttc":
            if other != self.ego:
                raise fail(node, p, "a TTC trigger maps only between the actor and the ego")
            return {"ttc_s_below": _r(x)}
        return {"gap_m_below": _r(x), "ref": "ego" if other == self.ego else self.ids[other]}

    def _map_action(self, ev: Element, action: Node, start: Cond, out: dict[str, list[dict]],
                    signals: dict[str, tuple[dict, float | None]]) -> None:
        p = f"{ev.path}/{action.label}"
        private = action.child("PrivateAction")
        if private is None:
            self._deletes(action, start, p)
            return
        if not private.children:
            raise fail(private, p, "an empty PrivateAction")
        kind = private.children[0]
        if not ev.actors:
            raise fail(action, p, "a private action needs the maneuver group's Actors")
        for who in ev.actors:
            wp = f"{p}/PrivateAction/{kind.tag}"
            if who == self.ego:
                self._ego_action(kind, wp)
                continue
            events = out.setdefault(who, [])
            t = start.value if start.kind == "time" else None
            if who in self.path_actors:
                self._path_action(kind, who, start, wp)
            elif who in self.oncoming and kind.tag in ("SynchronizeAction", "RoutingAction"):
                self._oncoming_action(kind, who, start, wp, events)
            elif kind.tag == "SynchronizeAction":  # at an intersection (on a straight road its actor has a path)
                self._crossing_sync(kind, who, start, wp)
            elif kind.tag == "RoutingAction" and self.crossing and (fta := kind.child("FollowTrajectoryAction")) is not None:
                self._crossing_trajectory(fta, who, f"{wp}/FollowTrajectoryAction")
            elif kind.tag == "LongitudinalAction":
                self._longitudinal(kind, who, start, t, wp, events)
            elif kind.tag == "LateralAction":
                self._lateral(kind, who, start, t, wp, events)
            elif kind.tag == "AppearanceAction" or kind.tag == "LightStateAction":
                light = kind.child("LightStateAction") if kind.tag == "AppearanceAction" else kind
                self._light(light, who, start, t, wp, events, signals)
            elif kind.tag == "TeleportAction" and t is not None and t <= 1e-9:
                place = self._position(kind, who, wp)
                if place is None:
                    raise fail(kind, wp, "refers to an entity not placed yet")
                place.speed_ms = self.places[who].speed_ms
                self.places[who] = place
            else:
                raise fail(kind, wp, f"{kind.tag} in the story does not map")

    def _deletes(self, action: Node, start: Cond, p: str) -> None:
        """A global action in the story: a ``DeleteEntityAction`` (Euro NCAP's CCCscp removes its parked cars above
        60 km/h, on a ``ParameterCondition``) at the start of the test leaves the entity out of our scenario (the
        description says so); later, or any other global action, does not map."""
        glob = action.child("GlobalAction")
        ea = glob.child("EntityAction") if glob is not None else None
        if ea is None or ea.child("DeleteEntityAction") is None:
            inner = action.children[0].tag if action.children else "nothing"
            raise fail(action, p, f"{inner} in the story does not map")
        who = self._actor(str(ea.attrs.get("entityRef", "")), ea, p)
        if who == self.ego:
            raise fail(ea, p, "deleting the ego does not map")
        if start.kind != "time" or start.value > 1e-9:
            raise fail(ea, p, "an entity deleted during the test does not map (one deleted at the start is left out)")
        self.deleted.add(who)
        self.notes.append(f"{self.ids[who]} is deleted at the start of the test: not in the scenario.")

    def _longitudinal(self, lon: Node, who: str, start: Cond, t: float | None, p: str, events: list[dict]) -> None:
        sa, lda = lon.child("SpeedAction"), lon.child("LongitudinalDistanceAction")
        if sa is not None:
            starts = self._speed_starts(who)
            if len(starts) > 1 and any(c.kind != "time" for c in starts):
                raise fail(sa, p, f"{who!r} has several speed changes, one of them on a condition on the run: their "
                                  "order (and so whether this one brakes or accelerates) depends on the run")
            spec = self._speed_change(sa, who, t, p)
            if spec is None:
                return
            rate, v0, v1 = spec
            kind = "brake" if v1 < v0 else "cross" if self.crossing else "accelerate"
            if math.isinf(rate):
                if self.crossing:
                    raise fail(sa, p, "a step speed change does not map at an intersection (our actors there set "
                                      "off at a finite acceleration: a linear SpeedAction)")
                events.append({"when": self._when(start, who, sa, p), "do": {"set_speed": {"speed_kmh": _r(v1 * KMH_PER_MS)}}})
                return
            if kind == "brake":
                do = {"decel_ms2": _r(rate), "to_speed_kmh": _r(v1 * KMH_PER_MS)}
            elif kind == "cross":  # our intersection actors set off along their path with a cross action
                do = {"accel_ms2": _r(rate), "speed_kmh": _r(v1 * KMH_PER_MS)}
            else:
                do = {"accel_ms2": _r(rate), "to_speed_kmh": _r(v1 * KMH_PER_MS)}
            events.append({"when": self._when(start, who, sa, p), "do": {kind: do}})
            return
        if lda is not None:
            self._distance(lda, who, t, f"{p}/LongitudinalDistanceAction")
            return
        inner = lon.children[0].tag if lon.children else "nothing"
        raise fail(lon, p, f"{inner} does not map (SpeedAction, LongitudinalDistanceAction)")

    def _speed_starts(self, who: str) -> list[Cond]:
        """The starts of every SpeedAction of an actor that can happen."""
        out = []
        for ev in self.events:
            if who in ev.actors and self._changes_speed(ev, who, speed_only=True):
                start = self.start(ev)
                if start != NEVER:
                    out.append(start)
        return out

    def _speed_change(self, sa: Node, who: str, t: float | None, p: str) -> tuple[float, float, float] | None:
        """(rate [m/s²], speed before, target speed) of a story SpeedAction; None when it changes nothing."""
        v0 = self._speed_at(who, t)
        v1 = self._speed_target(sa, who, f"{p}/SpeedAction", v0)
        dyn = sa.child("SpeedActionDynamics")
        if dyn is None:
            raise fail(sa, p, "needs SpeedActionDynamics")
        shape, dim = str(dyn.attrs.get("dynamicsShape", "")), str(dyn.attrs.get("dynamicsDimension", ""))
        if shape == "step":  # at once: our set_speed (along the road) or a step start (a crossing path)
            return None if abs(v1 - v0) < 1e-9 else (math.inf, v0, v1)
        value = self._num(dyn, "value", p)
        if shape != "linear":
            raise fail(dyn, p, f"a {shape} speed change does not map (our actors change speed at a constant rate, "
                               "linear, or at once, step)")
        if abs(v1 - v0) < 1e-9:
            return None
        if dim == "rate":
            rate = value
        elif dim == "time":
            rate = abs(v1 - v0) / value if value > 0 else math.inf
        elif dim == "distance":
            rate = abs(v1 ** 2 - v0 ** 2) / (2 * value) if value > 0 else math.inf
        else:
            raise fail(dyn, p, f"dynamicsDimension {dim!r} does not map")
        if not 0 < rate < math.inf:
            raise fail(dyn, p, f"needs a positive, finite rate (got {rate:g} m/s²)")
        return abs(rate), v0, v1

    def _speed_at(self, who: str, t: float | None) -> float:
        """An actor's speed at time ``t`` (None: at a run-dependent time), from its scripted speed changes."""
        v = self.places[who].speed_ms
        changes = []
        for ev in self.events:
            if who not in ev.actors or not self._changes_speed(ev, who, speed_only=True):
                continue  # (a catalog maneuver of the actor's group may only set variables: Euro NCAP's files)
            if id(ev) in self._busy:
                continue  # an event waiting for this one: it starts later
            s = self.start(ev)
            if s.kind != "time" or (t is not None and s.value >= t - 1e-9):
                continue
            for action in ev.node.all("Action"):
                pa = action.child("PrivateAction")
                lon = pa.child("LongitudinalAction") if pa is not None else None
                sa = lon.child("SpeedAction") if lon is not None else None
                if sa is not None:
                    changes.append((s.value, sa))
        for _time, sa in sorted(changes, key=lambda c: c[0]):
            v = self._speed_target(sa, who, "", v)
        return v

    def _distance(self, lda: Node, who: str, t: float | None, p: str, held: bool = False) -> None:
        """A LongitudinalDistanceAction at the start: re-place the actor at that gap (``held``: a continuous one
        that the actor keeps by driving at its reference's constant speed, :meth:`_keeps_distance`)."""
        if self.crossing:
            raise fail(lda, p, "does not map at an intersection (place the actor by its distance to the centre)")
        if t is None or t > 1e-9 or (self._flag(lda, "continuous", False) and not held):
            raise fail(lda, p, "maps only at the start and not continuous (our actors do not keep distances)")
        if lda.child("DynamicConstraints") is not None:
            raise fail(lda, p, "dynamic constraints do not map (the gap is set at the start)")
        ref = self._actor(str(lda.attrs.get("entityRef", "")), lda, p)
        if "distance" in lda.attrs:
            dist = self._num(lda, "distance", p)
        else:
            dist = self._num(lda, "timeGap", p) * self.places[ref].speed_ms
        rb, ab = self.bodies[ref], self.bodies[who]
        rp, ap = self.places[ref], self.places[who]
        displacement = str(lda.attrs.get("displacement", "trailingReferencedEntity"))
        ahead = (ap.s_m + ab.center_x_m) >= (rp.s_m + rb.center_x_m) if displacement == "any" else \
            displacement == "leadingReferencedEntity"
        sign = 1.0 if ahead else -1.0
        if self._flag(lda, "freespace", False):
            centre = rp.s_m + rb.center_x_m + sign * (abs(dist) + (rb.length_m + ab.length_m) / 2)
        else:
            centre = rp.s_m + sign * abs(dist) + ab.center_x_m
        s = centre - ab.center_x_m
        if not 0 <= s <= self.straight.length_m:
            raise fail(lda, p, f"puts {who!r} off the road (s = {s:g} m)")
        ap.s_m = s

    def _lateral(self, lat: Node, who: str, start: Cond, t: float | None, p: str, events: list[dict]) -> None:
        lca = lat.child("LaneChangeAction")
        if lca is None:
            inner = lat.children[0].tag if lat.children else "nothing"
            raise fail(lat, p, f"{inner} does not map (LaneChangeAction)")
        p = f"{p}/LaneChangeAction"
        if who in self.oncoming:
            raise fail(lca, p, "a LaneChangeAction of an actor coming the other way does not map (its swerve maps "
                               "as a ClothoidSpline FollowTrajectoryAction, as in Euro NCAP's CCFhol)")
        if self.crossing:
            raise fail(lca, p, "lane changes need a straight road (our intersection has one lane each way)")
        if abs(self._num(lca, "targetLaneOffset", p, 0.0)) > 1e-9:
            raise fail(lca, p, "targetLaneOffset does not map (our lane changes end on the lane centre)")
        target = lca.child("LaneChangeTarget")
        tgt = target.children[0] if target is not None and target.children else None
        if tgt is None:
            raise fail(lca, p, "needs a LaneChangeTarget")
        try:
            if tgt.tag == "AbsoluteTargetLane":
                lane = self.straight.our_lane(int(self._num(tgt, "value", p)))
            elif tgt.tag == "RelativeTargetLane":
                ref = self._actor(str(tgt.attrs.get("entityRef", "")), tgt, p)
                lane = self._lane_of(ref, events if ref == who else []) - int(self._num(tgt, "value", p))
                if not 0 <= lane < len(self.straight.right_lanes):
                    raise ValueError(f"the target lane leaves the driving lanes of road {self.straight.road_id}")
            else:
                raise ValueError(f"unknown lane change target {tgt.tag}")
        except ValueError as err:
            raise fail(tgt, p, str(err)) from None
        duration = self._lane_change_duration(lca, who, t, p)
        events.append({"when": self._when(start, who, lca, p),
                       "do": {"change_lane": {"to_lane": lane, "duration_s": _r(duration)}}})

    def _nearest_lane(self, t_m: float) -> tuple[int, float]:
        """The driving lane of either direction whose centre is nearest lateral coordinate ``t`` [m]: (our lane
        index before :attr:`lane_shift` is added, so the other direction's lanes are -1, -2 ... outward, and its
        centre t [m])."""
        road = self.straight
        centres = [road.lane_t_m[lid] for lid in reversed(road.left_lanes)] + \
            [road.lane_center_t(lid) for lid in road.right_lanes]
        k = min(range(len(centres)), key=lambda i: abs(centres[i] - t_m))
        return k - len(road.left_lanes), centres[k]

    def _ego_action(self, kind: Node, p: str) -> None:
        """A story action of the ego: a controller action or its headlights switched on map to nothing; anything
        else is an error (the ego is driven by the testbed)."""
        if kind.tag in ("ControllerAction", "ActivateControllerAction") or self._ego_headlights_on(kind, p):
            return
        raise fail(kind, p, "the ego is driven by the testbed (its driver and the policy under test); a scripted "
                            "ego action does not map")

    def _oncoming_action(self, kind: Node, who: str, start: Cond, p: str, events: list[dict]) -> None:
        """A ``SynchronizeAction`` or a trajectory of an oncoming vehicle (Euro NCAP's CCFhol)."""
        if kind.tag == "SynchronizeAction":
            self._oncoming_sync(kind, who, start, p)
            return
        fta = kind.child("FollowTrajectoryAction")
        if fta is None:
            raise fail(kind, p, f"{kind.children[0].tag if kind.children else 'nothing'} of an oncoming vehicle "
                                "does not map")
        self._oncoming_swerve(fta, who, start, f"{p}/FollowTrajectoryAction", events)

    def _oncoming_sync(self, sync: Node, who: str, start: Cond, p: str) -> None:
        """A ``SynchronizeAction`` of an oncoming vehicle that keeps its speed (Euro NCAP's CCFhol: it reaches its
        target point as the ego reaches its own, then swerves): it starts where that speed brings it there on time
        (moved along its lane, with the actors that keep their distance to it; the description says by how much)."""
        final = sync.child("FinalSpeed")
        absolute = final.child("AbsoluteSpeed") if final is not None else None
        place = self.places[who]
        if start.kind != "time" or start.value > 1e-9 or absolute is None:
            raise fail(sync, p, "an oncoming vehicle's synchronisation maps from the start, with an AbsoluteSpeed")
        v = self._num(absolute, "value", p)
        if abs(v - place.speed_ms) > 1e-6 or v <= 0:
            raise fail(sync, p, f"its final speed {v:g} m/s is not the speed it drives at ({place.speed_ms:g} m/s): "
                                "our oncoming actors keep one speed")
        target = self._target_place(sync.child("TargetPosition"), who, p)
        t_ego = self._sync_arrival_s(sync, p)
        late = (place.s_m - target.s_m) / v - t_ego
        if abs(late) > 1.0:
            raise fail(sync, p, f"it would arrive {late:+.3g} s off the ego; a synchronisation that changes an "
                                "oncoming vehicle's speed by more than a nudge does not map")
        for name in (who, *self.followers.get(who, [])):
            self.places[name].s_m -= late * v
        if abs(late) > 1e-6:
            self.notes.append(f"{self.ids[who]} starts {late * v:.3g} m nearer so that it reaches its synchronisation "
                              f"point with the ego at its speed (the file leaves {late:+.3g} s to the simulator).")

    def _oncoming_swerve(self, fta: Node, who: str, start: Cond, p: str, events: list[dict]) -> None:
        """A ``FollowTrajectoryAction`` of an oncoming vehicle along a ``ClothoidSpline`` that swerves across and
        straightens (Euro NCAP's CCFhol): our ``change_lane`` to the lane where the swerve ends (within
        :data:`SWERVE_TOL_M` of its centre), over the time the swerve takes at the vehicle's speed."""
        spline = _spline(fta)
        timing = fta.child("TimeReference")
        if spline is None or start.kind != "time" or (timing is not None and timing.child("Timing") is not None):
            raise fail(fta, p, "an oncoming vehicle's trajectory maps as a swerve: a ClothoidSpline without vertex "
                               "times, started at a known time")
        segments = self._spline_segments(spline, p)
        while segments and abs(segments[-1][0]) < 1e-12 and abs(segments[-1][1]) < 1e-12:
            segments.pop()  # the straight run after the swerve
        along, left, heading = _clothoid_end(segments)
        if not segments or abs(heading) > 0.01:
            raise fail(spline, p, "the clothoids must swerve and end along the road again")
        place = self.places[who]
        t_end = place.t_m - left  # its left is the road's right: it faces the other way
        lane, centre = self._nearest_lane(t_end)
        if abs(centre - t_end) > SWERVE_TOL_M:
            raise fail(spline, p, f"the swerve ends {abs(centre - t_end):.3g} m off a lane centre; our lane changes "
                                  "end on one")
        v = self._speed_at(who, start.value)
        events.append({"when": self._when(start, who, fta, p),
                       "do": {"change_lane": {"to_lane": lane, "duration_s": _r(along / v)}}})
        self.notes.append(f"{self.ids[who]} swerves {abs(left):.3g} m across over {along:.3g} m on clothoids: our "
                          f"lane change over {along / v:.3g} s, ending on the lane centre {abs(centre - t_end):.2g} m "
                          "from where the file's ends.")

    def _spline_segments(self, spline: Node, p: str) -> list[tuple[float, float, float]]:
        """``(curvature at start, at end [1/m], length [m])`` of a ``ClothoidSpline``'s segments, in order."""
        return [(self._num(g, "curvatureStart", p), self._num(g, "curvatureEnd", p), self._num(g, "length", p))
                for g in spline.all("ClothoidSplineSegment")]

    def _ego_turn(self, fta: Node, p: str) -> Place:
        """The ego set on a ``ClothoidSpline`` that turns at the X-intersection (Euro NCAP's CCFtap, CMFtap): a straight
        first segment from its ``PositionStart`` on the ego's approach lane, on which ``initialDistanceOffset``
        places the ego, then the turn. Its shape becomes our ``ego.turn_shape`` (from where the first segment ends,
        the body's centre ahead of the reference point as the file's bounding box has it) and its direction our
        ``ego.turn``; the place where it starts is returned."""
        spline = _spline(fta)
        timing = fta.child("TimeReference")
        if spline is None or (timing is not None and timing.child("Timing") is not None):
            raise fail(fta, p, "an ego that Init sets on a turning trajectory maps on a ClothoidSpline without vertex "
                               "times (Euro NCAP's turning tests: CCFtap, CMFtap)")
        segments = self._spline_segments(spline, p)
        first = spline.child("ClothoidSplineSegment")
        start = first.child("PositionStart") if first is not None else None
        if start is None or not start.children or len(segments) < 2 or any(abs(k) > 1e-12 for k in segments[0][:2]):
            raise fail(spline, p, "the ego's turning spline must begin with a straight segment from a PositionStart "
                                  "on its approach lane")
        xy, heading = self._world_pose(start.children[0], f"{p}/ClothoidSplineSegment[0]/PositionStart")
        offset, straight = self._num(fta, "initialDistanceOffset", p, 0.0), segments[0][2]
        if not 0.0 <= offset <= straight:
            raise fail(fta, p, f"initialDistanceOffset {offset:g} m must place the ego on the spline's first, straight "
                               f"segment (0..{straight:g} m)")
        c, n = math.cos(heading), math.sin(heading)
        place = self._approach_at((xy[0] + offset * c, xy[1] + offset * n), fta, p)
        if abs(math.remainder(heading - self._way_in_rad(place.road_id), math.tau)) > 1e-3:
            raise fail(spline, p, "the ego's turning spline must start heading in along its approach lane")
        turned = sum((k0 + k1) / 2.0 * length for k0, k1, length in segments)
        if abs(turned) < math.radians(45.0):
            raise fail(spline, p, f"the ego's spline turns {math.degrees(turned):.3g} deg; a turn at our intersection "
                                  "turns left or right")
        begin = (xy[0] + straight * c, xy[1] + straight * n)
        self.turns[self.ego] = "left" if turned > 0 else "right"
        self.ego_shape = {"start_m": _r(-self._arm_frame(place.road_id, begin)[0]),
                          "reference_m": _r(self.bodies[self.ego].center_x_m),
                          "segments": [{"curvature_start_1pm": _r(k0, 9), "curvature_end_1pm": _r(k1, 9),
                                        "length_m": _r(length)} for k0, k1, length in segments[1:]]}
        self.ego_path_s0 = offset
        self._conflict_frame(xy, heading, segments, spline, p)
        return place

    def _conflict_frame(self, xy: tuple[float, float], heading: float, segments: list[tuple[float, float, float]],
                        spline: Node, p: str) -> None:
        """Beside an ego on a turning spline (from ``xy``, ``heading``), the pose of its reference point at the
        ``TargetPositionMaster`` of the synchronisation of a road user crossing its way (Euro NCAP's CPTA): the frame
        in which that road user's path is mapped (:attr:`frame`); nothing without one."""
        for ev in self.events:
            if not any(a in self.path_actors for a in ev.actors):
                continue
            for action in ev.node.all("Action"):
                private = action.child("PrivateAction")
                sync = private.child("SynchronizeAction") if private is not None else None
                master = sync.child("TargetPositionMaster") if sync is not None else None
                pos = master.children[0] if master is not None and master.children else None
                if pos is None:
                    continue
                if pos.tag != "TrajectoryPosition":
                    raise fail(pos, ev.path, "beside an ego on a turning spline, TargetPositionMaster maps as a "
                                             "TrajectoryPosition on that spline")
                left = self._num(pos, "s", ev.path)
                upto: list[tuple[float, float, float]] = []
                for k0, k1, length in segments:
                    if left <= 0.0:
                        break
                    part = min(length, left)
                    upto.append((k0, k0 + (k1 - k0) * part / length, part))
                    left -= part
                if left > 1e-6:
                    raise fail(spline, p, "the synchronisation point lies past the end of the ego's spline")
                self.frame = clothoid_points(xy[0], xy[1], heading, upto, 0.01)[-1]
                self.frame_path_m = self._num(pos, "s", ev.path) - self.ego_path_s0
                return

    def _master_path_m(self, sync: Node, p: str) -> float:
        """How far along its turning spline the ego drives from its start to a synchronisation's
        ``TargetPositionMaster`` (a ``TrajectoryPosition`` on that spline) [m]."""
        master = sync.child("TargetPositionMaster")
        pos = master.children[0] if master is not None and master.children else None
        if pos is None or pos.tag != "TrajectoryPosition":
            raise fail(sync, p, "beside an ego on a turning spline, TargetPositionMaster maps as a TrajectoryPosition "
                                "on that spline")
        along = self._num(pos, "s", f"{p}/TargetPositionMaster/TrajectoryPosition") - self.ego_path_s0
        if along <= 0.0:
            raise fail(pos, p, "the ego must drive towards TargetPositionMaster (ahead of it on its spline)")
        return along

    def _ego_headlights_on(self, kind: Node, p: str) -> bool:
        """Whether a story action of the ego switches its low or high beams on (Euro NCAP's night tests): our
        camera lights the road with the ego's headlights from dusk on, so it maps to nothing (noted); at day they
        add nothing to our frames."""
        light = kind.child("LightStateAction") if kind.tag == "AppearanceAction" else None
        state = light.child("LightState") if light is not None else None
        if state is None or _light_type(kind) not in ("lowBeam", "highBeam"):
            return False
        if str(state.attrs.get("mode", "")) != "on":
            raise fail(state, p, "switching the ego's headlights off does not map (ours are on from dusk)")
        note = ("The ego's headlights are the camera's own: on from dusk (conditions.lighting "
                f"{self.conditions.get('lighting', 'day')}).")
        if note not in self.notes:
            self.notes.append(note)
        return True

    def _lane_of(self, who: str, events: list[dict]) -> int:
        lane = self.straight.our_lane(self.places[who].lane_id)
        for e in events:
            if "change_lane" in e["do"]:
                lane = e["do"]["change_lane"]["to_lane"]
        return lane

    def _lane_change_duration(self, lca: Node, who: str, t: float | None, p: str) -> float:
        dyn = lca.child("LaneChangeActionDynamics")
        if dyn is None:
            raise fail(lca, p, "needs LaneChangeActionDynamics")
        if dyn.attrs.get("dynamicsShape") == "step":
            raise fail(dyn, p, "a step lane change (a jump) does not map")
        dim, value = str(dyn.attrs.get("dynamicsDimension", "")), self._num(dyn, "value", p)
        if dim == "time":
            return value
        if dim == "distance":
            v = self._speed_at(who, t)
            if v <= 0:
                raise fail(dyn, p, "a lane change over a distance needs a moving actor")
            return value / v
        raise fail(dyn, p, f"dynamicsDimension {dim!r} does not map (time, distance)")

    def _light(self, light: Node | None, who: str, start: Cond, t: float | None, p: str, events: list[dict],
               signals: dict[str, tuple[dict, float | None]]) -> None:
        if light is None:
            raise fail(Node("AppearanceAction"), p, "only a LightStateAction maps")
        lt, state = light.child("LightType"), light.child("LightState")
        vl = lt.child("VehicleLight") if lt is not None else None
        if vl is None or state is None:
            raise fail(light, p, "needs LightType/VehicleLight and LightState")
        kind, mode = str(vl.attrs.get("vehicleLightType", "")), str(state.attrs.get("mode", ""))
        sides = {"indicatorLeft": "left", "indicatorRight": "right", "warningLights": "hazard"}
        if kind not in sides:
            raise fail(vl, p, f"{kind} does not map (indicators, warning lights; "
                              "brake lamps follow the actor's braking)")
        if mode in ("on", "flashing"):
            event = {"when": self._when(start, who, light, p), "do": {"signal": {"side": sides[kind]}}}
            events.append(event)
            signals[who] = (event, t)
            return
        if mode == "off":
            t_on = signals[who][1] if who in signals else None
            if t_on is None or t is None:
                raise fail(light, p, "switching an indicator off maps only after a timed switch-on")
            event = signals.pop(who)[0]
            event["do"]["signal"]["duration_s"] = _r(t - t_on)
            return
        raise fail(state, p, f"light mode {mode!r} does not map")

    # ------------------------------------------------------------------------------- road users on a path

    def _path_actor_names(self) -> set[str]:
        """Entities moved by a ``FollowTrajectoryAction`` or a ``SynchronizeAction`` on a straight road, and road
        users (pedestrians, cyclists) so moved at an intersection: our path actors (at an intersection a car keeps
        its approach: :meth:`_approach_sync`, :meth:`_crossing_trajectory`)."""
        names: set[str] = set(self._init_trajectories()) if not self.crossing else set()
        for ev in self.events:
            for action in ev.node.all("Action"):
                pa = action.child("PrivateAction")
                routing = pa.child("RoutingAction") if pa is not None else None
                if pa is None or (pa.child("SynchronizeAction") is None and (
                        routing is None or routing.child("FollowTrajectoryAction") is None)):
                    continue
                if not self.crossing:
                    names.update(a for a in ev.actors if a != self.ego and not self._starts_against_road(a))
                else:
                    names.update(a for a in ev.actors if a in self.bodies and self.bodies[a].type in VRU_BODIES)
        return names

    def _parked_names(self) -> set[str]:
        """The cars and trucks that nothing moves: no SpeedAction or RoutingAction in Init, no private action in the
        story (:attr:`parked`)."""
        acting = {a for ev in self.events for a in ev.actors}
        moved = {name for name, pa, _p in self._init_private_actions()
                 if pa.child("RoutingAction") is not None or (
                     (lon := pa.child("LongitudinalAction")) is not None and lon.child("SpeedAction") is not None)}
        return {name for name, body in self.bodies.items()
                if name != self.ego and body.type in ("car", "truck") and name not in acting | moved}

    def _starts_against_road(self, name: str) -> bool:
        """Whether Init teleports a vehicle heading against the road (relative ``h = pi``: Euro NCAP's head-on
        targets); such a vehicle is our oncoming actor, never a crossing path, whatever its story does."""
        if name not in self.bodies or self.bodies[name].type in VRU_BODIES:
            return False
        for who, pa, p in self._init_private_actions():
            tp = pa.child("TeleportAction") if who == name else None
            pos = tp.child("Position") if tp is not None else None
            inner = pos.children[0] if pos is not None and pos.children else None
            orient = inner.child("Orientation") if inner is not None else None
            if orient is not None and orient.attrs.get("type", "relative") == "relative":
                return abs(_off_road_rad(self._num(orient, "h", p, 0.0)) - math.pi) <= 1e-6
        return False

    def _init_private_actions(self) -> Iterator[tuple[str, Node, str]]:
        """Every ``PrivateAction`` of Init: (entity name, the action, its element path), in file order."""
        init = self.storyboard.child("Init")
        actions = init.child("Actions") if init is not None else None
        for node in actions.all("Private") if actions is not None else []:
            for k, pa in enumerate(node.all("PrivateAction")):
                yield str(node.attrs.get("entityRef", "")), pa, f"Storyboard/Init/Actions/{node.label}/PrivateAction[{k}]"

    def _init_trajectories(self) -> dict[str, tuple[Node, str]]:
        """Entities that Init moves with a ``FollowTrajectoryAction`` (Euro NCAP's VRU files place the road user
        that way, without a TeleportAction): name → (the action, its element path)."""
        out: dict[str, tuple[Node, str]] = {}
        for name, pa, p in self._init_private_actions():
            routing = pa.child("RoutingAction")
            fta = routing.child("FollowTrajectoryAction") if routing is not None else None
            if fta is not None and name != self.ego:
                out[name] = (fta, f"{p}/RoutingAction/FollowTrajectoryAction")
        return out

    def _path_action(self, kind: Node, who: str, start: Cond, p: str) -> None:
        """Record a story action of a road user on a path (its path and timing are mapped with its entry)."""
        rec = self.vru[who]
        if start.kind != "time":
            raise fail(kind, p, "an action of a road user on a path must start at a known time (our path starts "
                                "with the episode, or after a delay)")
        if kind.tag == "SynchronizeAction":
            if "sync" in rec:
                raise fail(kind, p, f"a second SynchronizeAction of {who!r} does not map")
            rec["sync"] = (kind, p, start.value)
            return
        fta = kind.child("FollowTrajectoryAction") if kind.tag == "RoutingAction" else None
        if fta is not None:
            if "traj" in rec:
                raise fail(fta, p, f"a second FollowTrajectoryAction of {who!r} does not map (one straight path)")
            rec["traj"] = (fta, f"{p}/FollowTrajectoryAction", start.value)
            return
        sa = kind.child("SpeedAction") if kind.tag == "LongitudinalAction" else None
        if sa is not None:
            rec["speeds"].append((sa, f"{p}/SpeedAction", start.value))
            rec["lon"].append((kind, start, p))
            return
        raise fail(kind, p, f"{kind.tag} does not map for a road user on a straight path (FollowTrajectoryAction, "
                            "SynchronizeAction, SpeedAction)")

    def _target_place(self, node: Node | None, name: str, p: str) -> Place:
        """The place of a ``TargetPosition`` / ``TargetPositionMaster`` (a position's container)."""
        if node is None or not node.children:
            raise fail(node or Node("SynchronizeAction"), p, "needs TargetPositionMaster and TargetPosition")
        wrapper = Node("Target", children=(Node("Position", children=node.children, line=node.line, file=node.file),),
                       line=node.line, file=node.file)
        place = self._position(wrapper, name, f"{p}/{node.tag}")
        if place is None:
            raise fail(node, f"{p}/{node.tag}", "refers to an entity not placed yet")
        return place

    def _sync_arrival_s(self, sync: Node, p: str) -> float:
        """When a synchronised entity reaches its target [s]: when the cruising ego's reference point reaches
        ``TargetPositionMaster``."""
        master = self._actor(str(sync.attrs.get("masterEntityRef", "")), sync, p)
        if master != self.ego:
            raise fail(sync, p, f"the master {master!r} is not the ego; only a synchronisation to the ego maps")
        ep = self.places[self.ego]
        if self.ego_shape is not None:
            if ep.speed_ms <= 0:
                raise fail(sync, p, "the ego must drive towards TargetPositionMaster (at a speed > 0)")
            return self._master_path_m(sync, p) / ep.speed_ms
        if self.crossing:
            start = self._ego_frame(self._place_xy(self.ego))[0]
            to = self._ego_frame(self._junction_xy(sync.child("TargetPositionMaster"), f"{p}/TargetPositionMaster"))[0]
        else:
            start, to = ep.s_m, self._target_place(sync.child("TargetPositionMaster"), self.ego, p).s_m
        if ep.speed_ms <= 0 or to <= start:
            raise fail(sync, p, "the ego must drive towards TargetPositionMaster (ahead of it, at a speed > 0)")
        return (to - start) / ep.speed_ms

    # ----------------------------------------------------------------- a synchronised car at an intersection

    def _crossing_sync(self, sync: Node, who: str, start: Cond, p: str) -> None:
        """Record the SynchronizeAction of an intersection actor (mapped with its entry, :meth:`_approach_sync`)."""
        if start.kind != "time" or (start.value > 1e-9 and self.places[who].speed_ms > 0):
            raise fail(sync, p, "a SynchronizeAction at an intersection maps from the start of the episode, or later "
                                "for a car standing until then (our synchronised actors hold one speed from the start)")
        if who in self.syncs:
            raise fail(sync, p, f"a second SynchronizeAction of {who!r} does not map")
        self.syncs[who] = (sync, p)
        self.sync_starts[who] = start.value

    def _crossing_trajectory(self, fta: Node, who: str, p: str, offset_ok: bool = False) -> None:
        """A ``FollowTrajectoryAction`` at the X-intersection: a polyline straight on along the car's own lane (the
        way our car crosses anyway) maps to nothing more; a turn, a timed or a closed trajectory does not map
        (``offset_ok``: an Init trajectory whose ``initialDistanceOffset`` placed the car)."""
        line = self._polyline(fta, p, offset_ok)
        timing = fta.child("TimeReference")
        if timing is not None and timing.child("Timing") is not None:
            raise fail(timing, f"{p}/TimeReference", "vertex times at an intersection do not map (the car's speed or "
                                                      "its SynchronizeAction times it)")
        rid = self.places[who].road_id
        along0, right0 = self._arm_frame(rid, self._place_xy(who))
        last = -math.inf
        for k, vertex in enumerate(line.all("Vertex")):
            vp = f"{p}/Trajectory/Shape/Polyline/Vertex[{k}]"
            along, right = self._arm_frame(rid, self._junction_xy(vertex.child("Position"), f"{vp}/Position"))
            along, off = along - along0, right - right0
            if abs(off) > ON_PATH_TOL_M or along < last - 1e-9:
                raise fail(vertex, vp, f"lies {abs(off):.3g} m off the lane of {who!r} straight on (or runs back); "
                                       "a turning trajectory at an intersection does not map (a route sets the turn)")
            last = along
        if self.turns.get(who, "straight") != "straight":
            raise fail(fta, p, f"{who!r} turns {self.turns[who]} on its route but its trajectory runs straight on")

    def _junction_xy(self, node: Node | None, p: str) -> tuple[float, float]:
        """World coordinates [m] of a position's container at the X-intersection (a ``TargetPosition``, a vertex's
        ``Position``): :meth:`_world_pose`."""
        pos = node.children[0] if node is not None and node.children else None
        if node is None or pos is None:
            raise fail(node or Node("SynchronizeAction"), p, "needs a position (TargetPositionMaster and TargetPosition)")
        return self._world_pose(pos, f"{p}/{pos.tag}")[0]

    def _trajectory_xy(self, node: Node, pp: str) -> tuple[float, float]:
        """World coordinates [m] of a ``TrajectoryPosition`` at the X-intersection: ``s`` along its polyline from the
        first vertex, ``t`` to the left of it."""
        line = self._position_polyline(node, pp)
        points = [self._junction_xy(v.child("Position"), f"{pp}/TrajectoryRef/Trajectory/Shape/Polyline/Vertex[{k}]/"
                                                         "Position") for k, v in enumerate(line.all("Vertex"))]
        s, t = self._num(node, "s", pp), self._num(node, "t", pp, 0.0)
        xy = _along_polyline(points, s, t)
        if xy is None:
            raise fail(node, pp, f"s = {s:g} m lies off its trajectory")
        return xy

    def _place_xy(self, name: str) -> tuple[float, float]:
        """World coordinates [m] of an entity's reference point where Init places it (on an approach lane)."""
        place = self.places[name]
        return self.crossroad.point_xy(place.road_id, place.lane_id, place.s_m)

    def _arm_frame(self, road_id: str, xy: tuple[float, float]) -> tuple[float, float]:
        """A world point [m] in the frame of an approach: from the intersection centre, along the way in (negative
        out on the arm) and to its right [m]."""
        road = self.crossroad
        out = road.arm(road_id).outward
        px, py = xy[0] - road.centre_xy[0], xy[1] - road.centre_xy[1]
        return -(px * out[0] + py * out[1]), -(px * out[1] - py * out[0])

    def _ego_frame(self, xy: tuple[float, float]) -> tuple[float, float]:
        """A world point [m] in the ego's frame (:meth:`_arm_frame` of its approach; the frame of
        :func:`envs.sync.approach_distance_m`); beside an ego on a turning spline, the frame of its pose at the
        synchronisation point of the road user crossing its way (:attr:`frame`): along that heading, to its right."""
        if self.frame is None:
            return self._arm_frame(self.places[self.ego].road_id, xy)
        fx, fy, fh = self.frame
        dx, dy = xy[0] - fx, xy[1] - fy
        return dx * math.cos(fh) + dy * math.sin(fh), dx * math.sin(fh) - dy * math.cos(fh)

    def _frame_heading(self) -> float:
        """The heading [rad, file's world frame] of the s axis of :meth:`_ego_frame`."""
        return self._way_in_rad(self.places[self.ego].road_id) if self.frame is None else self.frame[2]

    def _approach_sync(self, name: str, side: str, events: list[dict], entry: dict[str, Any]) -> None:
        """Map the SynchronizeAction of a car crossing straight from the left or the right onto our ``sync``
        (:class:`envs.scenario.ApproachSync`), in place of ``entry``'s ``distance_m`` and ``speed_kmh``.

        The file: the car's reference point reaches ``TargetPosition`` when the cruising ego's reaches
        ``TargetPositionMaster``, at ``FinalSpeed``. From there, both at constant speed, the ego's front reaches the
        car's near side (the file's boxes) a time ``τ`` later, when the car's centre lies ``l`` right of the ego's
        centreline: the impact location (:func:`envs.sync.impact_pct_of`, at our ego's width). One outside the
        ego's width is a car that crosses before (or after) it: impact location 50 % and ``lead_s`` = the time it
        reaches the centreline before the ego's front reaches its path.
        """
        sync, p = self.syncs[name]
        if side not in APPROACH_SIDE or entry["turn"] != "straight":
            where = "ahead (oncoming)" if side == "oncoming" else f"the {side}"
            raise fail(sync, p, f"{name!r} comes from {where} and turns {entry['turn']}; a synchronised car at an "
                                "intersection maps crossing straight from the left or the right (a turn across "
                                "an oncoming car, CCFtap, maps placed by its distance)")
        if any(k in e["do"] for e in events for k in ("brake", "cross", "accelerate")):
            raise fail(sync, p, f"{name!r} also changes speed in the story; a synchronised car at an intersection "
                                "maps holding its FinalSpeed (a start from a standstill does not map)")
        v = self._final_speed(sync, p)[1]
        arrival = self._sync_arrival_s(sync, p)
        body, eb, road = self.bodies[name], self.bodies[self.ego], self.crossroad
        heading = road.arm(self.places[name].road_id).outward
        hx, hy = -heading[0], -heading[1]  # straight across: it keeps the heading of its way in

        def centre(xy: tuple[float, float]) -> tuple[float, float]:
            return self._ego_frame((xy[0] + body.center_x_m * hx - body.center_y_m * hy,
                                    xy[1] + body.center_x_m * hy + body.center_y_m * hx))

        sign = 1.0 if side == "left" else -1.0  # from the left it drives to the ego's right (+)
        x_t, y_t = centre(self._junction_xy(sync.child("TargetPosition"), f"{p}/TargetPosition"))
        lane_x = -sign * road.lane_width_m / 2.0
        if abs(x_t - lane_x) > ON_PATH_TOL_M:
            raise fail(sync, f"{p}/TargetPosition", f"lies {abs(x_t - lane_x):.3g} m off the path of {name!r} "
                                                    f"across the ego's way (its lane from the {side})")
        master_x = self._ego_frame(self._junction_xy(sync.child("TargetPositionMaster"),
                                                     f"{p}/TargetPositionMaster"))[0]
        v_e = self.places[self.ego].speed_ms
        ego_y = self._ego_frame(self._place_xy(self.ego))[1]
        tau = (x_t - body.width_m / 2.0 - (master_x + eb.center_x_m + eb.length_m / 2.0)) / v_e
        lateral = y_t + sign * v * tau - (ego_y + eb.center_y_m)
        pct = impact_pct_of(lateral, DIMENSIONS[eb.type].width_m, APPROACH_SIDE[side])
        if -1e-9 <= pct <= 100.0 + 1e-9:
            out: dict[str, float] = {"impact_pct": _r(min(max(pct, 0.0), 100.0))}
        else:
            lead = sign * lateral / v
            if abs(lead) > 30.0:
                raise fail(sync, p, f"{name!r} crosses the ego's path {lead:.4g} s before the ego reaches it; our "
                                    "synchronised actors take -30..30 s")
            out = {"impact_pct": 50.0, "lead_s": _r(lead)}
        v0, y0 = self.places[name].speed_ms, centre(self._place_xy(name))[1]
        if abs(v0 - v) > 1e-6 or abs(y0 + sign * v * arrival - y_t) > ON_PATH_TOL_M:
            self.notes.append(f"{self.ids[name]} holds its synchronisation's final speed, {v * KMH_PER_MS:.4g} km/h, "
                              f"from the start, placed where it meets the ego as the file's SynchronizeAction makes "
                              f"it (the file starts it {entry['distance_m']:g} m from the centre at "
                              f"{v0 * KMH_PER_MS:.4g} km/h and leaves the speed profile to the simulator).")
        del entry["distance_m"]
        entry["speed_kmh"] = _r(v * KMH_PER_MS)
        entry["sync"] = out

    def _polyline(self, fta: Node, p: str, offset_ok: bool = False) -> Node:
        """The ``Polyline`` of a FollowTrajectoryAction (its Trajectory or TrajectoryRef): open, followed from where
        the entity stands (``offset_ok``: or from its ``initialDistanceOffset``, which placed it); anything else is
        one error line."""
        ref = fta.child("TrajectoryRef")
        traj = fta.child("Trajectory") or (ref.child("Trajectory") if ref is not None else None)
        if traj is None:
            raise fail(fta, p, "needs a Trajectory (or a TrajectoryRef / CatalogReference to one)")
        if self._flag(traj, "closed", False):
            raise fail(traj, f"{p}/Trajectory", "a closed trajectory does not map (our road users cross once)")
        if abs(self._num(fta, "initialDistanceOffset", p, 0.0)) > 1e-9 and not offset_ok:
            raise fail(fta, p, "initialDistanceOffset does not map (the trajectory starts where the entity stands)")
        shape = traj.child("Shape")
        inner = shape.children[0] if shape is not None and shape.children else None
        if inner is None or inner.tag != "Polyline":
            what = inner.tag if inner is not None else "an empty Shape"
            raise fail(inner or traj, f"{p}/Trajectory/Shape", f"a {what} trajectory does not map (a straight Polyline)")
        return inner

    def _trajectory(self, fta: Node, who: str, p: str) -> tuple[Line, float | None]:
        """The straight line of a FollowTrajectoryAction's polyline (reference points) and its speed from vertex
        times (None without a ``Timing``)."""
        inner = self._polyline(fta, p)
        sp = f"{p}/Trajectory/Shape"
        points, times = [], []
        for k, vertex in enumerate(inner.all("Vertex")):
            vp = f"{sp}/Polyline/Vertex[{k}]"
            place = self._position(vertex, who, vp)
            if place is None:
                raise fail(vertex, vp, "refers to an entity not placed yet")
            points.append((place.s_m, place.t_m))
            times.append(self._num(vertex, "time", vp, math.nan))
        try:
            line = polyline(points)
            timing = fta.child("TimeReference")
            clock = timing.child("Timing") if timing is not None else None
            speed = None
            if clock is not None:
                if any(math.isnan(x) for x in times):
                    raise ValueError("a Timing needs a time on every vertex")
                scale, offset = self._num(clock, "scale", p, 1.0), self._num(clock, "offset", p, 0.0)
                sim = [offset + scale * x for x in times]
                if abs(sim[0]) > 1e-6:
                    raise ValueError(f"it passes its first vertex at {sim[0]:g} s; our path actors move from the start")
                speed = timed_speed_ms(points, sim)
        except ValueError as err:
            raise fail(inner, sp, str(err)) from None
        start = self.places[who]
        if math.hypot(points[0][0] - start.s_m, points[0][1] - start.t_m) > 0.01:
            raise fail(inner, sp, "the trajectory must start where the entity stands (its Init position)")
        return line, speed

    def _path_entry(self, name: str, body: Body, eb: Body, events: list[dict]) -> tuple[dict, PathGeom]:  # noqa: C901 - one check per mapping rule
        """Our entry of a road user on a straight path: angle, side and impact location from its line, speed and
        timing from its SynchronizeAction, vertex times or SpeedAction (see the module docs)."""
        rec, place, ep = self.vru[name], self.places[name], self._ego_line()
        sync, traj = rec.get("sync"), rec.get("traj")
        first = traj if traj is not None else sync
        assert first is not None  # a path actor has a trajectory or a synchronisation (_path_actor_names)
        node, p = first[0], first[1]
        v_e = ep.speed_ms
        if v_e <= 0:
            raise fail(node, p, "a crossing path needs a moving ego (it is synchronised with the ego's speed)")
        tspeed = None
        if traj is not None:
            line, tspeed = self._trajectory(traj[0], name, traj[1])
            if traj[2] > 1e-9:
                raise fail(node, p, "the trajectory must be followed from the start (our path actors start with the "
                                    "episode; a later start is a SpeedAction from a standstill)")
        target = self._target_place(sync[0].child("TargetPosition"), name, sync[1]) if sync is not None else None
        on_route = traj is None and name in self.routes  # it rides (walks) its route; the target is a distance on it
        if on_route:
            phi = self.routes[name] - self._frame_heading()
            line = Line(place.s_m, place.t_m, math.cos(phi), math.sin(phi))
        elif traj is None:
            assert target is not None  # a path actor has a trajectory or a synchronisation
            try:
                line = polyline([(place.s_m, place.t_m), (target.s_m, target.t_m)])
            except ValueError as err:
                raise fail(node, p, f"TargetPosition: {err}") from None
        h = math.atan2(line.dt, line.ds)
        dcs = body.center_x_m * math.cos(h) - body.center_y_m * math.sin(h)
        dct = body.center_x_m * math.sin(h) + body.center_y_m * math.cos(h)
        line = Line(place.s_m + dcs, place.t_m + dct, line.ds, line.dt)  # the line of its centre, from its start
        if self.ego_shape is not None and self.frame is None:
            raise fail(node, p, "a road user crossing beside an ego on a turning spline maps synchronised to it (a "
                                "TargetPositionMaster on the spline: where it crosses)")
        if not MIN_ANGLE_DEG <= line.angle_deg <= MAX_ANGLE_DEG:
            raise fail(node, p, f"the path runs at {line.angle_deg:.4g} deg to the road; a crossing path takes "
                                f"{MIN_ANGLE_DEG:g}..{MAX_ANGLE_DEG:g} deg (one within {ALONG_TOL_DEG:g} deg of the road's "
                                "direction is a road user along its lane)")
        ego_t = ep.t_m + eb.center_y_m
        if target is not None and sync is not None:
            c = (target.s_m + dcs, target.t_m + dct)
            if on_route:  # a position on its route: how far along it, wherever across the road the file puts it
                c = line.at(line.along_m(*c))
            if line.off_m(*c) > ON_PATH_TOL_M:
                raise fail(sync[0], sync[1], f"TargetPosition lies {line.off_m(*c):.3g} m off the entity's path")
            u = line.along_m(*c)
        else:
            u = (ego_t - line.t_m) / line.dt
            c = line.at(u)
        if not 0.0 < u <= 100.0:
            raise fail(node, p, f"the conflict point lies {u:.4g} m along the path from the start; our paths start "
                                "0..100 m before it")
        ego_w = DIMENSIONS[eb.type].width_m
        lateral = -(c[1] - ego_t)
        pct = impact_pct_of(lateral, ego_w, line.side)
        edge_pct = EDGE_TOL_M / ego_w * 100.0
        if -edge_pct <= pct < 0.0 or 100.0 < pct <= 100.0 + edge_pct:
            note = (f"{self.ids[name]} meets the ego {lateral:+.3g} m from its centreline, at the corner of the file's "
                    f"wider body: our {ego_w:g} m wide ego's corner (an impact location of {min(max(pct, 0.0), 100.0):g} %).")
            if note not in self.notes:
                self.notes.append(note)
            pct = min(max(pct, 0.0), 100.0)
        if not -1e-9 <= pct <= 100.0 + 1e-9:
            raise fail(node, p, f"the path meets the ego's path {lateral:+.3g} m from its centreline, outside its "
                                f"{ego_w:g} m width (an impact location is 0..100 %)")
        half = half_extent_m(body.length_m, body.width_m, h)[0]
        ego_s = (c[0] - half - (ep.s_m + eb.center_x_m + eb.length_m / 2)) / v_e
        if ego_s <= 0:
            raise fail(node, p, "the ego's front is past the conflict point at the start")
        accel: float | None = None
        delay = 0.0
        if sync is not None:
            final = sync[0].child("FinalSpeed")
            absolute = final.child("AbsoluteSpeed") if final is not None else None
            if absolute is None:
                raise fail(sync[0], sync[1], "needs FinalSpeed/AbsoluteSpeed, the speed it crosses at "
                                             "(RelativeSpeedToMaster does not map)")
            v = self._num(absolute, "value", sync[1])
            standing_steady = place.speed_ms <= 1e-9 and self._steady_m(absolute, v, sync[1]) is not None
            if (sync[2] > 1e-9 and not standing_steady) or tspeed is not None or v <= 0:
                raise fail(sync[0], sync[1], "maps from the start of the episode (later only for a road user standing "
                                             "until then with a steady state), at a final speed > 0, on a trajectory "
                                             "without vertex times")
            for sa, sp, _t in rec["speeds"]:
                if abs(self._speed_target(sa, name, sp, v) - v) > 1e-6:
                    raise fail(sa, sp, "a SpeedAction to another speed than the synchronisation's final speed "
                                       "does not map")
            conflict_s = self._sync_arrival_s(sync[0], sync[1])
            v0 = place.speed_ms
            steady = self._steady_m(absolute, v, sync[1])
            if abs(v0 - v) < 1e-6 and abs(u / v - conflict_s) <= 1e-3:
                conflict_s = u / v
            elif v0 <= 1e-9 and steady is not None:
                # Euro NCAP: it accelerates over the rest of its way (u - steady) and holds v for the last `steady`
                # metres; it stands until then
                if not 0.0 <= steady < u:
                    raise fail(absolute, sync[1], f"its steady state starts {steady:g} m before the target, "
                                                  f"outside its {u:.4g} m path")
                profile = stand_accelerate_hold(u, v, steady, conflict_s, sync[2])
                accel, delay = profile.accel_ms2, profile.delay_s
                conflict_s += profile.late_s
                self._profile_note(name, profile, steady)
            elif v0 <= 1e-9:
                try:
                    accel = sync_accel_ms2(u, v, conflict_s)
                except ValueError as err:
                    raise fail(sync[0], sync[1], str(err)) from None
                note = (f"{self.ids[name]} reaches its synchronisation target from a standstill at a constant "
                        f"{accel:.3g} m/s2 (the file leaves the profile to the simulator).")
                if note not in self.notes:  # the duration and the stop trigger map the path too
                    self.notes.append(note)
            else:
                raise fail(sync[0], sync[1], f"it starts at {v0:g} m/s and must arrive at {v:g} m/s after "
                                             f"{conflict_s:.4g} s: a moving start that is not already in sync "
                                             "does not map")
        elif tspeed is not None:
            if rec["speeds"]:
                sa, sp, _t = rec["speeds"][0]
                raise fail(sa, sp, "a SpeedAction beside a timed trajectory does not map")
            v, conflict_s = tspeed, u / tspeed
        else:
            speeds, v0 = rec["speeds"], place.speed_ms
            if not speeds and v0 > 0:
                v, conflict_s = v0, u / v0
            elif len(speeds) == 1 and v0 <= 1e-9:
                sa, sp, t0 = speeds[0]
                spec = self._speed_change(sa, name, t0, sp)
                if spec is None:
                    raise fail(sa, sp, "it never moves")
                accel, v, delay = (None if math.isinf(spec[0]) else spec[0]), spec[2], t0
                conflict_s = delay + travel_time_s(u, v, accel)
            else:
                raise fail(node, p, "its speed does not map: a straight path is crossed at one speed, from the start "
                                    "or after one SpeedAction from a standstill")
        lead = ego_s - conflict_s
        if abs(lead) > 30.0:
            raise fail(node, p, f"it reaches the conflict point {lead:.4g} s before the ego; our paths take -30..30 s")
        path: dict[str, Any] = {"side": line.side, "impact_pct": _r(min(max(pct, 0.0), 100.0)),
                                "angle_deg": _r(line.angle_deg), "start_m": _r(u)}
        if accel is not None:
            path["accel_ms2"] = _r(accel)
        if delay:
            path["delay_s"] = _r(delay)
        if abs(lead) > 1e-9:
            path["lead_s"] = _r(lead)
        entry = {"id": self.ids[name], "type": body.type, **({"size": body.size} if body.size else {}),
                 "speed_kmh": _r(v * KMH_PER_MS), "path": path, "events": events}
        return entry, PathGeom(c[0], c[1], line.side, half, ego_s, line.ds, line.dt,
                               "path" if self.crossing else "road")

    def _steady_m(self, absolute: Node, v: float, p: str) -> float | None:
        """The distance before the target over which a synchronised entity holds its final speed [m]: the
        ``AbsoluteSpeed``'s ``TargetDistanceSteadyState`` or ``TargetTimeSteadyState`` (× the speed); None
        without one."""
        dist, time = absolute.child("TargetDistanceSteadyState"), absolute.child("TargetTimeSteadyState")
        if dist is not None:
            return self._num(dist, "distance", f"{p}/TargetDistanceSteadyState")
        if time is not None:
            return v * self._num(time, "time", f"{p}/TargetTimeSteadyState")
        return None

    def _past_the_paths(self, c: Node, p: str) -> Cond:
        """A stop on the ego's traveled distance in a file with crossing paths (Euro NCAP's "stop after crossing
        the VRU trajectory"; at an intersection also the cars synchronised across its way, CCCscp's "stop past the
        target"): the end of the test when the ego's rear has then passed every path, else an error (beside an ego on
        a turning spline ``ego_travel``, which maps only beside another end-of-test condition in its group)."""
        eb, ep = self.bodies[self.ego], self._ego_line()
        rear0 = ep.s_m + eb.center_x_m - eb.length_m / 2
        geoms = []
        for name in sorted(self.path_actors):
            if name in self.along:
                raise fail(c, p, f"a stop on the ego's traveled distance does not map beside {name!r}, a road user "
                                 "along the road (it maps once the ego has passed every crossing path)")
            geoms.append((name, self._path_entry(name, self.bodies[name], eb, [])[1]))
        for name in sorted(self.syncs) if self.crossing else []:
            side = self.crossroad.relation(self.places[self.ego].road_id, self.places[name].road_id)
            if self.ego_shape is not None:  # a turning ego: past the synchronisation point along its path
                if self._num(c, "value", p) < self._master_path_m(*self.syncs[name]) + eb.length_m:
                    return Cond("ego_travel", self._num(c, "value", p))  # maps only beside another end condition
                continue
            if side not in APPROACH_SIDE:
                raise fail(c, p, f"a stop on the ego's traveled distance maps beside cars crossing from the left or "
                                 f"the right ({name!r} comes from {side})")
            geoms.append((name, self._approach_geom(name, side)))
        for name, geom in geoms:
            if rear0 + self._num(c, "value", p) < geom.conflict_s_m + geom.half_along_m:
                if self.ego_shape is not None:  # a guard beside another end condition (CPTA: "at least to the junction")
                    return Cond("ego_travel", self._num(c, "value", p))
                raise fail(c, p, f"stops the test before the ego has passed {name!r}'s path; a stop on the ego's "
                                 "traveled distance maps only once the crossing is over")
        return Cond("end")

    def _car_crossed(self, who: str, c: Node, p: str) -> Cond:
        """A stop on the traveled distance of a car synchronised across the ego's way at an intersection (Euro NCAP's
        CCCscp: "the target travelled past the collision point"): the end of the test once it has then driven past
        its synchronisation target by the ego's width and its own length, else an error."""
        sync, sp = self.syncs[who]
        to_target = math.dist(self._place_xy(who), self._junction_xy(sync.child("TargetPosition"), f"{sp}/TargetPosition"))
        beyond = self._num(c, "value", p) - to_target
        if beyond < DIMENSIONS[self.bodies[self.ego].type].width_m + self.bodies[who].length_m:
            raise fail(c, p, f"stops the test {beyond:.3g} m after {who!r} reaches its synchronisation target, before "
                             "it has crossed the ego's way; a stop on its traveled distance maps once the crossing is over")
        return Cond("end")

    def _crossed(self, who: str, c: Node, p: str) -> Cond:
        """A stop on a crossing road user's traveled distance (Euro NCAP's "stop after the VRU crossed"): the end of
        the test once it has then crossed the ego's whole width, else an error."""
        entry = self._path_entry(who, self.bodies[who], self.bodies[self.ego], [])[0]
        beyond = self._num(c, "value", p) - entry["path"]["start_m"]
        if beyond < DIMENSIONS[self.bodies[self.ego].type].width_m + self.bodies[who].length_m / 2:
            raise fail(c, p, f"stops the test {beyond:.3g} m after {who!r} reaches the conflict point, before it has "
                             "crossed the ego's way; a stop on its traveled distance maps once the crossing is over")
        return Cond("end")

    def _past_the_starts(self, c: Node, p: str) -> Cond:
        """A stop on the ego's traveled distance on a straight road without crossing paths (Euro NCAP's "ego
        travelled farther than the initial distance to the target"): the end of the test once the ego's front has
        then passed where every actor ahead of it started; else ``ego_travel``, which maps only beside another
        end-of-test condition in its group (it can then only end the test later)."""
        eb, ep = self.bodies[self.ego], self.places[self.ego]
        front0 = ep.s_m + eb.center_x_m + eb.length_m / 2
        front = front0 + self._num(c, "value", p)
        starts = []
        for name, place in self.places.items():
            if name == self.ego or place.s_m <= ep.s_m:
                continue
            closing = ep.speed_ms + place.speed_ms
            if name in self.oncoming and closing > 0:  # it comes toward the ego: where the two meet
                starts.append(front0 + ep.speed_ms * (place.s_m - front0) / closing)
            else:
                starts.append(place.s_m)
        if all(front >= s for s in starts):
            return Cond("end")
        return Cond("ego_travel", self._num(c, "value", p))

    def _obstructions(self, paths: dict[str, tuple[dict, PathGeom]]) -> set[str]:
        """Map each parked vehicle beside a crossing path onto that actor's ``obstruction``; their names. Along the
        ego's road (:meth:`_beside_road`: a straight road, or beside the ego's approach for a car crossing at an
        intersection) or along the path, on its side road (:meth:`_beside_path`: a road user at an intersection);
        the nearest one is the obstruction, those in line behind it its ``behind`` chain."""
        hidden: set[str] = set()
        if not paths:
            return hidden
        moving = {a for ev in self.events for a in ev.actors}
        found: list[tuple[float, str, str, dict, float, float, float]] = []  # near end, name, owner, entry, far, line, lateral
        for name, body in self._placed_actors():
            place = self.places[name]
            if name in paths or body.type not in ("car", "truck") or place.speed_ms > 0 or name in moving:
                continue
            owners = []
            for pname, (entry, geom) in paths.items():
                spot = (self._beside_path(name, body, geom, pname) if geom.parked_along == "path"
                        else self._beside_road(name, body, geom))
                if spot is not None:
                    owners.append((pname, entry, spot))
            if len(owners) > 1:
                raise InputError(f"parked {name!r} stands beside several crossing paths; our obstruction hides one "
                                 "road user", file=self.fname, field="Storyboard/Init")
            if owners:
                pname, entry, (near, lateral, line) = owners[0]
                found.append((near, name, pname, entry, near + body.length_m, line, lateral))
        lines: dict[str, tuple[str, dict, float, float]] = {}  # owner -> (first parked, last in line, its far end, line)
        for near, name, pname, entry, far, line, lateral in sorted(found, key=lambda f: f[0]):
            body = self.bodies[name]
            if pname not in lines:
                if near > MAX_OBSTRUCTION_GAP_M:
                    continue  # too far from the path to hide it
                entry["obstruction"] = {"type": body.type, "gap_m": _r(near), "lateral_m": _r(lateral),
                                        **({"along": "path"} if paths[pname][1].parked_along == "path" else {})}
                lines[pname] = (name, entry["obstruction"], far, line)
            else:
                first, last, last_far, first_line = lines[pname]
                behind = near - last_far
                if abs(line - first_line) > ON_PATH_TOL_M or not 0.0 <= behind <= 20.0:
                    raise InputError(f"parked {name!r} is another vehicle beside {pname!r}'s path; our obstruction is "
                                     f"{first!r} and the vehicles in line behind it (each 0..20 m behind the one "
                                     "before, on its centre line)", file=self.fname, field="Storyboard/Init")
                last["behind"] = {"type": body.type, "gap_m": _r(behind)}
                lines[pname] = (first, last["behind"], far, first_line)
            hidden.add(name)
        return hidden

    def _beside_road(self, name: str, body: Body, geom: PathGeom) -> tuple[float, float, float] | None:
        """Where a parked vehicle along a straight road stands beside a crossing path, if it may hide it: (its front's
        distance short of the path [m], its side's beyond the ego's [m], its centre's t [m]); else None."""
        eb, ep = self.bodies[self.ego], self._ego_line()
        ego_t, ego_w = ep.t_m + eb.center_y_m, DIMENSIONS[eb.type].width_m
        s_c, t_c = self._centre_st(name, body)
        if name in self.headings and abs(math.sin(self._rel_heading(name))) > 1e-3:
            return None  # not parallel to the ego's road
        lateral = abs(t_c - ego_t) - body.width_m / 2 - ego_w / 2
        on_side = (t_c < ego_t) == (geom.side == "near")
        gap = geom.conflict_s_m - geom.half_along_m - (s_c + body.length_m / 2)
        return (gap, lateral, t_c) if on_side and 0.2 <= lateral <= 10.0 and 0.0 <= gap <= 2 * MAX_OBSTRUCTION_GAP_M else None

    def _rel_heading(self, name: str) -> float:
        """At an intersection, the heading [rad] of an entity placed in the ego's frame relative to the ego's way in."""
        return self.headings[name] - self._frame_heading()

    def _centre_st(self, name: str, body: Body) -> tuple[float, float]:
        """The centre (s, t) [m] of an entity's body: along the road from its reference point; at an intersection
        in the ego's frame, its bounding box turned with its heading."""
        place = self.places[name]
        if name not in self.headings:
            return place.s_m + body.center_x_m, place.t_m + body.center_y_m
        phi = self._rel_heading(name)
        return (place.s_m + body.center_x_m * math.cos(phi) - body.center_y_m * math.sin(phi),
                place.t_m + body.center_x_m * math.sin(phi) + body.center_y_m * math.cos(phi))

    def _beside_path(self, name: str, body: Body, geom: PathGeom, owner: str) -> tuple[float, float, float] | None:
        """Where a vehicle parked at an intersection stands beside a crossing path, if it may hide it (parallel to the
        path on its side road, where the road user comes from, on the side of the ego's approach): (its nearer end's
        distance from the conflict point [m], its side's beside the road user's [m], its centre's offset from the
        path [m]); else None (ego frame, :meth:`_free_place`)."""
        eb, ep = self.bodies[self.ego], self._ego_line()
        phi = self._rel_heading(name)
        s_c, t_c = self._centre_st(name, body)
        if abs(geom.ds * math.sin(phi) - geom.dt * math.cos(phi)) > 1e-3:
            return None  # not parallel to the path
        a = (s_c - geom.conflict_s_m) * geom.ds + (t_c - geom.conflict_t_m) * geom.dt
        b = -(s_c - geom.conflict_s_m) * geom.dt + (t_c - geom.conflict_t_m) * geom.ds
        ego_s, ego_t = ep.s_m + eb.center_x_m, ep.t_m + eb.center_y_m
        ego_b = -(ego_s - geom.conflict_s_m) * geom.dt + (ego_t - geom.conflict_t_m) * geom.ds
        near = -a - body.length_m / 2
        lateral = abs(b) - body.width_m / 2 - self.bodies[owner].width_m / 2
        on_side = (b > 0) == (ego_b > 0) and a < 0
        return (near, lateral, b) if on_side and 0.2 <= lateral <= 10.0 and 0.0 <= near <= 2 * MAX_OBSTRUCTION_GAP_M else None

    # ----------------------------------------------------------------------------------------- duration

    def _duration(self, actor_events: dict[str, list[dict]]) -> float:
        stop = self.storyboard.child("StopTrigger")
        if stop is not None:
            root = Element("storyboard", self.storyboard, "Storyboard")
            cond = self.trigger(stop, root, allow_end=True)
            if cond.kind == "time":
                if not 0 < cond.value <= MAX_DURATION_S:
                    raise fail(stop, "Storyboard/StopTrigger", f"stops at {cond.value:g} s; our episodes run 0..600 s")
                return _r(cond.value, 3)
            if cond.kind == "run":
                raise fail(stop, "Storyboard/StopTrigger", "a stop on a run condition other than the end of the test "
                                                          "does not map (contact, ego standstill, a time)")
        return self._predicted_duration(actor_events)

    def _predicted_duration(self, actor_events: dict[str, list[dict]]) -> float:
        """The time the cruising ego needs to reach the nearest actor ahead in its lane (at an intersection: the
        centre), plus the margin."""
        eb, ep = self.bodies[self.ego], self.places[self.ego]
        if self.crossing:
            last = max([0.0, *(e["when"].get("time_s", 0.0) for ev in actor_events.values() for e in ev)])
            arrive = self._to_centre(self.ego) / ep.speed_ms if ep.speed_ms > 0 else last
            paths = [self._path_entry(name, self.bodies[name], eb, [])[1].ego_s for name in sorted(self.path_actors)]
            arrive = min([arrive, *paths])
            duration = max(arrive, last) + DURATION_MARGIN_S
            return _r(min(max(math.ceil(round(duration * 2, 3)) / 2, MIN_DURATION_S), MAX_DURATION_S), 3)
        ego_x, v_e = ep.s_m + eb.center_x_m, ep.speed_ms
        last = 0.0
        best = math.inf
        for name, body in self.bodies.items():
            if name == self.ego:
                continue
            events = actor_events.get(name, [])
            last = max([last, *(e["when"].get("time_s", 0.0) for e in events)])
            place = self.places[name]
            if name in self.path_actors and name not in self.along:
                best = min(best, self._path_entry(name, body, eb, events)[1].ego_s)
                continue
            if place.lane_id != ep.lane_id:
                continue
            facing = -1.0 if name in self.oncoming else 1.0
            gap = place.s_m + facing * body.center_x_m - ego_x - (eb.length_m + body.length_m) / 2
            if gap < 0:
                continue
            if name in self.oncoming:  # closing at both speeds (its own speed changes are not predicted)
                if v_e + place.speed_ms > 0:
                    best = min(best, gap / (v_e + place.speed_ms))
                continue
            best = min(best, _contact_time(gap, v_e, place.speed_ms, events))
        if math.isfinite(best):
            duration = best + DURATION_MARGIN_S
        else:
            duration = last + DURATION_MARGIN_S
        return _r(min(max(math.ceil(round(duration * 2, 3)) / 2, MIN_DURATION_S), MAX_DURATION_S), 3)


def _light_type(kind: Node) -> str | None:
    """The ``vehicleLightType`` an ``AppearanceAction``'s ``LightStateAction`` switches, None for any other action."""
    light = kind.child("LightStateAction") if kind.tag == "AppearanceAction" else None
    lt = light.child("LightType") if light is not None else None
    vl = lt.child("VehicleLight") if lt is not None else None
    return str(vl.attrs.get("vehicleLightType", "")) if vl is not None else None


def _spline(fta: Node) -> Node | None:
    """The ``ClothoidSpline`` of a FollowTrajectoryAction's Trajectory (or TrajectoryRef), None without one."""
    ref = fta.child("TrajectoryRef")
    traj = fta.child("Trajectory") or (ref.child("Trajectory") if ref is not None else None)
    shape = traj.child("Shape") if traj is not None else None
    return shape.child("ClothoidSpline") if shape is not None else None


def _along_polyline(points: list[tuple[float, float]], s_m: float, t_m: float = 0.0) -> tuple[float, float] | None:
    """The point ``s_m`` [m] along a polyline of world points from its first, ``t_m`` [m] to the left of the segment
    it falls on; None when ``s_m`` lies off it (or it has no segment of any length)."""
    if s_m < -1e-9:
        return None
    for (x0, y0), (x1, y1) in zip(points, points[1:]):
        length = math.hypot(x1 - x0, y1 - y0)
        if length < 1e-9:
            continue
        if s_m <= length + 1e-9:
            dx, dy = (x1 - x0) / length, (y1 - y0) / length
            return x0 + s_m * dx - t_m * dy, y0 + s_m * dy + t_m * dx
        s_m -= length
    return None


def _clothoid_end(segments: list[tuple[float, float, float]], step_m: float = 0.01) -> tuple[float, float, float]:
    """Where a chain of clothoid segments ``(curvature at start, at end [1/m], length [m])`` ends, in the frame of
    its start: (distance along [m], to the left [m], heading [rad]) (:func:`envs.road.clothoid_points`)."""
    return clothoid_points(0.0, 0.0, 0.0, segments, step_m)[-1]


def _contact_time(gap_m: float, v_ego: float, v_actor: float, events: list[dict],
                  horizon_s: float = MAX_DURATION_S, dt: float = 0.01) -> float:
    """When a cruising ego closes ``gap_m`` to an actor whose speed changes are ``events`` (inf: never): those at a
    time [s], and those when the ego's gap to it falls below a value (Euro NCAP's CBLA: the bicycle sets off as
    the ego approaches)."""
    speed_changes = [e for e in events if "brake" in e["do"] or "accelerate" in e["do"]]
    changes = sorted(((e["when"]["time_s"], e["do"]) for e in speed_changes if "time_s" in e["when"]),
                     key=lambda c: c[0])
    by_gap = [(e["when"]["gap_m_below"], e["do"]) for e in speed_changes
              if "gap_m_below" in e["when"] and e["when"].get("ref", "ego") == "ego"]
    v, t, k, target, rate = v_actor, 0.0, 0, v_actor, 0.0
    while t < horizon_s:
        fired = [do for below, do in by_gap if gap_m <= below]
        by_gap = [(below, do) for below, do in by_gap if gap_m > below]
        while k < len(changes) and changes[k][0] <= t + 1e-9:
            fired.append(changes[k][1])
            k += 1
        for do in fired:
            spec = do.get("brake") or do.get("accelerate")
            target, rate = spec["to_speed_kmh"] / KMH_PER_MS, spec.get("decel_ms2", spec.get("accel_ms2"))
        if v != target:
            v = max(v - rate * dt, target) if target < v else min(v + rate * dt, target)
        closing = v_ego - v
        if closing > 0 and gap_m - closing * dt <= 1e-9:
            return t + gap_m / closing
        gap_m -= closing * dt
        t += dt
        if v_ego <= v and k >= len(changes) and not by_gap:
            return math.inf
    return math.inf

