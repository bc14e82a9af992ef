"""Vulnerable road users: pedestrians and cyclists on synchronised paths against closed-form kinematics, the
synchronisation helper's impact locations, along-the-lane placement by impact location, stopping at the kerb,
the obstruction's placement (along the road, and along the path at a junction), paths at an intersection and the
scenario checks."""

from __future__ import annotations

import math

import pytest

from envs.errors import InputError
from envs.loop import rollout
from envs.scenario import Scenario
from envs.suite import parse_suite
from envs.sync import impact_lateral_m, impact_pct_of, sync_distance_m, travel_time_s
from envs.vehicles import DIMENSIONS

KMH = 1 / 3.6
PHYSICS_HZ = 60
DT = 1.0 / PHYSICS_HZ
EGO = DIMENSIONS["car"]


def scenario(actors, ego_kmh=40.0, duration_s=8.0, lighting="day") -> Scenario:
    data = {"id": "t", "fps": 20, "physics_hz": PHYSICS_HZ, "duration_s": duration_s,
            "road": {"kind": "highway", "lanes": 2, "lane_width_m": 3.5},
            "conditions": {"lighting": lighting},
            "ego": {"lane": 1, "speed_kmh": ego_kmh}, "actors": list(actors), "expect": {"baseline": "collision"}}
    return Scenario.model_validate(data)


def crossing(side="near", pct=50.0, speed_kmh=5.0, start_m=4.0, accel=None, **extra) -> dict:
    path = {"side": side, "impact_pct": pct, "start_m": start_m, **({"accel_ms2": accel} if accel else {})}
    return {"id": "ped", "type": "pedestrian", "speed_kmh": speed_kmh, "path": path, **extra}


def test_pedestrian_5kmh_in_front_of_40kmh_ego_at_50pct_closed_form():
    """Adult walking 5 km/h straight across from the nearside, the ego cruising at 40 km/h, 50 % impact: from the
    first step's positions alone, the ego's front reaches the pedestrian's near face at (x_p - w_p/2 - x_front) /
    v_ego, after its leading edge has entered the ego's width, so first contact is then, at sqrt(v_e² + v_p²)."""
    truths = rollout(scenario([crossing()], ego_kmh=40.0))
    ego, ped = truths[0].ego, truths[0].actors[0]
    v_e, v_p = 40 * KMH, 5 * KMH
    assert ped.heading_rad == pytest.approx(-math.pi / 2)  # walking toward -y: from the right
    t_front = (ped.x_m - ped.width_m / 2 - (ego.x_m + ego.length_m / 2)) / v_e
    t_enters = ((ped.y_m - ped.length_m / 2) - (ego.y_m + ego.width_m / 2)) / v_p
    assert 0.0 < t_enters < t_front
    hit = truths[-1].collision
    assert hit is not None and hit.actor_id == "ped"
    assert hit.time_s == pytest.approx(t_front, abs=DT / 4)
    assert hit.time_s == pytest.approx(4.0 / v_p, abs=DT / 4)  # the path's start_m at walking speed
    assert hit.impact_speed_ms == pytest.approx(math.hypot(v_e, v_p), abs=1e-6)
    assert hit.ego_speed_ms == pytest.approx(v_e)
    assert hit.contact_lateral_m == pytest.approx(0.0, abs=0.05)
    assert hit.contact_x_m == pytest.approx(ego.x_m + ego.length_m / 2 + v_e * t_front, abs=v_e * DT)


