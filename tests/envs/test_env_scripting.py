"""Event triggers and actions, intersection paths and the merge ramp, background traffic, class-state reset."""

from __future__ import annotations

import math

import pytest

from envs.brake import BrakeConfig
from envs.errors import InputError
from envs.loop import rollout
from envs.road import build_road, clothoid_points
from envs.scenario import RoadConfig, Scenario
from envs.suite import parse_suite


def highway(actors, ego_speed_kmh=72.0, duration_s=6.0, **extra) -> Scenario:
    return Scenario.model_validate({"id": "s", "fps": 20, "physics_hz": 100, "duration_s": duration_s,
                                    "ego": {"lane": 1, "speed_kmh": ego_speed_kmh}, "actors": actors,
                                    "expect": {"baseline": "safe"}, **extra})


def first_time(truths, predicate) -> float:
    return next(t.time_s for t in truths if predicate(t))


def test_ttc_gap_and_speed_triggers_fire_once_at_the_closed_form_time():
    """Ego 20 m/s, lead 10 m/s at gap 60 m: TTC 3 s is reached at (60 - 3*10)/10 = 3 s, gap 40 m at 2 s."""
    lead = {"id": "lead", "lane": 1, "gap_m": 60.0, "speed_kmh": 36.0,
            "events": [{"when": {"ttc_s_below": 3.0}, "do": {"accelerate": {"accel_ms2": 5.0, "to_speed_kmh": 108}}}]}
    side = {"id": "side", "lane": 0, "gap_m": 20.0, "speed_kmh": 72.0,
            "events": [{"when": {"gap_m_below": 40.0, "ref": "lead"}, "do": {"signal": {"side": "hazard"}}}]}
    truths = rollout(highway([lead, side], duration_s=8.0))
    t_accel = first_time(truths, lambda t: t.actor("lead").accel_ms2 > 1.0)
    assert 3.0 < t_accel <= 3.05 + 1e-9  # first decision step after the trigger
    assert truths[-1].actor("lead").speed_ms == pytest.approx(30.0)  # 5 m/s² to 108 km/h by t = 7 s, then held
    assert truths[-1].actor("lead").accel_ms2 == 0.0
    # side (2 m ahead of ego's front + 4.5 m) vs lead: bumper gap 60 - 20 - 4.5 = 35.5 m < 40 at once
    assert truths[1].actor("side").indicator == "hazard" and truths[-1].actor("side").indicator == "hazard"


def test_ego_speed_trigger_and_brake_to_speed():
    lead = {"id": "lead", "lane": 2, "gap_m": 10.0, "speed_kmh": 72.0,
            "events": [{"when": {"ego_speed_kmh_below": 50.0}, "do": {"brake": {"decel_ms2": 5.0, "to_speed_kmh": 36}}}]}
    truths = rollout(highway([lead], duration_s=5.0), demand=lambda t: 5.0, brake=BrakeConfig.ideal())
    # ego brakes at 5 m/s² from 20 m/s: below 50 km/h after (20 - 13.89)/5 = 1.22 s
    t_lead = first_time(truths, lambda t: t.actor("lead").accel_ms2 < -1.0)
    assert 1.22 < t_lead <= 1.30
    assert truths[-1].actor("lead").speed_ms == pytest.approx(10.0)
    assert not truths[-1].actor("lead").brake_light  # holding 36 km/h, not braking


@pytest.mark.parametrize("turn, heading", [("straight", -math.pi / 2), ("left", math.pi), ("right", 0.0)])
def test_intersection_paths(turn, heading):
    sc = Scenario.model_validate({"id": "x", "fps": 10, "physics_hz": 30, "duration_s": 9.0,
                                  "road": {"kind": "intersection"}, "ego": {"speed_kmh": 30, "distance_m": 30, "turn": turn},
                                  "expect": {"baseline": "safe"}})
    last = rollout(sc)[-1].ego
    assert abs(math.remainder(last.heading_rad - heading, 2 * math.pi)) < 0.05
    assert math.hypot(last.x_m, last.y_m) > 30.0  # left the intersection on the exit lane
    assert last.lane_index[1].startswith("o")


