"""Scoring and summaries against hand-computed answers on hand-made ground truth, and the Euro NCAP 2026 bands
against the official rating code's own cases (Euro-NCAP/euroncap_rating_2026,
``tests/crash_avoidance/test_impact_speed_tolerance.py``: measured colours, no tolerance)."""

from __future__ import annotations

import dataclasses
import math

import pytest
import yaml
from loop_support import BrakingDriver, approach

from envs.brake import BrakeConfig
from envs.errors import InputError
from envs.loop import rollout
from envs.scenario import G_MS2, Scenario
from envs.suite import load_suite
from testbed.runner import plan_episodes
from testbed.scoring import (
    FMVSS127_FALSE_ACTIVATION_G,
    OUTCOMES,
    StepLog,
    check_expect,
    classify_outcome,
    false_activation_g,
    ncap_band,
    ncap_kpi,
    ncap_row_kmh,
    neuroncap_score,
    outcome_label,
    outcome_of,
    score_episode,
    summarize,
    summarize_group,
)


def log_of(truths, warn_from_s=None, brake_from_s=None, decel=8.0):
    log = StepLog()
    for t in truths:
        w = warn_from_s is not None and t.time_s >= warn_from_s - 1e-9
        b = brake_from_s is not None and t.time_s >= brake_from_s - 1e-9
        log.append(t, 0.9 if w else 0.1, w, decel if b else 0.0)
    return log


GREEN, YELLOW, ORANGE, BROWN, RED = ("green", 1.0), ("yellow", 0.75), ("orange", 0.5), ("brown", 0.25), ("red", 0.0)

# The official code's 60 km/h CMRs table (v_rel_impact, km/h): its band-edge cases and the measured ("true") colour
# of every case of its tolerance table; the CCRb NOT_RED cases (29 brown, 31 red). An edge belongs to the band
# above, green is the single point 0, and 1.9 km/h is yellow (the 2 km/h tolerance only accepts a predicted green).
OFFICIAL_60_KMH = [
    (0.0, GREEN), (0.01, YELLOW), (9.99, YELLOW), (10.0, ORANGE), (19.99, ORANGE), (20.0, BROWN), (29.99, BROWN),
    (30.0, RED), (1.9, YELLOW), (2.0, YELLOW), (5.0, YELLOW), (7.9, YELLOW), (8.0, YELLOW), (11.9, ORANGE),
    (12.0, ORANGE), (17.9, ORANGE), (18.0, ORANGE), (21.9, BROWN), (22.0, BROWN), (28.1, BROWN), (29.9, BROWN),
    (31.9, RED), (32.0, RED), (40.0, RED), (29.0, BROWN), (31.0, RED),
]


@pytest.mark.parametrize(("impact_kmh", "expected"), OFFICIAL_60_KMH)
def test_v_rel_impact_at_60_kmh_is_the_official_measured_colour(impact_kmh, expected):
    assert ncap_band(60 / 3.6, impact_kmh / 3.6) == expected
    assert ncap_band(60 / 3.6, impact_kmh / 3.6, "v_rel_impact") == expected


@pytest.mark.parametrize(
    ("test_kmh", "impact_kmh", "expected"),
    [
        # 10 and 20 km/h: green only if avoided, any impact red (the official two-band tables: 0.01 is red)
        (10, 0.0, GREEN), (10, 0.01, RED), (10, 1.0, RED), (20, 0.0, GREEN), (20, 0.01, RED), (20, 2.5, RED),
        # 30 km/h: brown 0 < v < 10, red from 10
        (30, 0.0, GREEN), (30, 0.01, BROWN), (30, 9.99, BROWN), (30, 10.0, RED),
        # 40 km/h: orange 0 < v < 10, brown 10 <= v < 20, red from 20
        (40, 0.01, ORANGE), (40, 9.99, ORANGE), (40, 10.0, BROWN), (40, 19.99, BROWN), (40, 20.0, RED),
        # 50 km/h and above: the 60 km/h table
        (50, 0.01, YELLOW), (50, 10.0, ORANGE), (50, 20.0, BROWN), (50, 30.0, RED), (80, 25.0, BROWN),
        (130, 30.0, RED),
    ],
)
def test_v_rel_impact_rows(test_kmh, impact_kmh, expected):
    assert ncap_band(test_kmh / 3.6, impact_kmh / 3.6) == expected