def test_start_from_standstill_travel_time():
    """Accelerating at a from rest to v over d: t = d/v + v/(2a) when the ramp fits, sqrt(2d/a) when it does not."""
    assert travel_time_s(4.0, 5 * KMH, 1.0) == pytest.approx(4.0 / (5 * KMH) + (5 * KMH) / 2.0)
    assert travel_time_s(0.5, 5 * KMH, 1.0) == pytest.approx(1.0)
    assert sync_distance_m(20.0, 10.0, 5.0) == pytest.approx(10.0)
    assert sync_distance_m(20.0, 10.0, 4.0, accel_ms2=2.0) == pytest.approx(4.0 * (2.0 - 1.0))
    for d in (0.3, 2.0, 9.0):  # the two are inverses
        assert sync_distance_m(10.0 * travel_time_s(d, 3.0, 1.5), 10.0, 3.0, 1.5) == pytest.approx(d)
    truths = rollout(scenario([crossing(accel=1.0)]))
    assert truths[-1].collision.time_s == pytest.approx(travel_time_s(4.0, 5 * KMH, 1.0), abs=DT / 2)


@pytest.mark.parametrize("kind, side, pct, speed_kmh, ego_kmh", [
    ("pedestrian", "near", 25, 5, 20), ("pedestrian", "near", 75, 5, 60), ("pedestrian", "far", 50, 8, 40),
    ("pedestrian", "far", 10, 8, 30), ("pedestrian", "near", 90, 5, 50), ("cyclist", "near", 50, 15, 40),
    ("cyclist", "far", 30, 20, 60), ("car", "near", 50, 20, 50)])
def test_sync_helper_hits_the_requested_impact_location(kind, side, pct, speed_kmh, ego_kmh):
    """At first contact the actor's centre is within 0.1 m of the requested impact location on the ego's front
    (a crossing car uses the same path)."""
    actor = crossing(side, pct, speed_kmh, start_m=6.0, accel=1.5)
    actor["type"] = kind
    truths = rollout(scenario([actor], ego_kmh=ego_kmh))
    hit, last = truths[-1].collision, truths[-1]
    assert hit is not None
    moved = last.actor("ped")
    wanted = last.ego.y_m + impact_lateral_m(pct, EGO.width_m, side)
    assert abs(moved.y_m - wanted) <= 0.1
    assert impact_pct_of(moved.y_m - last.ego.y_m, EGO.width_m, side) == pytest.approx(pct, abs=0.1 / EGO.width_m * 100)
    front = last.ego.x_m + EGO.length_m / 2
    assert abs(moved.x_m - front) <= moved.width_m / 2 + (moved.length_m / 2 if kind != "pedestrian" else 0) + 0.1
    if kind == "pedestrian" and 20 <= pct <= 80:  # wholly inside the ego's width: contact centred on it
        assert abs(hit.contact_lateral_m - impact_lateral_m(pct, EGO.width_m, side)) <= 0.1


def test_impact_location_convention():
    assert impact_lateral_m(50, 1.8, "near") == pytest.approx(0.0)
    assert impact_lateral_m(25, 1.8, "near") == pytest.approx(0.45)  # from the right edge: right of centre
    assert impact_lateral_m(25, 1.8, "far") == pytest.approx(-0.45)
    assert impact_lateral_m(0, 1.8, "near") == pytest.approx(0.9)


def test_along_the_lane_by_impact_location():
    """CPLA-25: an adult walking along the lane at 25 % from the right edge is hit after ttc_s, at that offset."""
    ped = {"id": "ped", "type": "pedestrian", "lane": 1, "impact_pct": 25, "ttc_s": 3.0, "speed_kmh": 5}
    truths = rollout(scenario([ped], ego_kmh=50.0))
    assert truths[0].actors[0].y_m - truths[0].ego.y_m == pytest.approx(0.45)
    assert truths[0].actors[0].heading_rad == pytest.approx(0.0)
    hit = truths[-1].collision
    assert hit.time_s == pytest.approx(3.0, abs=DT)
    assert hit.impact_speed_ms == pytest.approx(45 * KMH, abs=1e-6)
    assert hit.contact_lateral_m == pytest.approx(0.45, abs=0.05)


def test_child_and_adult_sizes():
    truths = rollout(scenario([crossing(), {**crossing(), "id": "kid", "size": "child"}]), )
    adult, child = truths[0].actors[:2]
    assert (adult.kind, adult.height_m) == ("pedestrian", 1.8)
    assert (child.kind, child.height_m) == ("pedestrian", 1.15)
    assert not any(a.brake_light for t in truths for a in t.actors)


