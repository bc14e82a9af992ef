"""Actors coming the other way (``oncoming: true``, Euro NCAP's head-on tests) against closed-form kinematics:
head-on contact time and relative speed, ``ttc_s`` placement at the summed speeds, a lane change across the road
that keeps heading the other way, a pedestrian walking toward the ego, and the scenario checks."""

from __future__ import annotations

import math

import pytest

from envs.errors import InputError
from envs.loop import rollout
from envs.scenario import Scenario
from envs.suite import parse_suite
from envs.vehicles import DIMENSIONS

PHYSICS_HZ = 100
DT = 1.0 / PHYSICS_HZ


def scenario(actors, ego_speed_ms=13.8889, duration_s=12.0, lanes=2) -> Scenario:
    return Scenario.model_validate({"id": "t", "fps": 20, "physics_hz": PHYSICS_HZ, "duration_s": duration_s,
                                    "road": {"lanes": lanes}, "ego": {"lane": 1, "speed_kmh": ego_speed_ms * 3.6},
                                    "actors": list(actors), "expect": {"baseline": "collision"}})


@pytest.mark.parametrize("v_ego, v_gvt, gap", [(13.8889, 13.8889, 100.0), (19.4444, 8.3333, 150.0), (10.0, 0.0, 30.0)])
def test_head_on_contact_time_and_relative_speed(v_ego, v_gvt, gap):
    """Front bumpers ``gap`` apart, closing at v_ego + v_gvt: contact at gap / (v_ego + v_gvt), relative speed the
    sum; the oncoming car holds its lane heading the other way at its speed until then."""
    sc = scenario([{"id": "gvt", "lane": 1, "oncoming": True, "gap_m": gap, "speed_kmh": v_gvt * 3.6}], v_ego)
    truths = rollout(sc)
    hit = truths[-1].collision
    assert hit is not None and hit.actor_id == "gvt"
    assert abs(hit.time_s - gap / (v_ego + v_gvt)) <= DT + 1e-9
    assert hit.impact_speed_ms == pytest.approx(v_ego + v_gvt, abs=1e-3)
    assert truths[0].gap_m == pytest.approx(gap) and truths[0].ttc_s == pytest.approx(gap / (v_ego + v_gvt))
    for t in truths:
        (gvt,) = t.actors
        assert math.cos(gvt.heading_rad) == pytest.approx(-1.0) and gvt.y_m == pytest.approx(truths[0].actors[0].y_m)
        assert gvt.speed_ms == pytest.approx(v_gvt)


def test_ttc_placement_counts_both_speeds():
    """``ttc_s`` places an oncoming actor at ttc × (v_ego + v_actor): the same contact as the equivalent gap."""
    sc = scenario([{"id": "gvt", "lane": 1, "oncoming": True, "ttc_s": 4.0, "speed_kmh": 50.0}], 13.8889)
    truths = rollout(sc)
    assert truths[0].gap_m == pytest.approx(4.0 * (13.8889 + 50 / 3.6))
    assert abs(truths[-1].collision.time_s - 4.0) <= DT + 1e-9


def test_oncoming_lane_change_crosses_while_heading_the_other_way():
    """A timed lane change from the oncoming lane into the ego's: it ends on the ego's lane centre after its
    duration, never turns more than 20 deg off the other way, and meets the ego head-on at the summed speeds."""
    v, w = 13.8889, 3.75
    events = [{"when": {"time_s": 1.0}, "do": {"change_lane": {"to_lane": 1, "duration_s": 3.0}}}]
    sc = scenario([{"id": "gvt", "lane": 0, "oncoming": True, "gap_m": 200.0, "speed_kmh": v * 3.6,
                    "events": events}], v)
    truths = rollout(sc)
    ys = {round(t.time_s, 6): t.actors[0].y_m for t in truths}
    assert ys[1.0] == pytest.approx(0.0, abs=1e-6)
    assert ys[5.0] == pytest.approx(w, abs=0.1)
    assert all(abs(math.degrees(t.actors[0].heading_rad) - 180.0) < 20.0 for t in truths)
    hit = truths[-1].collision
    assert hit is not None and hit.impact_speed_ms == pytest.approx(2 * v, rel=0.01)
    assert abs(hit.time_s - 200.0 / (2 * v)) < 0.05  # its path is longer by the lane change's few centimetres