@pytest.mark.parametrize(("test_kmh", "row"), [(10, 10), (20, 20), (40, 40), (60, 50), (130, 50), (5, 10), (0, 10),
                                               (35, 30), (45, 40), (55, 50), (49.99, 40), (25, 20), (15, 10)])
def test_off_grid_test_speeds_take_the_row_at_or_below_them(test_kmh, row):
    """No half-to-even rounding: 35 and 45 km/h both go down (round() sent 35 up to 40 and 45 down to 40)."""
    assert ncap_row_kmh(test_kmh / 3.6) == row


def test_off_grid_bands_at_45_and_55_kmh():
    assert ncap_band(45 / 3.6, 5 / 3.6) == ORANGE and ncap_band(45 / 3.6, 10 / 3.6) == BROWN  # the 40 row
    assert ncap_band(55 / 3.6, 5 / 3.6) == YELLOW and ncap_band(55 / 3.6, 30 / 3.6) == RED  # the 50 row
    assert ncap_band(35 / 3.6, 5 / 3.6) == BROWN  # the 30 row


@pytest.mark.parametrize("test_kmh", [10, 20, 40, 60])
def test_v_impact_is_green_only_when_avoided(test_kmh):
    """Avoidance-only tests (CCFtap, CCCscp...): the official code scores 1.5 km/h red, tolerance or not."""
    assert ncap_band(test_kmh / 3.6, 0.0, "v_impact") == GREEN
    for impact_kmh in (0.01, 1.5, 9.0, 50.0):
        assert ncap_band(test_kmh / 3.6, impact_kmh / 3.6, "v_impact") == RED


@pytest.mark.parametrize(("reduction_kmh", "expected"), [
    (0.0, RED), (5.0, RED), (10.0, RED), (11.0, ORANGE), (20.0, ORANGE), (20.01, GREEN), (30.0, GREEN),
    (30.01, RED), (50.0, RED)])
def test_v_reduction_bands(reduction_kmh, expected):
    """Mitigation-only tests (CCFhos/hol): an edge belongs to the band below; the official code scores 11 km/h
    orange, and a reduction above 30 km/h red (as coded)."""
    assert ncap_band(50 / 3.6, (50 - reduction_kmh) / 3.6, "v_reduction") == expected


@pytest.mark.parametrize(("ttc_s", "expected"), [(1.69, RED), (1.70, GREEN), (1.71, GREEN), (3.0, GREEN), (None, RED)])
def test_fcw_ttc_band(ttc_s, expected):
    """The warning band: green >= 1.7 s, a warning at exactly 1.70 s is green (official test); no warning is red."""
    assert ncap_band(60 / 3.6, 10.0, "fcw_ttc", ttc_at_warning_s=ttc_s) == expected


def test_unknown_kpi_is_refused():
    with pytest.raises(ValueError, match="unknown Euro NCAP KPI"):
        ncap_band(60 / 3.6, 0.0, "v_rel")


def test_kpi_per_family_and_the_stated_kpi():
    assert [ncap_kpi(f) for f in ("ccrs", "ccrm", "ccrb", "ccrb2026", "cut-in", "cut-out", "merge")] == ["v_rel_impact"] * 7
    assert ncap_kpi("crossing") == "v_impact" and ncap_kpi("nhtsa-fcw") is None
    assert ncap_kpi("custom") == "v_rel_impact" and ncap_kpi(None) == "v_rel_impact"
    assert ncap_kpi("ccrs", {"baseline": "collision", "nhtsa_fcw": {"ttc_s": 2.1, "required": 5}}) is None
    assert ncap_kpi("crossing", {"baseline": "collision", "ncap": {"kpi": "v_reduction", "protocol": 2026}}) == "v_reduction"


def test_neuroncap_score():
    assert neuroncap_score(None, 10.0) == 5.0
    assert neuroncap_score(2.5, 10.0) == pytest.approx(3.0)
    assert neuroncap_score(12.0, 10.0) == 0.0


def test_neuroncap_score_against_a_zero_speed_baseline_contact():
    """v_r = 0 (the baseline only touched): avoiding it scores 5, any contact 0 (nothing was reduced)."""
    assert neuroncap_score(None, 0.0) == 5.0
    assert neuroncap_score(0.0, 0.0) == 0.0
    assert neuroncap_score(1.0, 0.0) == 0.0


