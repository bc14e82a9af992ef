"""Scoring and summaries against hand-computed answers on hand-made ground truth."""

from __future__ import annotations

import math

import pytest
from loop_support import approach

from envs.scenario import G_MS2
from testbed.scoring import StepLog, ncap_band, neuroncap_score, score_episode, summarize


def log_of(truths, warn_from_s=None, brake_from_s=None, decel=8.0):
    log = StepLog()
    for t in truths:
        w = warn_from_s is not None and t.time_s >= warn_from_s - 1e-9
        b = brake_from_s is not None and t.time_s >= brake_from_s - 1e-9
        log.append(t, 0.9 if w else 0.1, w, decel if b else 0.0)
    return log


@pytest.mark.parametrize(
    ("test_kmh", "impact_kmh", "band", "points"),
    [
        (50, 0.0, "green", 1.0), (50, 1.9, "green", 1.0), (50, 12.0, "yellow", 0.75), (50, 21.0, "orange", 0.5),
        (50, 32.0, "brown", 0.25), (50, 33.0, "red", 0.0), (80, 25.0, "brown", 0.25),
        (40, 12.0, "orange", 0.5), (40, 22.0, "brown", 0.25), (40, 23.0, "red", 0.0),
        (30, 12.0, "brown", 0.25), (30, 12.5, "red", 0.0), (20, 2.5, "red", 0.0), (10, 1.0, "green", 1.0),
    ],
)
def test_euro_ncap_2026_bands_with_2kmh_tolerance(test_kmh, impact_kmh, band, points):
    assert ncap_band(test_kmh / 3.6, impact_kmh / 3.6) == (band, points)


def test_neuroncap_score():
    assert neuroncap_score(None, 10.0) == 5.0
    assert neuroncap_score(2.5, 10.0) == pytest.approx(3.0)
    assert neuroncap_score(12.0, 10.0) == 0.0


def test_mitigated_collision_scores():
    v0, gap0, a = 20.0, 40.0, 8.0
    baseline = StepLog.passive(approach(v0_ms=v0, gap0_m=gap0))  # contact at 2.0 s, 20 m/s
    # braking from 1.0 s (gap 20 m): contact at v = sqrt(v0² - 2 a 20) = sqrt(80) m/s
    inter = log_of(approach(v0_ms=v0, gap0_m=gap0, brake_from_s=1.0, decel_ms2=a), warn_from_s=0.5, brake_from_s=1.0)
    r = score_episode(baseline, inter, fps=20, expect={"baseline": "collision", "collision": False,
                                                       "ttc_at_warning_s": {"min": 1.6}})
    assert r["baseline"] == {"collision": True, "collision_time_s": 2.0, "impact_speed_ms": 20.0}
    assert r["collision"] and r["impact_speed_ms"] == pytest.approx(math.sqrt(80.0), abs=0.2)
    assert r["first_warning_time_s"] == 0.5 and r["ttc_at_warning_s"] == pytest.approx(1.5)
    assert r["warning_lead_s"] == pytest.approx(1.5) and r["brake_onset_time_s"] == 1.0
    assert r["impact_speed_reduction_ms"] == pytest.approx(20.0 - r["impact_speed_ms"])
    assert r["neuroncap_score"] == pytest.approx(4 * (1 - r["impact_speed_ms"] / 20.0))
    assert (r["ncap_band"], r["ncap_points"]) == ncap_band(20.0, r["impact_speed_ms"])  # scored at the 72 km/h test speed
    assert r["max_decel_ms2"] == pytest.approx(8.0)
    assert r["max_jerk_ms3"] == pytest.approx(8.0 * 20)
    assert not r["false_warning"] and r["false_activation_g"] is None
    assert not r["passed"]
    assert r["failures"] == ["collision: expected false, got true", "ttc_at_warning_s: 1.500, expected >= 1.6"]


def test_false_warning_and_false_activation_on_a_safe_episode():
    safe = approach(v0_ms=20.0, gap0_m=60.0, lead_speed_ms=20.0, duration_s=3.0)
    inter = log_of(approach(v0_ms=20.0, gap0_m=60.0, lead_speed_ms=20.0, duration_s=3.0, brake_from_s=1.0,
                            decel_ms2=3.0), warn_from_s=1.0, brake_from_s=1.0, decel=3.0)
    r = score_episode(StepLog.passive(safe), inter, fps=20, expect={"baseline": "safe", "warning": False,
                                                                   "false_activation_g": {"max": 0.25}})
    assert r["false_warning"] and r["warning_lead_s"] is None and r["ncap_points"] is None
    assert r["false_activation_g"] == pytest.approx(3.0 / G_MS2)
    assert r["failures"] == ["warning: expected false, got true", f"false_activation_g: {3 / G_MS2:.3f}, expected <= 0.25"]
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
