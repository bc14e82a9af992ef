"""Reports: contact geometry, severity, movements, derivation from ground truth, narratives, import, Table-1 stats."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import pytest
from know_support import body, episode, follow_safely, rear_end

from envs.errors import InputError
from model.reports import Report, accident_report, non_accident_report, predicted_report
from model.reports.classes import text_classes
from model.reports.derive import ActorEvent, delta_v, movement, severity_from_delta_v
from model.reports.geometry import analyse_contact, contact_point
from model.reports.importers import read_corpus, read_paper_json, write_corpus
from model.reports.narrative import narrate
from model.reports.stats import severity_table

EGO = body("ego", 0.0, speed_ms=20.0)


def test_rear_end_geometry_front_bumper_and_rear_bumper():
    lead = body("l", 4.8, 0.3)  # 0.2 m overlap, 0.3 m lateral offset: overlap x∈[2.3, 2.5], y∈[-0.7, 1.0]
    c = analyse_contact(EGO, lead)
    assert c.collision_type == "rear_end"
    assert (c.damage_a, c.damage_b) == ("front_bumper", "rear_bumper")
    assert c.point_a_m == pytest.approx((2.4, 0.15))  # centroid of the overlap rectangle


def test_rear_end_offset_hits_a_corner():
    c = analyse_contact(EGO, body("l", 4.9, 1.6))  # overlap y∈[0.6, 1.0]: centroid v = 0.8 = 0.8 of half width
    assert (c.collision_type, c.damage_a, c.damage_b) == ("rear_end", "right_front_corner", "left_rear")


def test_side_swipe_geometry_passenger_side():
    other = body("s", 1.0, 1.9)  # alongside on the right, 0.1 m lateral overlap, 1 m further forward
    c = analyse_contact(EGO, other)
    assert c.collision_type == "side_swipe"
    # overlap x∈[-1.5, 2.5]: centroid u = 0.5 → front half of the ego's right side, rear half of the other's left
    assert (c.damage_a, c.damage_b) == ("front_passenger_side", "left_rear_passenger")


def test_broadside_geometry_driver_side_hit_by_front():
    other = body("b", 0.5, -2.4, math.pi / 2)  # heading +y (to the right), nose 1.1 m into the ego's left side
    c = analyse_contact(EGO, other)
    assert c.collision_type == "broadside"
    assert (c.damage_a, c.damage_b) == ("front_driver_side", "front_bumper")
    assert c.point_a_m == pytest.approx((0.5, -0.45))  # overlap x∈[-0.5, 1.5], y∈[-1.0, 0.1]


def test_head_on_and_hit_object():
    assert analyse_contact(EGO, body("h", 4.9, 0.0, math.pi)).collision_type == "head_on"
    assert analyse_contact(EGO, body("o", 4.9, 0.0, kind="obstacle")).collision_type == "hit_object"


def test_approach_axis_read_before_deep_overlap():
    # 1.5 m deep in after a coarse step with a 0.6 m lateral offset: at contact the lateral overlap (1.4 m) is
    # smaller than the longitudinal one, but the step before shows the bodies approached end to end.
    before, after = body("l", 5.3, 0.6), body("l", 3.5, 0.6)
    assert analyse_contact(EGO, after).collision_type == "side_swipe"
    assert analyse_contact(EGO, after, approach=(EGO, before)).collision_type == "rear_end"


def test_contact_point_of_touching_or_separated_bodies_is_mid_face():
    assert contact_point(EGO, body("l", 5.0, 0.0)) == pytest.approx((2.5, 0.0), abs=0.01)  # exactly touching
    assert contact_point(EGO, body("l", 5.5, 0.6)) == pytest.approx((2.5, 0.3), abs=0.02)  # 0.5 m short of it


def test_delta_v_momentum_split_and_severity_bands():
    assert delta_v(10.0, "ego", "car") == pytest.approx(5.0)  # equal masses: half the relative speed
    assert delta_v(10.0, "ego", "truck") == pytest.approx(10.0 * 12000 / 13500)
    assert delta_v(10.0, "ego", "obstacle") == pytest.approx(10.0)
    assert [severity_from_delta_v(v / 3.6) for v in (2.9, 3.1, 14.9, 15.1, 29.9, 30.1)] == [
        "none", "minor", "minor", "moderate", "moderate", "major"]


def test_movements_from_kinematics_and_events():
    t = [0.0, 1.0, 2.0]
    assert movement([body("x", 0, speed_ms=0.1)] * 3, t) == "stopped"
    assert movement([body("x", 0, speed_ms=v) for v in (20, 17, 14)], t) == "slowing_stopping"  # −3 m/s²
    assert movement([body("x", 0, speed_ms=20, lane_id=1), body("x", 0, 0.5, speed_ms=20, lane_id=1),
                     body("x", 0, 1.6, speed_ms=20, lane_id=2)], t) == "changing_lanes"
    assert movement([body("x", 0, speed_ms=10), body("x", 0, 0, 0.4, speed_ms=10),
                     body("x", 0, 0, 0.8, speed_ms=10)], t) == "making_right_turn"
    assert movement([body("x", 0, speed_ms=20)] * 3, t) == "proceeding_straight"
    ramp = [body("x", 0, 4.0, speed_ms=20, lane_id=0), body("x", 20, 3.5, speed_ms=20, lane_id=0)]
    ramp.append(replace(body("x", 40, 3.2, speed_ms=20, lane_id=2), lane_index=("b", "c", 2)))
    assert movement(ramp, t) == "merging"  # new road segment, 0.8 m across the heading
    crossing = [body("x", 0, y, -math.pi / 2, 14.0, lane_id=0) for y in (30.0, 16.0)]
    crossing.append(replace(body("x", 0, 2.0, -math.pi / 2, 14.0, lane_id=0), lane_index=("ir0", "il2", 0)))
    assert movement(crossing, t) == "proceeding_straight"  # straight through an intersection: no lane change
    assert movement([body("x", 0, speed_ms=20)] * 3, t, [ActorEvent("x", 1.5, "cut_in")]) == "changing_lanes"


def test_accident_report_from_rear_end_trajectory():
    truths = rear_end(v_ms=20.0, gap0_m=30.0, lead_speed_ms=0.0)
    r = accident_report(truths, episode(weather="rain", surface="wet", lighting="night_lit"))
    assert (r.kind, r.collision_type, r.severity) == ("accident", "rear_end", "major")  # Δv = 10 m/s = 36 km/h
    assert r.delta_v_ms == pytest.approx(10.0)
    assert (r.weather, r.lighting, r.roadway_surface) == ("raining", "dark_street_lights", "wet")
    assert [p.movement for p in r.parties] == ["proceeding_straight", "stopped"]
    assert [p.damage_area for p in r.parties] == ["front_bumper", "rear_bumper"]
    assert r.time_s == pytest.approx(1.5)
    assert "lead-17" not in r.narrative  # parties are named by role, never by id


def test_accident_report_severity_follows_closing_speed():
    slow = accident_report(rear_end(v_ms=12.0, gap0_m=10.0, lead_speed_ms=10.0), episode())
    assert slow.delta_v_ms == pytest.approx(1.0) and slow.severity == "minor"  # 2 m/s closing, 3.6 km/h Δv


def test_non_accident_and_predicted_reports():
    safe = non_accident_report(follow_safely(), episode())
    assert safe.kind == "non_accident" and safe.collision_type is None and safe.severity is None
    assert [p.movement for p in safe.parties] == ["proceeding_straight", "proceeding_straight"]
    assert "40.0 m" in safe.narrative
    with pytest.raises(ValueError):
        non_accident_report(rear_end(), episode())
    truths = rear_end(v_ms=20.0)
    pred = predicted_report(truths, episode(), 5)
    assert pred.predicted and pred.collision_type == "rear_end" and pred.delta_v_ms == pytest.approx(10.0)


def test_narratives_deterministic_and_varied():
    a = accident_report(rear_end(), episode())
    assert accident_report(rear_end(), episode()).narrative == a.narrative  # same content → same bytes
    texts = {accident_report(rear_end(v_ms=v), episode(weather=w)).narrative
             for v in (14.0, 16.0, 18.0, 20.0, 22.0, 24.0) for w in ("clear", "rain")}
    first_sentences = {t.split(". ")[0] for t in texts}
    assert len(texts) == 12 and len(first_sentences) >= 2  # phrasing varies, not only the numbers
    assert narrate(a) == narrate(a)


def test_report_json_round_trip_and_bad_field():
    r = accident_report(rear_end(), episode())
    assert Report.from_json(r.to_json()) == r
    bad = json.loads(r.to_json()) | {"severity": "catastrophic"}
    with pytest.raises(InputError) as err:
        Report.from_dict(bad, file="c.jsonl", field="line 3")
    assert str(err.value).startswith("c.jsonl: line 3.severity:")


def test_import_paper_json_and_dmv_records(tmp_path):
    (tmp_path / "accident.json").write_text(json.dumps(["The AV was rear-ended.", {"text": "A car side-swiped it."}]))
    (tmp_path / "non_accident.json").write_text(json.dumps(["The vehicle kept a safe distance."]))
    (tmp_path / "dmv.csv").write_text(
        "Manufacturer,Weather,Lighting,Roadway Surface,Roadway Conditions,Movement Preceding Collision (Vehicle 1),"
        "Movement Preceding Collision (Vehicle 2),Type of Collision,Damage Area,Severity,Other Associated Factors\n"
        "Acme AV,Clear,Dark-Street Lights,Dry,Usual,Stopped,Proceeding Straight,Rear End,Rear Bumper,Minor,"
        "None Apparent\n"
        "Acme AV,Raining,Daylight,Wet,Construction;Reduced Roadway Width,Slowing/Stopping,Changing Lanes,"
        "Sideswipe,Left Rear,Moderate,Stop & Go Traffic\n")
    reports = read_corpus([tmp_path])  # folder: sorted files accident.json, dmv.csv, non_accident.json
    assert [r.kind for r in reports] == ["accident", "accident", "accident", "accident", "non_accident"]
    dmv = reports[2:4]
    assert dmv[0].collision_type == "rear_end" and dmv[0].lighting == "dark_street_lights"
    assert [p.movement for p in dmv[0].parties] == ["stopped", "proceeding_straight"]
    assert dmv[1].roadway_conditions == ("construction", "reduced_width")
    assert dmv[1].other_factors == ("stop_and_go_traffic",) and dmv[1].collision_type == "side_swipe"
    assert "Acme" not in "".join(r.to_json() for r in dmv)  # columns outside the form are not carried
    write_corpus(reports, tmp_path / "out" / "c.jsonl")
    assert read_corpus([tmp_path / "out" / "c.jsonl"]) == reports
    assert read_paper_json(tmp_path / "accident.json", kind="non_accident")[0].kind == "non_accident"


def test_dmv_unknown_value_names_record_and_column(tmp_path):
    (tmp_path / "dmv.json").write_text(json.dumps([{"Weather": "Clear"}, {"Weather": "Sunny"}]))
    with pytest.raises(InputError) as err:
        read_corpus([tmp_path / "dmv.json"])
    assert str(err.value).startswith(f"{tmp_path / 'dmv.json'}: records[1].Weather: unknown value 'Sunny'")


def test_severity_table_counts_by_hand():
    mk = lambda sev, weather, moves: Report(kind="accident", severity=sev, weather=weather,  # noqa: E731
                                            parties=tuple(__import__("model.reports.schema", fromlist=["Party"])
                                                          .Party(movement=m) for m in moves))
    reports = [mk("minor", "clear", ["stopped", "proceeding_straight"]), mk("minor", "clear", ["stopped"]),
               mk("major", "raining", ["stopped"]), Report(kind="non_accident", weather="clear"),
               Report(kind="accident", weather="clear")]
    t = severity_table(reports)
    assert (t.n_reports, t.n_skipped) == (3, 2)
    assert t.rows["Weather"] == {"clear": {"none": 0, "minor": 2, "moderate": 0, "major": 0},
                                 "raining": {"none": 0, "minor": 0, "moderate": 0, "major": 1}}
    assert t.rows["Movement"]["stopped"] == {"none": 0, "minor": 2, "moderate": 0, "major": 1}
    row = next(r for r in t.to_dict()["factors"]["Movement"] if r["value"] == "stopped")
    assert row["total"] == 3 and row["percent"]["minor"] == pytest.approx(66.67)
    assert list(t.rows["Movement"]) == ["stopped", "proceeding_straight"]  # the form's order


def test_text_classes_groups_dedups_and_skips_predicted():
    acc = accident_report(rear_end(), episode())
    safe = non_accident_report(follow_safely(), episode())
    pred = predicted_report(rear_end(), episode(), 3)
    classes = text_classes([acc, acc, safe, pred], per_type=True)
    assert list(classes) == ["non_accident", "accident", "accident:rear_end"]
    assert classes["accident"] == [acc.narrative] and classes["accident:rear_end"] == [acc.narrative]
    assert len(text_classes([acc, safe, pred], include_predicted=True)["accident"]) == 2
    with pytest.raises(InputError):
        text_classes([acc])


def test_other_factors_from_conditions_and_traffic():
    stationary = accident_report(rear_end(lead_speed_ms=0.0), episode())
    assert stationary.other_factors == ("none_apparent",)  # a parked-still target is not stop & go
    braking = rear_end(v_ms=20.0, gap0_m=30.0, lead_speed_ms=0.0)
    braking[0] = replace(braking[0], actors=(replace(braking[0].actors[0], speed_ms=8.0),))  # it was moving
    foggy = accident_report(braking, episode(weather="fog", family="merge"))
    assert foggy.other_factors == ("vision_obscurement", "entering_leaving_ramp", "stop_and_go_traffic")


@pytest.mark.parametrize("scenario_id, party, move, collision", [
    ("cpna-25pct-40kmh", "pedestrian", "crossing", "vehicle_pedestrian"),
    ("cpla-50pct-40kmh", "pedestrian", "walking_along", "vehicle_pedestrian"),
    ("cbna-50pct-40kmh", "bicycle", "crossing", "broadside"),
    ("cbla-50pct-40kmh", "bicycle", "riding", "rear_end"),
    ("cmrs-40kmh", "motorcycle", "stopped", "rear_end")])
def test_vru_accident_reports_name_party_types_and_movements(scenario_id, party, move, collision):
    """Rollouts of the VRU catalogue become OL 316 reports with the pedestrian, bicyclist or motorcyclist party,
    its movement and the collision type; the narrative names the road user."""
    from pathlib import Path

    from envs.loop import episode_steps
    from envs.suite import load_suite

    sc = load_suite(Path(__file__).resolve().parents[2] / "scenarios" / "vru.yaml").get(scenario_id)
    steps = list(episode_steps(sc, 0))
    report = accident_report([s.truth for s in steps], steps[0].episode)
    other = report.parties[1]
    assert (other.kind, other.movement, report.collision_type) == (party, move, collision)
    noun = {"pedestrian": "pedestrian", "bicycle": "bicyclist", "motorcycle": "motorcycle"}[party]
    assert noun in report.narrative