def test_mitigated_collision_scores():
    v0, gap0, a = 20.0, 40.0, 8.0
    baseline = StepLog.passive(approach(v0_ms=v0, gap0_m=gap0))  # contact at 2.0 s, 20 m/s
    # braking from 1.0 s (gap 20 m): contact at v = sqrt(v0² - 2 a 20) = sqrt(80) m/s
    inter = log_of(approach(v0_ms=v0, gap0_m=gap0, brake_from_s=1.0, decel_ms2=a), warn_from_s=0.5, brake_from_s=1.0)
    r = score_episode(baseline, inter, fps=20, expect={"baseline": "collision", "collision": False,
                                                       "ttc_at_warning_s": {"min": 1.6}})
    assert r["baseline"] == {"collision": True, "collision_time_s": 2.0, "impact_speed_ms": 20.0}
    assert r["collision"] and r["impact_speed_ms"] == pytest.approx(math.sqrt(80.0), abs=0.2)
    assert r["outcome"] == "mitigated"
    assert r["first_warning_time_s"] == 0.5 and r["ttc_at_warning_s"] == pytest.approx(1.5)
    assert r["warning_lead_s"] == pytest.approx(1.5) and r["brake_onset_time_s"] == 1.0
    assert r["impact_speed_reduction_ms"] == pytest.approx(20.0 - r["impact_speed_ms"])
    assert r["neuroncap_score"] == pytest.approx(4 * (1 - r["impact_speed_ms"] / 20.0))
    # 72 km/h test speed: the 50 km/h row; 3.6 * sqrt(80) = 32.2 km/h >= 30 is red
    assert (r["ncap_kpi"], r["ncap_row_kmh"], r["ncap_band"], r["ncap_points"]) == ("v_rel_impact", 50, "red", 0.0)
    assert r["max_decel_ms2"] == pytest.approx(8.0)
    assert r["max_jerk_ms3"] == pytest.approx(8.0 * 20)
    assert not r["false_warning"] and r["false_activation_g"] is None
    assert not r["passed"]
    assert r["failures"] == ["collision: expected false, got true", "ttc_at_warning_s: 1.500, expected >= 1.6"]


def test_one_outcome_vocabulary_from_the_two_runs_impact_speeds():
    assert OUTCOMES == ("avoided", "mitigated", "collided", "induced", "safe")
    assert [classify_outcome(b, i) for b, i in ((10.0, None), (10.0, 4.0), (10.0, 10.0), (None, 3.0), (None, None))] \
        == list(OUTCOMES)
    entry = {"status": "ok", "collision": True, "impact_speed_ms": 4.0,
             "baseline": {"collision": True, "impact_speed_ms": 10.0}}
    assert outcome_of(entry) == "mitigated" and outcome_label(entry) == "mitigated 4.0 m/s"  # a version-1 entry
    assert outcome_of({**entry, "outcome": "collided"}) == "collided"  # the stored field wins
    assert outcome_of({"status": "error"}) is None and outcome_label({"status": "error"}) == "error"
    assert outcome_label(None) == "missing"


def test_mitigated_collision_band_by_hand():
    """Braking at 8 m/s² from 0.8 s (gap 24 m): contact at sqrt(20² - 2*8*24) = 4 m/s = 14.4 km/h, orange at 72 km/h;
    the same collision in a crossing (v_impact) is red, and an NHTSA FCW scenario earns no Euro NCAP points."""
    baseline = StepLog.passive(approach(v0_ms=20.0, gap0_m=40.0))
    inter = log_of(approach(v0_ms=20.0, gap0_m=40.0, brake_from_s=0.8, decel_ms2=8.0), brake_from_s=0.8)
    r = score_episode(baseline, inter, fps=20, family="ccrs")
    assert r["impact_speed_ms"] == pytest.approx(4.0, abs=0.2)
    assert (r["ncap_kpi"], r["ncap_row_kmh"], r["ncap_band"], r["ncap_points"]) == ("v_rel_impact", 50, "orange", 0.5)
    crossing = score_episode(baseline, inter, fps=20, family="crossing")
    assert (crossing["ncap_kpi"], crossing["ncap_row_kmh"], crossing["ncap_band"], crossing["ncap_points"]) == (
        "v_impact", None, "red", 0.0)
    fcw = score_episode(baseline, inter, fps=20, family="nhtsa-fcw")
    assert (fcw["ncap_kpi"], fcw["ncap_band"], fcw["ncap_points"]) == (None, None, None)
    assert fcw["neuroncap_score"] == pytest.approx(r["neuroncap_score"])
    avoided = score_episode(baseline, log_of(approach(v0_ms=20.0, gap0_m=40.0, brake_from_s=0.5, decel_ms2=8.0),
                                             brake_from_s=0.5), fps=20, family="crossing")  # needs 25 m, has 30
    assert not avoided["collision"] and (avoided["ncap_band"], avoided["ncap_points"]) == GREEN