def test_pedestrian_stops_at_the_kerb():
    """Sets off at 1 m/s² to 5 km/h, stops at 2 m/s² from t = 1.6 s: it walks v²/2a + v (1.6 - v/a) + v²/2b."""
    v, a, b, t_stop = 5 * KMH, 1.0, 2.0, 1.6
    stop = [{"when": {"time_s": t_stop}, "do": {"stop": {"decel_ms2": b}}}]
    truths = rollout(scenario([crossing(accel=a, events=stop)], duration_s=5.0))
    assert truths[-1].collision is None
    walked = truths[0].actors[0].y_m - truths[-1].actors[0].y_m
    expected = v * v / (2 * a) + v * (t_stop - v / a) + v * v / (2 * b)
    assert walked == pytest.approx(expected, abs=2 * v * DT)
    assert truths[-1].actors[0].speed_ms == 0.0


def test_cross_event_starts_a_waiting_pedestrian():
    start = [{"when": {"time_s": 2.0}, "do": {"cross": {"speed_kmh": 5, "accel_ms2": 1.0}}}]
    truths = rollout(scenario([crossing(accel=1.0, events=start)], duration_s=3.0))
    moving = [t.time_s for t in truths if t.actors[0].speed_ms > 0]
    assert moving and moving[0] == pytest.approx(2.0 + 0.05, abs=0.051)


def test_obstruction_stands_between_the_ego_and_the_child():
    """The parked car's front is gap_m short of the child's path, its near side lateral_m beyond the ego's edge,
    and the line of sight from the ego to the child's start crosses the car."""
    child = {**crossing(start_m=3.6, accel=1.0), "size": "child", "obstruction": {"gap_m": 1.0, "lateral_m": 1.0}}
    truths = rollout(scenario([child], ego_kmh=40.0))
    first = truths[0]
    kid, car = first.actor("ped"), first.actor("ped-obstruction")
    ego = first.ego
    assert car.speed_ms == 0.0 and car.kind == "car"
    assert kid.x_m - kid.width_m / 2 - (car.x_m + car.length_m / 2) == pytest.approx(1.0)
    assert (car.y_m - car.width_m / 2) - (ego.y_m + ego.width_m / 2) == pytest.approx(1.0)
    k = (car.x_m + car.length_m / 2 - ego.x_m) / (kid.x_m - ego.x_m)  # the sight line at the car's front face
    y_sight = ego.y_m + k * (kid.y_m - ego.y_m)
    assert car.y_m - car.width_m / 2 < y_sight < car.y_m + car.width_m / 2
    assert truths[-1].collision is not None and truths[-1].collision.actor_id == "ped"


def junction(actor: dict, ego_distance_m: float, ego_kmh: float = 30.0, duration_s: float = 10.0) -> Scenario:
    data = {"id": "j", "fps": 20, "physics_hz": PHYSICS_HZ, "duration_s": duration_s,
            "road": {"kind": "intersection", "lane_width_m": 3.5, "length_m": 150},
            "ego": {"speed_kmh": ego_kmh, "distance_m": ego_distance_m}, "actors": [actor],
            "expect": {"baseline": "collision"}}
    return Scenario.model_validate(data)


