"""Closed-loop choice of the operating point (testbed/selection.py) and where it may look."""

from __future__ import annotations

from pathlib import Path

import pytest

from model.anticipator import OperatingPoint
from testbed.recipe import load_recipe
from testbed.selection import SelectionGrid, Stream, first_warning_s, policy_spec, stream_score

ROOT = Path(__file__).resolve().parents[2]


def _stream(probs, contact_s=None, fps=20.0):
    return Stream("s/x", "ccrs", [i / fps for i in range(len(probs))], list(probs), contact_s)


def test_first_warning_follows_the_warning_logic():
    s = _stream([0.1, 0.6, 0.1, 0.6, 0.6, 0.6, 0.1])
    assert first_warning_s(s, OperatingPoint(0.5)) == pytest.approx(0.05)  # the first frame at/above 0.5
    assert first_warning_s(s, OperatingPoint(0.5, k=2, n=3)) == pytest.approx(0.15)  # frames 1 and 3 of 1..3
    assert first_warning_s(s, OperatingPoint(0.5, k=3, n=3)) == pytest.approx(0.25)
    assert first_warning_s(s, OperatingPoint(0.7)) is None


def test_a_warning_after_the_baseline_contact_does_not_count():
    s = _stream([0.0] * 10 + [0.9] * 5, contact_s=0.3)
    assert first_warning_s(s, OperatingPoint(0.5)) is None


def test_stream_score_counts_false_warnings_and_capped_leads():
    crash_early = _stream([0.9] * 100, contact_s=4.5)   # warns at 0 s: lead 4.5 s, capped at 3
    crash_late = _stream([0.0] * 80 + [0.9] * 20, contact_s=4.5)  # warns at 4.0 s: lead 0.5 s
    crash_missed = _stream([0.0] * 100, contact_s=4.5)
    safe_quiet = _stream([0.2] * 100)
    safe_loud = _stream([0.2] * 50 + [0.8] * 50)
    got = stream_score([crash_early, crash_late, crash_missed, safe_quiet, safe_loud], OperatingPoint(0.5), 3.0)
    assert got["false_warnings"] == 1 and got["warned_crashes"] == 2 and got["crashes"] == 3
    assert got["mean_lead_s"] == pytest.approx((3.0 + 0.5 + 0.0) / 3)
    quiet = stream_score([safe_quiet, safe_loud], OperatingPoint(0.9), 3.0)
    assert quiet["false_warnings"] == 0 and quiet["mean_lead_s"] == 0.0


def test_grid_points_cover_the_product_highest_threshold_first():
    grid = SelectionGrid(thresholds=(0.2, 0.6), debounce=((1, 1), (2, 3)), hold_s=(0.0,))
    points = grid.points()
    assert len(points) == 4 and points[0] == OperatingPoint(0.6, 1, 1, 0.0)
    assert policy_spec(OperatingPoint(0.25, 2, 3, 0.5)) == "warning-aeb:threshold=0.25,k=2,n=3,hold_s=0.5"


@pytest.mark.parametrize("recipe", ["default.yaml", "objects.yaml"])
def test_recipes_select_on_the_validation_suites_only(recipe):
    r = load_recipe(ROOT / "model" / "recipes" / recipe)
    assert r.select is not None and r.select.max_false_warnings <= 1
    for suite in r.select.suites:
        assert Path(suite).parts[:2] == ("scenarios", "val"), suite
    used = {s for block in r.data.splits.values() for s in block.suites}
    assert not any("demo" in s or Path(s).parts[:2] == ("scenarios", "val") for s in used)
