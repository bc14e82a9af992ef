"""Closed-loop choice of the operating point (testbed/selection.py) and where it may look."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from envs.suite import load_suites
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


@pytest.mark.parametrize("recipe", sorted(p.name for p in (ROOT / "model" / "recipes").glob("*.yaml")))
def test_recipes_select_on_the_validation_suites_only(recipe):
    r = load_recipe(ROOT / "model" / "recipes" / recipe)
    assert r.select is not None
    safe = sum(sc.expect.baseline == "safe" for suite in load_suites([ROOT / p for p in r.select.suites])
               for sc in suite.scenarios)
    assert safe >= 200 and r.select.max_false_warnings <= 0.025 * safe  # a rate val resolves, half the 5 % target
    for suite in r.select.suites:
        assert Path(suite).parts[:2] == ("scenarios", "val"), suite
    used = {s for block in r.data.splits.values() for s in block.suites}
    assert not any("demo" in s or Path(s).parts[:2] == ("scenarios", "val") for s in used)


def test_selection_streams_each_readout_and_keeps_the_chosen_one(tmp_path):
    """Stage 1 scores every grid point on each read-out's own stream; the winner's read-out comes back with its
    point, and the finalists ran with that read-out."""
    import torch
    import yaml

    from model.checkpoint import save_checkpoint
    from model.dual_branch import DualBranchConfig, DualBranchModel
    from model.objects import SENSOR_DIM
    from testbed.selection import anticipator_spec, select_operating_point

    torch.manual_seed(0)
    cfg = DualBranchConfig(input_dim=0, hidden_dim=16, num_heads=2, window=4, text_dim=8, object_dim=SENSOR_DIM,
                           aux_dim=3)
    path = save_checkpoint(tmp_path / "m", DualBranchModel(cfg, torch.randn(2, 8)).eval(),
                           {"encoder": {"name": None, "dim": 0}, "fps": 20, "text_bank": {"hash": "h"},
                            "objects": {"kind": "sensor", "dim": SENSOR_DIM, "slots": 19}})
    suite = tmp_path / "val.yaml"
    suite.write_text(yaml.safe_dump({
        "suite": "val-tiny",
        "defaults": {"duration_s": 4, "road": {"kind": "highway", "lanes": 3}, "ego": {"lane": 1, "speed_kmh": 54}},
        "scenarios": [
            {"id": "hit", "family": "ccrs", "expect": {"baseline": "collision"},
             "actors": [{"id": "t", "lane": 1, "gap_m": 45, "speed_kmh": 0}]},
            {"id": "pass", "family": "false-alarm", "expect": {"baseline": "safe"},
             "actors": [{"id": "t", "lane": 2, "gap_m": 30, "speed_kmh": 0}]}]}))
    grid = SelectionGrid(thresholds=(0.3, 0.6), debounce=((1, 1),), hold_s=(0.0,), finalists=2,
                         readouts=("accident", "within_1s"))
    chosen = select_operating_point(path, [str(suite)], tmp_path / "sel", grid)
    assert [r["readout"] for r in chosen.grid] == ["accident"] * 2 + ["within_1s"] * 2
    assert {r["crashes"] for r in chosen.grid} == {1}
    assert chosen.readout in grid.readouts and chosen.to_dict()["readout"] == chosen.readout
    best = max(chosen.finalists, key=lambda f: f["avoided"])
    assert best["avoided"] == max(f["avoided"] for f in chosen.finalists)
    assert (tmp_path / "sel" / "stream").is_dir() and (tmp_path / "sel" / "stream-within_1s").is_dir()
    # the closed-loop stage re-runs only the crash; the false warnings are stage 1's, exactly
    final = json.loads((tmp_path / "sel" / "final0" / "results.json").read_text())
    assert [e["episode_id"] for e in final["episodes"]] == ["val-tiny/hit"]
    for f in chosen.finalists:
        row = next(r for r in chosen.grid if all(r[k] == f[k] for k in ("readout", "threshold", "k", "n", "hold_s")))
        assert f["baseline_safe"] == 1 and f["false_warnings"] == row["false_warnings"]
    assert anticipator_spec(path, "within_1s") == f"model:{path},readout=within_1s"
    assert anticipator_spec(path) == f"model:{path},readout=accident"


def test_the_accident_stream_reads_p_accident_whatever_read_out_the_checkpoint_stores(tmp_path):
    """Re-selecting a shipped checkpoint (whose stored read-out may be a look-ahead head) must still stream P(accident)
    for the ``accident`` read-out."""
    import torch

    from model.checkpoint import save_checkpoint
    from model.dual_branch import DualBranchConfig, DualBranchModel
    from model.objects import SENSOR_DIM
    from model.registry import make_anticipator
    from testbed.selection import anticipator_spec

    cfg = DualBranchConfig(input_dim=0, hidden_dim=16, num_heads=2, window=4, text_dim=8, object_dim=SENSOR_DIM,
                           aux_dim=3)
    path = save_checkpoint(tmp_path / "m", DualBranchModel(cfg, torch.randn(2, 8)).eval(),
                           {"encoder": {"name": None, "dim": 0}, "fps": 20, "text_bank": {"hash": "h"}, "readout": "within_1s",
                            "objects": {"kind": "sensor", "dim": SENSOR_DIM, "slots": 19}})
    assert make_anticipator(f"model:{path}").readout == "within_1s"
    assert make_anticipator(anticipator_spec(path, "accident")).readout == "accident"


def test_recipe_refuses_an_unknown_readout(tmp_path):
    from envs.errors import InputError

    text = (ROOT / "model" / "recipes" / "objects.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("readouts: [accident,", "readouts: [soon,"))
    with pytest.raises(InputError, match=r"select\.readouts\.0"):
        load_recipe(bad)


def test_finalists_are_distinct_warning_rules_each_at_every_latch_time():
    """Stage 1 scores a rule alike at every latch time: the finalists are the best distinct (read-out, threshold,
    k, n) rules, each with all its latch times in grid order, not one rule twice."""
    from testbed.selection import finalist_rows

    grid = SelectionGrid(thresholds=(0.5, 0.8, 0.9), debounce=((1, 1),), hold_s=(0.0, 1.0), finalists=2)
    lead = {0.9: 0.7, 0.8: 1.2, 0.5: 1.5}
    rows = [{"readout": "accident", "threshold": p.threshold, "k": p.k, "n": p.n, "hold_s": p.hold_s,
             "false_warnings": 0, "mean_lead_s": lead[p.threshold]} for p in grid.points()]
    chosen = finalist_rows(rows, grid)
    assert [(r["threshold"], r["hold_s"]) for r in chosen] == [(0.5, 0.0), (0.5, 1.0), (0.8, 0.0), (0.8, 1.0)]