# Euro NCAP's turn (CCFtap): clothoid from R1 = 1500 m to R2 = 9 m over alpha = 20.62 deg, arc of beta = 48.76 deg, back
R1, R2, ALPHA, BETA = 1500.0, 9.0, math.radians(20.62), math.radians(48.76)
CLOTHOID_M = 2 * ALPHA / (1 / R2 + 1 / R1)
NCAP_TURN = [{"curvature_start_1pm": 1 / R1, "curvature_end_1pm": 1 / R2, "length_m": CLOTHOID_M},
             {"curvature_start_1pm": 1 / R2, "curvature_end_1pm": 1 / R2, "length_m": BETA * R2},
             {"curvature_start_1pm": 1 / R2, "curvature_end_1pm": 1 / R1, "length_m": CLOTHOID_M},
             {"curvature_start_1pm": 0.0, "curvature_end_1pm": 0.0, "length_m": 40.0}]


def shaped_turn(start_m: float, turn: str = "left", reference_m: float = 0.0, segments=None) -> Scenario:
    sign = 1.0 if turn == "left" else -1.0
    segs = [{**g, "curvature_start_1pm": sign * g["curvature_start_1pm"], "curvature_end_1pm": sign * g["curvature_end_1pm"]}
            for g in (segments or NCAP_TURN)]
    return Scenario.model_validate({
        "id": "x", "fps": 20, "physics_hz": 60, "duration_s": 16.0, "road": {"kind": "intersection", "lane_width_m": 3.5},
        "ego": {"speed_kmh": 20, "distance_m": 40, "turn": turn,
                "turn_shape": {"start_m": start_m, "reference_m": reference_m, "segments": segs}},
        "expect": {"baseline": "safe"}})


def test_a_turn_shape_drives_the_files_clothoids_onto_the_exit_lane():
    """The ego turns along ``turn_shape`` (Euro NCAP's CCFtap turn), not our arc: it keeps its speed, its heading
    turns by the segments' integral of curvature (90 deg) and it ends on the exit lane's centre line, left and
    right. The turn is symmetric, so its advance equals its offset across: it must begin that advance less (left)
    or more (right) half a lane before the centre; one that begins a metre off is one line."""
    x, y, h = clothoid_points(0.0, 0.0, 0.0, [(g["curvature_start_1pm"], g["curvature_end_1pm"], g["length_m"])
                                              for g in NCAP_TURN[:3]], 0.001)[-1]
    assert math.degrees(h) == pytest.approx(90.0, abs=0.05) and x == pytest.approx(y, abs=1e-6)
    w = 3.5
    for turn, exit_heading in (("left", math.pi), ("right", 0.0)):
        # the exit lane lies half a lane past the centre (left) or short of it (right), along the ego's way in
        truths = rollout(shaped_turn(x - w / 2 if turn == "left" else x + w / 2, turn))
        last = truths[-1].ego
        assert abs(math.remainder(last.heading_rad - exit_heading, math.tau)) < math.radians(0.5)
        assert min(t.ego.speed_ms for t in truths) == pytest.approx(20 / 3.6)
        assert abs(last.y_m - (-w / 2 if turn == "left" else w / 2)) < 0.05   # on the exit lane's centre line
    with pytest.raises(InputError, match=r"ego\.turn_shape: ends [+-]\d.* beside the exit lane of turn left"):
        parse_suite({"suite": "s", "scenarios": [shaped_turn(x - 3.5 / 2 + 1.0).model_dump(mode="json")]}, "f.yaml")