def test_nominal_row_scores_a_perturbation_variant():
    """At 35 km/h, 5 km/h relative impact is brown (30 row); as the -5 km/h variant of a 40 km/h test, orange."""
    baseline = StepLog.passive(approach(v0_ms=35 / 3.6, gap0_m=20.0))
    inter = log_of(approach(v0_ms=35 / 3.6, gap0_m=20.0, brake_from_s=0.0, decel_ms2=2.3), brake_from_s=0.0)
    assert inter.collision.impact_speed_ms == pytest.approx(math.sqrt((35 / 3.6) ** 2 - 2 * 2.3 * 20.0), abs=0.2)  # 5.7 km/h
    own = score_episode(baseline, inter, fps=20, family="ccrs")
    assert (own["ncap_row_kmh"], own["ncap_band"]) == (30, "brown")
    variant = score_episode(baseline, inter, fps=20, family="ccrs", ncap_test_speed_ms=40 / 3.6)
    assert (variant["ncap_row_kmh"], variant["ncap_band"], variant["test_speed_ms"]) == (40, "orange", 35 / 3.6)


def test_plan_gives_perturbation_variants_their_nominal_speed(tmp_path):
    entry = {"id": "ccrs-{speed_kmh}", "family": "ccrs", "matrix": {"ego.speed_kmh": [40, 45]},
             "actors": [{"id": "target", "lane": 0, "gap_m": 40.0, "speed_kmh": 0}], "expect": {"baseline": "collision"},
             "perturb": {"ego.speed_kmh": [-5, 5], "actors.target.gap_m": [10]}}
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump({"suite": "s", "scenarios": [{**entry, "ego": {"speed_kmh": 40}}]}))
    jobs = plan_episodes([load_suite(path)])
    got = {j.scenario.id: (j.scenario.ego.speed_kmh, None if j.ncap_test_speed_ms is None else j.ncap_test_speed_ms * 3.6)
           for j in jobs}
    assert got == {
        "ccrs-40": (40, None), "ccrs-40~speed_kmh-5": (35, pytest.approx(40)), "ccrs-40~speed_kmh+5": (45, pytest.approx(40)),
        "ccrs-40~gap_m+10": (40, pytest.approx(40)),
        "ccrs-45": (45, None), "ccrs-45~speed_kmh-5": (40, pytest.approx(45)), "ccrs-45~speed_kmh+5": (50, pytest.approx(45)),
        "ccrs-45~gap_m+10": (45, pytest.approx(45)),
    }
    assert [ncap_row_kmh(j.ncap_test_speed_ms or j.scenario.ego.speed_kmh / 3.6) for j in jobs] == [40] * 8


def test_expect_ncap_block(tmp_path):
    def load(ncap):
        path = tmp_path / "s.yaml"
        path.write_text(yaml.safe_dump({"suite": "s", "scenarios": [
            {"id": "a", "ego": {"speed_kmh": 50}, "expect": {"baseline": "collision", "ncap": ncap}}]}))
        return load_suite(path).scenarios[0]

    assert load({"kpi": "v_reduction"}).expect.ncap.model_dump() == {"kpi": "v_reduction", "protocol": 2026}
    assert load({"kpi": "fcw_ttc", "protocol": 2026}).expect.ncap.kpi == "fcw_ttc"
    for bad in ({"kpi": "v_rel"}, {"kpi": "v_impact", "protocol": 2023}, {"kpi": "v_impact", "tolerance_kmh": 2},
                {"protocol": 2026}):
        with pytest.raises(InputError):
            load(bad)