def test_a_bicycle_path_at_an_intersection_meets_the_ego_where_its_synchronisation_says():
    """A cyclist crossing the ego's approach at an intersection (Euro NCAP's CBNA at a junction): it stands
    ``delay_s``, accelerates to 15 km/h and crosses, and first contact comes when the cruising ego's front reaches
    its near side, ``delay + travel_time(start_m)`` in (closed form), with the ego's front at the impact location;
    the parked cars beside its path (``along: path``) stand parallel to it, back along it from the conflict point,
    on the ego's side: the first one's rear ``gap_m`` from the conflict point, its side ``lateral_m`` from the
    cyclist's, the second one ``behind.gap_m`` behind it on its centre line."""
    v_e, v_b, accel, delay, start_m = 30 * KMH, 15 * KMH, 1.2, 0.5, 24.0
    bike = DIMENSIONS["cyclist"]
    t_conflict = delay + travel_time_s(start_m, v_b, accel)
    # the ego's front meets the cyclist's near side (its half width across its path) at t_conflict
    distance_m = v_e * t_conflict + bike.width_m / 2 - 3.5 / 2   # the cyclist's lane lies w/2 past the centre
    actor = {"id": "bike", "type": "cyclist", "speed_kmh": 15,
             "path": {"side": "near", "impact_pct": 50, "start_m": start_m, "accel_ms2": accel, "delay_s": delay},
             "obstruction": {"gap_m": 17.0, "lateral_m": 1.0, "along": "path", "behind": {"gap_m": 0.2}}}
    truths = rollout(junction(actor, distance_m))
    first = truths[0]
    ego, cyc = first.ego, first.actor("bike")
    near, far = first.actor("bike-obstruction"), first.actor("bike-obstruction-behind")
    d = (math.cos(cyc.heading_rad), math.sin(cyc.heading_rad))
    conflict = (cyc.x_m + start_m * d[0], cyc.y_m + start_m * d[1])
    e = (math.cos(ego.heading_rad), math.sin(ego.heading_rad))
    assert abs(d[0] * e[0] + d[1] * e[1]) == pytest.approx(0.0, abs=1e-9)       # straight across the ego's way
    assert (conflict[0] - ego.x_m) * -e[1] + (conflict[1] - ego.y_m) * e[0] == pytest.approx(0.0, abs=1e-6)
    car = DIMENSIONS["car"]
    for parked, back_m in ((near, 17.0 + car.length_m / 2), (far, 17.0 + car.length_m + 0.2 + car.length_m / 2)):
        rel = (parked.x_m - conflict[0], parked.y_m - conflict[1])
        assert rel[0] * d[0] + rel[1] * d[1] == pytest.approx(-back_m)              # back along the path
        across = rel[0] * -d[1] + rel[1] * d[0]
        assert abs(across) == pytest.approx(bike.width_m / 2 + 1.0 + car.width_m / 2)
        assert (rel[0] * e[0] + rel[1] * e[1]) < 0                                # on the ego's side of the path
        assert math.cos(parked.heading_rad - cyc.heading_rad) == pytest.approx(-1.0)  # heading away from it
        assert parked.speed_ms == 0.0
    hit = truths[-1].collision
    assert hit is not None and hit.actor_id == "bike"
    assert abs(hit.time_s - t_conflict) <= 1.0 / PHYSICS_HZ + 1e-9
    assert hit.contact_lateral_m == pytest.approx(0.0, abs=0.15)
    turning = junction(actor, distance_m).model_dump(mode="json")
    turning["ego"]["turn"] = "left"
    with pytest.raises(InputError, match=r"scenarios\[0\]\.actors\[0\]\.path: crosses the way of an ego driving straight"):
        parse_suite({"suite": "s", "scenarios": [turning]}, "f.yaml")