def synced_crossing(approach: str, pct: float, speed_kmh: float, ego_kmh: float, lead_s: float = 0.0,
                    **ego) -> Scenario:
    """An intersection scenario whose target is placed by ``sync`` (no distance_m), the ego cruising straight."""
    return Scenario.model_validate({
        "id": "x", "fps": 20, "physics_hz": 60, "duration_s": 9.0, "road": {"kind": "intersection", "lane_width_m": 3.5},
        "ego": {"speed_kmh": ego_kmh, "distance_m": 60, **ego}, "expect": {"baseline": "collision"},
        "actors": [{"id": "t", "type": "car", "approach": approach, "turn": "straight", "speed_kmh": speed_kmh,
                    "sync": {"impact_pct": pct, "lead_s": lead_s}}]})


@pytest.mark.parametrize("approach, pct, speed_kmh, ego_kmh", [
    ("left", 50, 30, 50), ("right", 50, 30, 50), ("left", 25, 50, 30), ("right", 25, 50, 30), ("left", 75, 20, 40),
    ("right", 75, 40, 40)])
def test_intersection_sync_hits_the_requested_impact_location(approach, pct, speed_kmh, ego_kmh):
    """CCCscp by impact location, in closed form from the first step's positions: with both holding their speeds,
    the ego's front reaches the crossing car's near side at t = gap / v_ego, and the car's centre is then on the
    requested point of the ego's front (impact_pct from the edge on the car's side: a car from the left is
    farside) within 2 cm. The rollout's first contact is that instant to a physics tick, where the car is within
    the distance it covers in one tick (+ 5 cm)."""
    from envs.sync import impact_lateral_m

    truths = rollout(synced_crossing(approach, pct, speed_kmh, ego_kmh))
    ego0, car0 = truths[0].ego, truths[0].actor("t")
    v_ego, v_car, tick = ego_kmh / 3.6, speed_kmh / 3.6, 1.0 / 60
    assert ego0.heading_rad == pytest.approx(-math.pi / 2) and car0.speed_ms == pytest.approx(v_car)
    t_front = (ego0.y_m - ego0.length_m / 2 - (car0.y_m + car0.width_m / 2)) / v_ego - truths[0].time_s
    car_x = car0.x_m + math.cos(car0.heading_rad) * v_car * t_front  # the ego drives toward -y: its right is +x
    wanted = impact_lateral_m(pct, ego0.width_m, "far" if approach == "left" else "near")
    assert car_x - ego0.x_m == pytest.approx(wanted, abs=0.02)
    last = truths[-1]
    assert last.collision is not None and last.collision.actor_id == "t"
    assert last.collision.time_s == pytest.approx(truths[0].time_s + t_front, abs=tick)
    assert abs(last.actor("t").x_m - last.ego.x_m - wanted) <= v_car * tick + 0.05


def test_intersection_sync_lead_time_lets_the_car_pass_first():
    """``lead_s`` > 0: the car is that much earlier, so 1.5 s ahead of a 50 km/h ego it has crossed when the ego
    arrives; the same car with no lead is hit."""
    assert rollout(synced_crossing("left", 50, 30, 50, lead_s=1.5))[-1].collision is None
    assert rollout(synced_crossing("left", 50, 30, 50))[-1].collision is not None