def test_false_activation_is_what_the_brake_adds_to_the_driver():
    """max over steps of max(0, brake - driver) / g: 5 m/s² over a driver's 3 is 2/g; 2 under 3 adds nothing."""
    safe = approach(v0_ms=20.0, gap0_m=60.0, lead_speed_ms=20.0, duration_s=1.0)

    def with_decels(brake, driver):
        return [dataclasses.replace(t, brake_decel_ms2=brake, driver_decel_ms2=driver) for t in safe]

    assert false_activation_g(with_decels(5.0, 3.0)) == pytest.approx(2.0 / G_MS2)
    assert false_activation_g(with_decels(2.0, 3.0)) == 0.0
    assert false_activation_g(with_decels(4.0, 0.0)) == pytest.approx(4.0 / G_MS2)
    r = score_episode(StepLog.passive(safe), log_of(with_decels(5.0, 3.0)), fps=20, expect={"baseline": "safe"})
    assert r["false_activation_g"] == pytest.approx(2.0 / G_MS2)


def test_false_activation_of_a_braking_driver_in_the_environment():
    """The closed loop: a driver braking at 3 m/s² and a 5 m/s² AEB demand (ideal brake): the AEB adds 2 m/s²."""
    sc = Scenario.model_validate({"id": "t", "fps": 20, "physics_hz": 100, "duration_s": 1.0,
                                  "ego": {"lane": 1, "speed_kmh": 72.0}, "expect": {"baseline": "safe"}})
    base = rollout(sc, driver=BrakingDriver(3.0))
    truths = rollout(sc, demand=lambda t: 5.0, brake=BrakeConfig.ideal(), driver=BrakingDriver(3.0))
    r = score_episode(StepLog.passive(base), log_of(truths, brake_from_s=0.0, decel=5.0), fps=20, expect={"baseline": "safe"})
    assert r["false_activation_g"] == pytest.approx(2.0 / G_MS2)
    assert r["max_decel_ms2"] == pytest.approx(5.0, abs=1e-6)
    assert score_episode(StepLog.passive(base), StepLog.passive(base), fps=20)["false_activation_g"] == 0.0


def test_fmvss127_limit_fails_at_exactly_0_25_g_in_the_check_and_the_summary():
    at_limit = {"collision": False, "baseline": {"collision": False}, "false_activation_g": FMVSS127_FALSE_ACTIVATION_G}
    assert check_expect(at_limit, False, {"baseline": "safe", "false_activation_g": {"max": 0.25}}) == [
        "false_activation_g: 0.250, expected < 0.25"]
    assert check_expect({**at_limit, "false_activation_g": 0.2499}, False, {"false_activation_g": {"max": 0.25}}) == []
    safe = approach(v0_ms=20.0, gap0_m=60.0, lead_speed_ms=20.0, duration_s=1.0)
    braking = [dataclasses.replace(t, brake_decel_ms2=0.25 * G_MS2) for t in safe]
    r = score_episode(StepLog.passive(safe), log_of(braking), fps=20,
                      expect={"baseline": "safe", "false_activation_g": {"max": 0.25}})
    assert r["false_activation_g"] == 0.25 and not r["passed"]
    episode = {**r, "status": "ok", "suite": "s", "family": "false-alarm", "scenario_id": "a"}
    assert summarize_group([episode])["false_activations"] == 1


def test_false_warning_and_false_activation_on_a_safe_episode():
    safe = approach(v0_ms=20.0, gap0_m=60.0, lead_speed_ms=20.0, duration_s=3.0)
    inter = log_of(approach(v0_ms=20.0, gap0_m=60.0, lead_speed_ms=20.0, duration_s=3.0, brake_from_s=1.0,
                            decel_ms2=3.0), warn_from_s=1.0, brake_from_s=1.0, decel=3.0)
    r = score_episode(StepLog.passive(safe), inter, fps=20, expect={"baseline": "safe", "warning": False,
                                                                   "false_activation_g": {"max": 0.25}})
    assert r["false_warning"] and r["warning_lead_s"] is None and r["ncap_points"] is None
    assert r["false_activation_g"] == pytest.approx(3.0 / G_MS2)
    assert r["failures"] == ["warning: expected false, got true", f"false_activation_g: {3 / G_MS2:.3f}, expected < 0.25"]
    quiet = score_episode(StepLog.passive(safe), StepLog.passive(safe), fps=20, expect={"baseline": "safe"})
    assert quiet["passed"] and not quiet["false_warning"] and quiet["false_activation_g"] == 0.0
    assert quiet["min_ttc_s"] is None and quiet["min_gap_m"] == pytest.approx(60.0)