def test_parked_cars_along_the_approach_hide_a_car_crossing_from_the_left():
    """Euro NCAP's CCCscp at a junction: an obstruction on an intersection actor from the left stands along the
    ego's approach on the left, its front ``gap_m`` short of the car's near side where it crosses the ego's way,
    its side ``lateral_m`` beyond the ego's, and the ones ``behind`` it in line, each ``gap_m`` behind the one
    before (closed form)."""
    actor = {"id": "car", "type": "car", "approach": "left", "speed_kmh": 20, "sync": {"impact_pct": 50},
             "obstruction": {"gap_m": 15.0, "lateral_m": 2.0, "behind": {"gap_m": 1.0, "behind": {"gap_m": 2.0}}}}
    first = rollout(junction(actor, 60.0, ego_kmh=20.0, duration_s=1.0))[0]
    ego, car = first.ego, first.actor("car")
    e = (math.cos(ego.heading_rad), math.sin(ego.heading_rad))

    def frame(a) -> tuple[float, float]:  # along the ego's heading and to its right (world y is right of x)
        return ((a.x_m - ego.x_m) * e[0] + (a.y_m - ego.y_m) * e[1], -(a.x_m - ego.x_m) * e[1] + (a.y_m - ego.y_m) * e[0])

    car_along, _car_right = frame(car)
    parked = [first.actor(f"car-{k}") for k in ("obstruction", "obstruction-behind", "obstruction-behind-2")]
    ahead = [frame(p) for p in parked]
    length, width = EGO.length_m, EGO.width_m
    assert ahead[0][0] + length / 2 == pytest.approx(car_along - car.width_m / 2 - 15.0)
    assert ahead[0][0] - ahead[1][0] == pytest.approx(length + 1.0) and ahead[1][0] - ahead[2][0] == pytest.approx(length + 2.0)
    assert all(right == pytest.approx(-(ego.width_m / 2 + 2.0 + width / 2)) for _a, right in ahead)   # on the left
    assert all(p.speed_ms == 0.0 and math.cos(p.heading_rad - ego.heading_rad) == pytest.approx(1.0) for p in parked)


@pytest.mark.parametrize("actor, road, field, reason", [
    ({**crossing(), "size": "child", "type": "cyclist"}, "highway", "actors[0].size", "only for a pedestrian"),
    ({**crossing(), "events": [{"when": {"time_s": 1}, "do": {"signal": {"side": "left"}}}]}, "highway",
     "actors[0].events[0].do.signal", "no signal"),
    ({"id": "p", "type": "pedestrian", "lane": 0, "gap_m": 10}, "intersection", "actors[0].path",
     "crosses the ego's way on a path"),
    ({**crossing(), "lane": 1}, "highway", "actors[0]", "placed by it"),
    ({"id": "p", "type": "pedestrian", "lane": 1, "gap_m": 10, "obstruction": {}}, "highway", "actors[0]",
     "needs a path"),
    (crossing(speed_kmh=0), "highway", "actors[0].speed_kmh", "needs a speed"),
    ({**crossing(start_m=1.0), "path": {"start_m": 1.0, "lead_s": -5.0}}, "highway", "actors[0].path.lead_s",
     "before the episode starts"),
])
def test_bad_vru_input_is_one_line(actor, road, field, reason):
    ego = {"lane": 1, "speed_kmh": 40} if road == "highway" else {"speed_kmh": 40}
    data = {"suite": "s", "scenarios": [{"id": "x", "road": {"kind": road, **({"lanes": 2} if road == "highway" else {})},
                                         "ego": ego, "actors": [actor], "expect": {"baseline": "safe"}}]}
    with pytest.raises(InputError) as err:
        parse_suite(data, "f.yaml")
    assert f"scenarios[0].{field}" in str(err.value) and reason in str(err.value), str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("kind, speed_kmh, angle_deg", [("pedestrian", 5, 60), ("pedestrian", 5, 120),
                                                        ("cyclist", 15, 60), ("cyclist", 15, 120)])
def test_sync_helper_on_an_angled_path(kind, speed_kmh, angle_deg):
    """A path at an angle to the ego's heading still brings the actor's centre to the impact location (within
    0.1 m) when the ego arrives, its heading the ego's minus the angle (near side)."""
    actor = crossing("near", 50, speed_kmh, start_m=6.0, accel=1.5)
    actor["type"], actor["path"]["angle_deg"] = kind, angle_deg
    truths = rollout(scenario([actor], ego_kmh=40.0))
    assert truths[0].actors[0].heading_rad == pytest.approx(-math.radians(angle_deg))
    last = truths[-1]
    assert last.collision is not None
    assert abs(last.actor("ped").y_m - last.ego.y_m - impact_lateral_m(50, EGO.width_m, "near")) <= 0.1
