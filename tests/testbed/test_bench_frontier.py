"""bench/frontier.py: every grid point scored from one ``none``-policy stream of the shipped objects checkpoint on a
tiny suite, the shipped point marked in the table, and the plot written."""

import json

import pytest
from policy_support import write_tiny_suite

import bench.frontier as frontier


@pytest.mark.slow
def test_frontier_scores_every_point_and_marks_the_shipped_one(tmp_path, monkeypatch, capsys):
    suite = write_tiny_suite(tmp_path, gap_m=45.0, duration_s=5.0)  # a crash 3.2 s ahead and a safe follow
    monkeypatch.setattr(frontier, "SETS", {"tiny": [str(suite)]})
    assert frontier.main(["--model", "objects", "--sets", "tiny", "--workers", "1", "--out", str(tmp_path / "b")]) == 0
    doc = json.loads((tmp_path / "b" / "frontier-objects.json").read_text())
    rows = doc["sets"]["tiny"]
    point = doc["operating_point"]
    grid = frontier.grid_with(frontier.OperatingPoint(**point))
    assert len(rows) == len(grid.points()) and point["threshold"] in grid.thresholds
    assert all(r["crashes"] == 1 and r["baseline_safe"] == 1 and r["false_warnings"] in (0, 1) for r in rows)
    for k, n in grid.debounce:  # a higher threshold never warns more, nor earlier
        line = sorted((r for r in rows if (r["k"], r["n"]) == (k, n)), key=lambda r: r["threshold"])
        assert all(a["false_warnings"] >= b["false_warnings"] and a["mean_lead_s"] >= b["mean_lead_s"] - 1e-9
                   and a["warned_crashes"] >= b["warned_crashes"] for a, b in zip(line, line[1:]))
        assert all(0.0 <= r["mean_lead_s"] <= frontier.GRID.lead_cap_s for r in line)
    table = capsys.readouterr().out
    assert f"| {point['threshold']:g} (shipped) | {point['k']}/{point['n']} |" in table
    assert (tmp_path / "b" / "frontier-objects.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_grid_holds_the_checkpoints_own_point():
    grid = frontier.grid_with(frontier.OperatingPoint(0.73, 4, 6, 1.0))
    assert 0.73 in grid.thresholds and (4, 6) in grid.debounce and set(frontier.GRID.thresholds) < set(grid.thresholds)
    assert frontier.grid_with(frontier.OperatingPoint(0.7, 2, 3)).debounce == frontier.GRID.debounce