def test_pedestrian_walking_toward_the_ego():
    """A pedestrian walking toward the ego along its lane at 5 km/h: contact when the gap closes at the sum."""
    v_ped = 5 / 3.6
    sc = scenario([{"id": "ped", "type": "pedestrian", "lane": 1, "oncoming": True, "gap_m": 40.0,
                    "speed_kmh": 5.0}], 13.8889)
    truths = rollout(sc)
    assert math.cos(truths[0].actors[0].heading_rad) == pytest.approx(-1.0)
    assert abs(truths[-1].collision.time_s - 40.0 / (13.8889 + v_ped)) <= DT + 1e-9


def test_front_to_front_gap_uses_both_lengths():
    """The gap is front bumper to front bumper: centres ``gap + (L_ego + L_truck) / 2`` apart."""
    sc = scenario([{"id": "truck", "type": "truck", "lane": 1, "oncoming": True, "gap_m": 50.0, "speed_kmh": 0.0}])
    first = rollout(sc)[0]
    half = (DIMENSIONS["car"].length_m + DIMENSIONS["truck"].length_m) / 2
    assert first.actors[0].x_m - first.ego.x_m == pytest.approx(50.0 + half)


def test_oncoming_defaults_leave_scenario_hashes_unchanged():
    """``oncoming: false`` is hash-neutral: a scenario written without it hashes as before."""
    plain = scenario([{"id": "lead", "lane": 1, "gap_m": 30.0, "speed_kmh": 20.0}])
    same = scenario([{"id": "lead", "lane": 1, "gap_m": 30.0, "speed_kmh": 20.0, "oncoming": False}])
    other = scenario([{"id": "lead", "lane": 1, "gap_m": 30.0, "speed_kmh": 20.0, "oncoming": True}])
    assert plain.content_hash() == same.content_hash() != other.content_hash()


@pytest.mark.parametrize("actor, field, reason", [
    ({"type": "obstacle", "speed_kmh": 0}, "actors[0]", "an obstacle is static and faces no way"),
    ({"behavior": "idm"}, "actors[0].behavior", "an oncoming actor keeps its speed"),
    ({"ttc_s": 3.0, "speed_kmh": 0, "lane": 1}, None, None),
])
def test_oncoming_checks(tmp_path, actor, field, reason):
    """Bad oncoming actors are one line naming the field; a stationary one placed by ttc_s is fine."""
    base = {"id": "gvt", "lane": 1, "oncoming": True, "gap_m": 60.0, "speed_kmh": 50.0}
    a = {**base, **actor}
    if "ttc_s" in a:
        del a["gap_m"]
    data = {"suite": "s", "scenarios": [{"id": "x", "road": {"lanes": 2}, "ego": {"lane": 1, "speed_kmh": 50},
                                         "actors": [a], "expect": {"baseline": "collision"}}]}
    if field is None:
        parse_suite(data, "s.yaml")
        return
    with pytest.raises(InputError) as err:
        parse_suite(data, "s.yaml")
    assert field in str(err.value) and reason in str(err.value) and "\n" not in str(err.value)


def test_oncoming_needs_a_highway(tmp_path):
    data = {"suite": "s", "scenarios": [{"id": "x", "road": {"kind": "merge", "lanes": 2},
                                         "ego": {"lane": 1, "speed_kmh": 50},
                                         "actors": [{"id": "gvt", "lane": 1, "oncoming": True, "gap_m": 60.0,
                                                     "speed_kmh": 50.0}], "expect": {"baseline": "collision"}}]}
    with pytest.raises(InputError, match=r"actors\[0\]\.oncoming.*needs a highway road"):
        parse_suite(data, "s.yaml")