@pytest.mark.parametrize("actor, ego, field, reason", [
    ({"approach": "oncoming"}, {}, "actors[0]", "crossing straight from the left or the right"),
    ({"turn": "left"}, {}, "actors[0]", "crossing straight from the left or the right"),
    ({"distance_m": 30}, {}, "actors[0]", "give distance_m or sync"),
    ({"speed_kmh": 0}, {}, "actors[0].speed_kmh", "needs a speed > 0"),
    ({}, {"turn": "left"}, "actors[0].sync", "ego driving straight"),
    ({"speed_kmh": 90}, {"speed_kmh": 20}, "actors[0].sync", "start the ego farther out"),
])
def test_bad_intersection_sync_is_one_line(actor, ego, field, reason):
    from envs.errors import InputError
    from envs.suite import parse_suite

    target = {"id": "t", "type": "car", "approach": "left", "turn": "straight", "speed_kmh": 30, "sync": {}, **actor}
    data = {"suite": "s", "scenarios": [{"id": "x", "road": {"kind": "intersection"},
                                         "ego": {"speed_kmh": 40, "distance_m": 40, **ego}, "actors": [target],
                                         "expect": {"baseline": "collision"}}]}
    with pytest.raises(InputError) as err:
        parse_suite(data, "f.yaml")
    assert f"scenarios[0].{field}" in str(err.value) and reason in str(err.value), str(err.value)
    assert "\n" not in str(err.value)
    with pytest.raises(InputError, match="sync: needs approach"):
        parse_suite({"suite": "s", "scenarios": [{"id": "x", "road": {"kind": "highway", "lanes": 2},
                                                  "ego": {"lane": 1, "speed_kmh": 40},
                                                  "actors": [{"id": "t", "lane": 1, "gap_m": 20, "sync": {}}],
                                                  "expect": {"baseline": "safe"}}]}, "f.yaml")


def test_merge_ramp_lane_change_waits_for_the_acceleration_lane():
    sc = Scenario.model_validate({
        "id": "m", "fps": 20, "physics_hz": 60, "duration_s": 9.0,
        "road": {"kind": "merge", "lanes": 2, "ramp_x_m": 200, "accel_lane_m": 200},
        "ego": {"lane": 0, "speed_kmh": 90, "x_m": 80},
        "actors": [{"id": "merger", "lane": 2, "gap_m": 30, "speed_kmh": 72, "events": [
            {"when": {"time_s": 0.5}, "do": {"change_lane": {"to_lane": 1, "duration_s": 2.0}}}]}],
        "expect": {"baseline": "safe"}})
    truths = rollout(sc)
    on_ramp = [t.actor("merger").lane_index[:2] for t in truths]
    assert on_ramp[0] == ("j", "k") and ("k", "b") in on_ramp
    t_accel_lane = first_time(truths, lambda t: t.actor("merger").lane_index[:2] == ("b", "c"))
    t_main = first_time(truths, lambda t: t.actor("merger").lane_index == ("b", "c", 1))
    assert t_accel_lane > 0.5 and t_main - t_accel_lane < 2.0
    assert truths[-1].actor("merger").y_m == pytest.approx(3.75, abs=0.2)


def test_background_traffic_is_seeded_and_keeps_spacing():
    sc = highway([], ego_speed_kmh=100, duration_s=0.5,
                 traffic={"count": 5, "speed_kmh": [90, 110], "x_range_m": [-40, 160], "min_spacing_m": 10.0})
    a, b, c = (rollout(sc, seed=s)[0] for s in (1, 1, 2))
    assert a == b and a != c
    cars = [s for s in a.actors]
    assert len(cars) == 5 and all(s.lane_id != 1 for s in cars)  # default: every lane but the ego's
    for s in cars:
        for o in cars:
            if o is not s and o.lane_id == s.lane_id:
                assert abs(o.x_m - s.x_m) - 4.5 >= 10.0


def test_road_geometry():
    hw = build_road(RoadConfig(kind="highway", lanes=4, lane_width_m=3.5), None)
    assert [hw.pose_on_lane(i, 50.0)[0][1] for i in range(4)] == pytest.approx([0.0, 3.5, 7.0, 10.5])
    merge = build_road(RoadConfig(kind="merge", lanes=2), None)
    assert merge.lane_ids == [0, 1, 2] and merge.lane_at(2, 300.0) == ("b", "c", 2) and merge.lane_at(2, 500.0) is None
    inter = build_road(RoadConfig(kind="intersection"), None)
    assert inter.exit_node(0, "straight") == "o2" and len(inter.network.lanes_list()) == 20
