"""The shipped checkpoint and ``testbed demo --quick``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
import torch

from model.anticipator import OperatingPoint
from model.checkpoint import read_metadata
from testbed.demo import DEFAULT_CHECKPOINT, OBJECTS_CHECKPOINT, demo_suite
from testbed.recipe import load_recipe

pytestmark = pytest.mark.slow  # every test here takes seconds (many suites, simulations or renders)

ROOT = Path(__file__).resolve().parents[2]
CKPT = ROOT / DEFAULT_CHECKPOINT
CATALOGUE_CRASH = ("cut-in.yaml", "cut-in-signalled-40m")


@pytest.fixture(autouse=True)
def _in_repo(monkeypatch):
    monkeypatch.chdir(ROOT)  # the demo's defaults are repository paths
    torch.set_num_threads(1)


SHIPPED = {"default": (CKPT, {"name": None, "dim": 0}, "estimated"),
           "objects": (ROOT / OBJECTS_CHECKPOINT, {"name": None, "dim": 0}, "sensor")}


def test_shipped_files_fit_in_20_mb():
    files = [p for path, _, _ in SHIPPED.values() for p in (path, path.with_suffix(".json"))]
    assert sum(p.stat().st_size for p in files) <= 20 * 2**20


@pytest.mark.parametrize("name", sorted(SHIPPED))
def test_shipped_checkpoint_metadata_matches_the_code(name):
    from model.learned import LearnedAnticipator

    path, encoder, objects = SHIPPED[name]
    meta = read_metadata(path)
    assert meta["encoder"] == encoder and meta["fps"] == 20 and meta["objects"]["kind"] == objects
    assert meta["text_bank"]["encoder"] == "minilm" and meta["text_bank"]["classes"][:2] == ["non_accident", "accident"]
    recipe = load_recipe(ROOT / "model" / "recipes" / f"{name}.yaml")
    assert meta["recipe"]["sha256"] == recipe.sha256(), "checkpoint is stale: rerun `make model`"
    assert len(meta["recipe"]["data_sha256"]) == 64 and set(meta["recipe"]["splits"]) == set(recipe.data.splits)
    assert meta["config"]["hidden_dim"] == recipe.train.hidden_dim and meta["window"] == recipe.train.window
    assert json.loads(path.with_suffix(".json").read_text()) == meta
    # the operating point was chosen closed-loop on the validation suites alone, and is what model:<ckpt> uses
    assert meta["selection"]["suites"] == recipe.select.suites == ["scenarios/val/"]
    model = LearnedAnticipator.from_checkpoint(path)
    point = meta["operating_point"]
    assert model.operating_point == OperatingPoint(point["threshold"], point["k"], point["n"], point["hold_s"])
    assert 0.0 < model.threshold < 1.0 and model.fps == 20


# The objects reference warns this cut-in at least 1 s ahead. The pixel model (bench/RESULTS-notes.md, "Eighth
# round") does not warn it at its stored operating point ("contact within 2 s" at 0.85, 1 of 1, latch 1 s since the
# eleventh round; the seventh round's weights warned 0.87 s ahead): a missed target of issue 11, kept as a strict
# expected failure.
@pytest.mark.parametrize("name", [pytest.param(
    "default", marks=pytest.mark.xfail(strict=True, reason="issue 11: the pixel model does not warn this cut-in")),
    "objects"])
def test_shipped_checkpoint_warns_a_second_ahead_in_a_crash_scenario_outside_the_demo(name):
    """A signalled cut-in of the catalogue that the demo suite does not hold — the indicator is a cue a TTC rule
    cannot see: the warning comes at least 1 s before the baseline's contact, at the stored operating point."""
    from envs.suite import load_suite
    from testbed.runner import EpisodeJob, RunConfig, run_episode

    scenario = load_suite(ROOT / "scenarios" / CATALOGUE_CRASH[0]).get(CATALOGUE_CRASH[1])
    assert CATALOGUE_CRASH[1] not in demo_suite("scenarios/demo.yaml").ids
    result = run_episode(EpisodeJob(scenario, 0, scenario.seed),
                         RunConfig(policy="warning-aeb", anticipator=f"model:{SHIPPED[name][0]}"))
    assert result["status"] == "ok", result.get("error")
    # neither shipped model runs a frame encoder (the pixel model reads crops), so no compute block is recorded
    assert result["compute"] == {}
    assert result["baseline"]["collision"] and result["warning_lead_s"] is not None
    assert result["warning_lead_s"] >= 1.0
    assert math.isfinite(result["min_gap_m"])


def test_demo_quick_writes_every_output(tmp_path):
    from testbed.cli import main

    out = tmp_path / "demo"
    assert main(["demo", "--quick", "--out", str(out), "--workers", "1", "--no-report"]) == 0  # report: tested by its own issue
    for run in ("model", "objects", "ttc-aeb", "none"):
        doc = json.loads((out / run / "results.json").read_text())
        assert len(doc["episodes"]) == 2 and all(e["status"] == "ok" for e in doc["episodes"])
        assert (out / run / "junit.xml").is_file() and (out / run / "episodes").is_dir()
    table = json.loads((out / "comparison.json").read_text())
    assert set(table) == {"ccrs", "false-alarm", "all"} and set(table["all"]) == {"model", "objects", "ttc-aeb", "none"}
    ttc = table["ccrs"]["ttc-aeb"]
    assert (ttc["baseline_collisions"], ttc["avoided"]) == (1, 1)  # the reference AEB avoids CCRs at 50 km/h
    assert table["false-alarm"]["none"]["baseline_safe"] == 1
    assert (out / "warning.mp4").stat().st_size > 0


def test_demo_refuses_a_missing_checkpoint(tmp_path, capsys):
    from testbed.cli import main

    assert main(["demo", "--quick", "--out", str(tmp_path), "--checkpoint", str(tmp_path / "none.safetensors")]) == 2
    assert "shipped checkpoint not found" in capsys.readouterr().err
