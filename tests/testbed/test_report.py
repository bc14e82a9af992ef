"""``report.html``: figures of the failing episodes (all on request), SVG figures placed where their data says,
and a summary table that scrolls instead of running off a 1300 px window (measured in headless Chromium)."""

import re

import numpy as np
import pytest

from envs.errors import InputError
from testbed.browser import chromium, probe_page
from testbed.figures import BOXES, episode_svg, limits, nice_ticks
from testbed.report import build_report
from testbed.results import atomic_write, dumps, file_stem, read_episode_csv, write_episode_csv
from testbed.scoring import StepLog, score_episode, summarize
from tests.loop_support import approach


def _logs() -> tuple[StepLog, StepLog]:
    """Baseline: 20 m/s into a stopped lead 40 m ahead (contact at 2 s); intervention: 8 m/s² from 0.5 s (stops)."""
    baseline = StepLog.passive(approach())
    intervention = StepLog()
    for t in approach(brake_from_s=0.5, decel_ms2=8.0):
        intervention.append(t, 0.9 if t.time_s >= 0.5 else 0.1, t.time_s >= 0.5, t.brake_demand_ms2)
    return baseline, intervention


def _run(folder, episodes: int = 6):
    """A run folder of ``episodes`` hand-made episodes, every second one failing an expectation."""
    baseline, intervention = _logs()
    entries = []
    for i in range(episodes):
        expect = {"baseline": "collision"} | ({"warning_lead_s": {"min": 5.0}} if i % 2 else {})
        eid = f"hand/ep-{i}"
        entry = {"episode_id": eid, "suite": "hand", "scenario_id": f"ep-{i}", "family": "ccrs", "trial": 0,
                 "seed": i, "params": {}, "status": "ok", "error": None, "alerts": [],
                 "duration_s": intervention.truths[-1].time_s,
                 **score_episode(baseline, intervention, 20, expect, family="ccrs")}
        entry["baseline"]["duration_s"] = baseline.truths[-1].time_s
        write_episode_csv(folder / "episodes" / f"{file_stem(eid)}.csv.gz", baseline, intervention)
        entries.append(entry)
    doc = {"schema_version": 2, "testbed_version": "test", "created": "now", "suites": [], "policy": "ttc-aeb",
           "anticipator": "ttc-oracle", "driver": None, "seed": 0, "episodes": entries,
           "summary": summarize(entries, {})}
    atomic_write(folder / "results.json", dumps(doc).encode())
    return folder, entries


def test_only_failing_episodes_are_plotted_unless_all_are_asked_for(tmp_path):
    out, entries = _run(tmp_path)
    assert [e["passed"] for e in entries] == [True, False] * 3
    page = build_report(out).read_text()
    assert page.count('<svg class="fig"') == 3 and page.count('<details class="ep"') == 3
    assert "3 passing episodes are summarised" in page
    for i in (1, 3, 5):  # each failing episode's own figure, in its own section
        section = page.split(f'id="{file_stem(f"hand/ep-{i}")}"')[1].split("</section>")[0]
        assert f"<title>hand/ep-{i} plots</title>" in section
    page = build_report(out, plots="all").read_text()
    assert page.count('<svg class="fig"') == 6 and "passing episodes are summarised" not in page
    with pytest.raises(InputError, match="unknown choice 'some'"):
        build_report(out, plots="some")


def test_nice_ticks():
    assert nice_ticks(0.0, 10.0) == [0.0, 2.0, 4.0, 6.0, 8.0, 10.0]
    assert nice_ticks(-0.3, 6.3) == [0.0, 2.0, 4.0, 6.0]
    assert nice_ticks(0.0, 1.15) == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert nice_ticks(3.0, 3.0) == [3.0]


def test_figure_puts_the_data_where_the_axes_say(tmp_path):
    baseline, intervention = _logs()
    write_episode_csv(tmp_path / "e.csv.gz", baseline, intervention)
    rows = read_episode_csv(tmp_path / "e.csv.gz")
    entry = {"episode_id": "hand/e", **score_episode(baseline, intervention, 20, {"baseline": "collision"})}
    svg = episode_svg(rows, entry)
    # the time axis spans 5% beyond both ends of the longer run; the speed axis the data with 5% margins
    t_end = max(baseline.truths[-1].time_s, intervention.truths[-1].time_s)
    speeds = [t.ego.speed_ms for t in baseline.truths + intervention.truths]
    lo, hi = limits(np.array(speeds))
    x0, y0, w, h = BOXES[0]
    px = x0 + (0.05 * t_end) / (1.1 * t_end) * w  # t = 0
    py = y0 + h - (20.0 - lo) / (hi - lo) * h  # 20 m/s at t = 0
    paths = re.findall(r'<path d="(M[^"]*)" stroke="#1565c0"', svg)
    assert paths[0].startswith(f"M{px:.1f} {py:.1f}")  # the first panel's intervention line starts there
    # the intervention's first warning: a dotted vertical line at 0.5 s in each of the four panels
    wx = x0 + (0.5 + 0.05 * t_end) / (1.1 * t_end) * w
    assert svg.count(f'<path d="M{wx:.1f} {y0:.1f}v{h:.1f}" stroke="#ef6c00"') == 1
    assert svg.count('stroke="#ef6c00"') == 4
    # the baseline's contact at 2 s: a cross on every panel's time axis
    assert entry["baseline"]["collision_time_s"] == pytest.approx(2.0, abs=0.06)
    assert svg.count('stroke="#666666" stroke-width="2"') == 4


@pytest.mark.slow
@pytest.mark.skipif(chromium() is None, reason="headless Chromium not installed (Debian: apt-get install chromium)")
def test_summary_table_scrolls_instead_of_being_cut_at_1300px(tmp_path):
    out, _ = _run(tmp_path, episodes=4)
    page = build_report(out)
    probe = probe_page(page, width_px=1300)
    summary = probe.tables[0]
    assert probe.page_width_px <= probe.viewport_px  # the page itself does not run off the window
    assert summary["box_right_px"] <= probe.viewport_px
    assert summary["table_right_px"] <= probe.viewport_px or summary["scrolls"]
    # the same page without the scrolling box: the table is cut at the window's right edge (what the test guards)
    bare = tmp_path / "bare.html"
    bare.write_text(page.read_text().replace("div.wide{overflow-x:auto;max-width:100%}", ""))
    cut = probe_page(bare, width_px=1300).tables[0]
    if summary["scrolls"]:
        assert cut["table_right_px"] > probe.viewport_px and not cut["scrolls"]