def test_baseline_expectation_is_checked():
    safe = StepLog.passive(approach(v0_ms=20.0, gap0_m=60.0, lead_speed_ms=20.0, duration_s=1.0))
    r = score_episode(safe, safe, fps=20, expect={"baseline": "collision"})
    assert r["failures"] == ["baseline: expected collision, got safe (the scenario does not test what it claims)"]


def _episode(suite, family, scenario_id, base_hit, hit, lead=None, fw=False, ttc=None, passed=True, fa=0.0, trial=0):
    return {"episode_id": f"{suite}/{scenario_id}@t{trial}", "suite": suite, "family": family, "scenario_id": scenario_id,
            "status": "ok", "passed": passed, "collision": hit, "baseline": {"collision": base_hit},
            "warning_lead_s": lead, "false_warning": fw, "false_activation_g": None if base_hit else fa,
            "impact_speed_reduction_ms": (5.0 if hit else 10.0) if base_hit else None,
            "ncap_points": (0.5 if hit else 1.0) if base_hit else None,
            "neuroncap_score": (2.0 if hit else 5.0) if base_hit else None, "ttc_at_warning_s": ttc}


def test_summary_rates_and_nhtsa_fcw_five_of_seven():
    eps = [
        _episode("s", "ccrs", "a", True, False, lead=2.0),
        _episode("s", "ccrs", "b", True, True, lead=1.0, passed=False),
        _episode("s", "ccrs", "c", True, False, lead=3.0),
        _episode("s", "false-alarm", "d", False, False, fw=True, fa=0.3),
        _episode("s", "false-alarm", "e", False, False),
    ]
    eps += [_episode("s", "fcw", "f", True, False, ttc=2.2 if i < 5 else 1.9, trial=i) for i in range(7)]
    eps += [_episode("s", "fcw", "g", True, False, ttc=2.2 if i < 4 else 1.9, trial=i) for i in range(7)]
    fcw = {"ttc_s": 2.1, "required": 5}
    s = summarize(eps, {("s", "f"): {"nhtsa_fcw": fcw}, ("s", "g"): {"nhtsa_fcw": fcw}, ("s", "a"): {}})
    o = s["overall"]
    assert (o["episodes"], o["baseline_collisions"], o["avoided"], o["failed"]) == (19, 17, 16, 1)
    assert o["avoidance_rate"] == pytest.approx(16 / 17) and o["false_warning_rate"] == 0.5
    assert o["false_activations"] == 1
    ccrs = s["suites"]["s"]["families"]["ccrs"]
    assert ccrs["warning_lead_s"] == {"n": 3, "mean": 2.0, "median": 2.0, "p10": pytest.approx(1.2)}
    assert ccrs["ncap_points"] == {"sum": 2.5, "max": 3.0, "mean": pytest.approx(2.5 / 3)}
    assert [(v["scenario_id"], v["met"], v["passed"]) for v in s["nhtsa_fcw"]] == [("f", 5, True), ("g", 4, False)]
    assert s["suites"]["s"]["families"]["fcw"]["nhtsa_fcw"] == {"scenarios": 2, "passed": 1}
    assert not o["all_passed"]


def test_vru_classes_take_their_euro_ncap_kpi():
    """Every VRU and motorcycle class of scenarios/vru.yaml is scored by v_rel_impact, except its CPLA/CBLA FCW
    rows, which state fcw_ttc."""
    from pathlib import Path

    suite = load_suite(Path(__file__).resolve().parents[2] / "scenarios" / "vru.yaml")
    kpis = {sc.id: ncap_kpi(sc.family, sc.expect) for sc in suite.scenarios if sc.family != "false-alarm"}
    assert {k for sid, k in kpis.items() if "-fcw-" in sid} == {"fcw_ttc"}
    assert {k for sid, k in kpis.items() if "-fcw-" not in sid} == {"v_rel_impact"}
    assert sum("-fcw-" in sid for sid in kpis) == 8
