"""bench/anticipation.py: the video-level alarms, the per-family leads (an unwarned crash counts 0) and the issue-11
target checks, on hand-made inputs with hand-computed values."""

import json

import numpy as np
import pytest

import bench.anticipation as bench
from bench.anticipation import FORMAT, crash_leads, family_stats, render, target_checks, video_alarms
from model.anticipator import OperatingPoint


def test_video_alarms_use_the_warning_logic_before_contact():
    # fps 10. clip 0 (positive, toa 8): ≥ 0.5 at frames 3, 5, 6 → plain: first 3, lead 0.5 s; 2-of-2: first 6, 0.2 s.
    # clip 1 (positive, toa 4): only at 4 and 5, i.e. from contact on → unwarned. clip 2 (negative): one spike at
    # 7 → a plain false alarm, not a 2-of-2 one. clip 3 (negative): always low.
    s = np.zeros((4, 10))
    s[0, [3, 5, 6]] = 0.9
    s[1, [4, 5]] = 0.9
    s[2, 7] = 0.6
    s[3] = 0.1
    r = video_alarms(s, np.full(4, 10), np.array([1, 1, 0, 0]), np.array([8, 4, 11, 11]), 10.0,
                     {"plain": OperatingPoint(0.5, 1, 1, 0.0), "2of2": OperatingPoint(0.5, 2, 2, 1.0)})
    assert (r["plain"]["recall"], r["plain"]["false_alarm_rate"]) == (0.5, 0.5)
    assert r["plain"]["mean_lead_s"] == pytest.approx(0.5)
    assert (r["2of2"]["recall"], r["2of2"]["false_alarm_rate"]) == (0.5, 0.0)
    assert r["2of2"]["mean_lead_s"] == pytest.approx(0.2)


def _ep(family, crash, avoided=False, lead=None, false=False):
    return {"family": family, "status": "ok", "baseline_collision": crash, "collision": crash and not avoided,
            "warning_lead_s": lead, "false_warning": false}


def test_family_stats_median_counts_unwarned_crashes_as_zero():
    eps = [_ep("cut-in", True, True, 1.5), _ep("cut-in", True), _ep("cut-in", True, lead=0.4),
           _ep("cut-in", False, false=True), _ep("ccrb", True, lead=-0.1)]
    assert family_stats(eps, "cut-in") == {"crashes": 3, "avoided": 1, "warned": 2, "lead_median_s": 0.4,
                                           "lead_mean_s": pytest.approx(0.95), "safe": 1, "false_warnings": 1}
    assert crash_leads(eps) == [1.5, 0.0, 0.4, 0.0]  # a warning after the baseline's contact anticipates nothing


def _run(episodes):
    crashes = [e for e in episodes if e["baseline_collision"]]
    safe = [e for e in episodes if not e["baseline_collision"]]
    avoided = sum(not e["collision"] for e in crashes)
    false = sum(e["false_warning"] for e in safe)
    overall = {"episodes": len(episodes), "baseline_collisions": len(crashes), "avoided": avoided,
               "avoidance_rate": avoided / len(crashes), "baseline_safe": len(safe), "false_warnings": false,
               "false_warning_rate": false / len(safe), "warning_lead_s": {"mean": None, "p10": None},
               "ncap_points": {"sum": 0.0, "max": 0.0}}
    return {"policy": "p", "anticipator": "a", "seconds": 1.0, "summary": {"overall": overall},
            "episodes": [{**e, "episode_id": str(i)} for i, e in enumerate(episodes)]}


def _closed():
    # cut-in: model leads 1.6, 0 (unwarned), 1.2 → median 1.2; ttc-aeb 0.6, 0.5, 0.8 → median 0.6: +0.6 s, met.
    # ccrb: model 1.0, 1.0 → 1.0; ttc-aeb 0.7, 0.6 → 0.65: +0.35 s, missed.
    model = [_ep("cut-in", True, True, 1.6), _ep("cut-in", True), _ep("cut-in", True, True, 1.2),
             _ep("ccrb", True, True, 1.0), _ep("ccrb", True, lead=1.0), _ep("fa", False, false=True),
             _ep("fa", False, false=True)]
    ttc = [_ep("cut-in", True, lead=0.6), _ep("cut-in", True, True, 0.5), _ep("cut-in", True, lead=0.8),
           _ep("ccrb", True, True, 0.7), _ep("ccrb", True, True, 0.6), _ep("fa", False), _ep("fa", False)]
    return {"format": FORMAT, "demo": {"files": ["scenarios/demo.yaml"],
                                       "runs": {"model": _run(model), "ttc-aeb": _run(ttc)}}}


def test_demo_targets_from_the_episode_lists():
    checks = {name: (ok, text) for name, ok, text in target_checks({"closed": _closed()}, "model")}
    assert checks["demo: avoidance ≥ ttc-aeb's"] == (True, "3/5 vs 3/5")  # a tie meets "at least"
    assert checks["demo: ≤ 1 false warning on the look-alikes"] == (False, "2/2")
    assert checks["demo, cut-in: median lead (unwarned = 0) ≥ ttc-aeb's + 0.5 s"][0] is True
    assert checks["demo, ccrb: median lead (unwarned = 0) ≥ ttc-aeb's + 0.5 s"][0] is False
    assert target_checks({"closed": _closed()}, "objects") == []  # no objects run: nothing claimed
    closed = _closed()
    closed["demo"]["runs"]["model"]["summary"]["overall"]["avoided"] = 2
    assert dict((n, ok) for n, ok, _ in target_checks({"closed": closed}, "model"))["demo: avoidance ≥ ttc-aeb's"] is False


def test_render_skips_older_layouts_and_reports_targets(tmp_path):
    (tmp_path / "closed.json").write_text(json.dumps(_closed()))
    (tmp_path / "offline.json").write_text(json.dumps({"modes": {}}))  # the layout before issue 11
    text = render(tmp_path, tmp_path / "R.md", tmp_path / "no-notes.md")
    assert "Skipped stage files of an older layout: offline.json" in text
    assert "| demo, cut-in: median lead (unwarned = 0) ≥ ttc-aeb's + 0.5 s | **met** (1.20 s vs 0.60 s" in text
    assert "| cut-in | model | 2/3 | 2/3 | 1.20 |" in text


def test_build_time_is_judged_only_on_a_build_that_ran_every_stage():
    fresh = {"checkpoint_bytes": 2_000_000, "json_bytes": 50_000, "build_seconds": {"clips_train": 600.0, "train": 300.0},
             "reused_stages": []}
    text = "\n".join(bench._build_rows({"model": fresh}))
    assert "≤ 45 min for both recipes: **met** (15.0 min)" in text
    slow = {**fresh, "build_seconds": {"clips_train": 2400.0, "train": 600.0}}
    assert "**missed** (50.0 min)" in "\n".join(bench._build_rows({"model": slow}))
    reused = {**fresh, "build_seconds": {"clips_train": 1.0, "train": 0.5}, "reused_stages": ["clips_train", "train"]}
    text = "\n".join(bench._build_rows({"model": reused}))
    assert "≤ 45 min for both recipes: not measured" in text and "not a from-scratch time" in text
