"""``testbed compare`` as a CI gate: a missing episode or suite, a pass → fail verdict and a changed scenario fail
it (exit 1, one line naming the episode) unless their flag allows them; changed expectations are only reported."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from suite_support import crash_and_lookalike

from testbed.cli import main

A = crash_and_lookalike("a", "ccrs-30", 30, ", warning_lead_s: {min: LEAD}")
B = """\
suite: b
defaults: {duration_s: 6.0, fps: 20, physics_hz: 60}
scenarios:
  - id: ccrs-40
    family: ccrs
    ego: {speed_kmh: 40}
    actors: [{id: gvt, type: car, lane: 0, gap_m: 40.0, speed_kmh: 0}]
    expect: {baseline: collision, collision: false}
"""


def _run(root: Path, name: str, suites: list[str], policy: str = "warning-aeb") -> Path:
    out = root / name
    main(["run", *suites, "--policy", policy, "--out", str(out), "--no-cache", "--no-report", "--no-archive",
          "--alerts", "none"])
    return out / "results.json"


@pytest.fixture(scope="module")
def runs(tmp_path_factory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("compare")
    files = {"a": A.replace("LEAD", "1.0"), "b": B, "a-longer": A.replace("LEAD", "1.0").replace("- id: ccrs-30\n",
             "- id: ccrs-30\n    duration_s: 6.5\n"), "a-stricter": A.replace("LEAD", "1.5")}
    paths = {}
    for name, text in files.items():
        (root / name).mkdir()
        paths[name] = str(root / name / "suite.yaml")
        Path(paths[name]).write_text(text)
    return {
        "base": _run(root, "base", [paths["a"], paths["b"]]),
        "subset": _run(root, "subset", [paths["a"]]),
        "longer": _run(root, "longer", [paths["a-longer"], paths["b"]]),
        "stricter": _run(root, "stricter", [paths["a-stricter"], paths["b"]]),
        "none": _run(root, "none", [paths["a"], paths["b"]], policy="none"),
        "root": root,
    }


def compare(capsys, base: Path, new: Path, *flags: str) -> tuple[int, list[str]]:
    capsys.readouterr()
    rc = main(["compare", str(base), str(new), *flags])
    return rc, capsys.readouterr().out.splitlines()


def test_the_base_run_passes_and_compares_clean(runs, capsys):
    doc = json.loads(runs["base"].read_text())
    assert doc["summary"]["overall"]["all_passed"], [e["failures"] for e in doc["episodes"]]
    assert compare(capsys, runs["base"], runs["base"])[0] == 0


def test_a_run_over_a_subset_of_the_suites_fails(runs, capsys):
    rc, lines = compare(capsys, runs["base"], runs["subset"])
    assert rc == 1
    assert "regression: b/ccrs-40: in BASE, missing from NEW" in lines
    assert "regression: suite b: in BASE, not run in NEW (1 episodes missing)" in lines
    rc, lines = compare(capsys, runs["base"], runs["subset"], "--allow-missing")
    assert rc == 0 and "allowed (--allow-missing): b/ccrs-40: in BASE, missing from NEW" in lines
    assert compare(capsys, runs["subset"], runs["base"])[0] == 0  # an episode new in NEW is no regression


def test_a_missing_episode_fails_even_when_its_suite_ran(runs, capsys):
    doc = json.loads(runs["base"].read_text())
    doc["episodes"] = [e for e in doc["episodes"] if e["episode_id"] != "a/follow"]
    partial = runs["root"] / "partial.json"
    partial.write_text(json.dumps(doc))
    rc, lines = compare(capsys, runs["base"], partial)
    assert rc == 1 and [x for x in lines if x.startswith("regression:")] == [
        "regression: a/follow: in BASE, missing from NEW"]
    assert compare(capsys, runs["base"], partial, "--allow-missing")[0] == 0


def test_a_pass_to_fail_verdict_is_gated(runs, capsys):
    rc, lines = compare(capsys, runs["base"], runs["none"], "--max-avoidance-drop", "1.0")
    assert rc == 1
    assert "regression: a/ccrs-30: verdict pass → fail (collision: expected false, got true)" in lines
    assert "regression: b/ccrs-40: verdict pass → fail (collision: expected false, got true)" in lines
    assert not any("avoidance rate" in x for x in lines if x.startswith("regression:"))
    rc, lines = compare(capsys, runs["base"], runs["none"], "--max-avoidance-drop", "1.0", "--allow-verdict-flips")
    assert rc == 0 and sum(x.startswith("allowed (--allow-verdict-flips): ") for x in lines) == 2
    assert compare(capsys, runs["none"], runs["base"])[0] == 0  # fail → pass is an improvement


def test_a_changed_simulation_is_gated(runs, capsys):
    base = json.loads(runs["base"].read_text())["episodes"][0]
    longer = json.loads(runs["longer"].read_text())["episodes"][0]
    assert base["episode_id"] == longer["episode_id"] == "a/ccrs-30"
    assert base["simulation_hash"] != longer["simulation_hash"] and base["expectations_hash"] == longer["expectations_hash"]
    rc, lines = compare(capsys, runs["base"], runs["longer"])
    assert rc == 1 and [x for x in lines if x.startswith("regression:")] == [
        f"regression: a/ccrs-30: the scenario changed (simulation hash {base['simulation_hash']} → "
        f"{longer['simulation_hash']}), so BASE and NEW are not the same test"]
    assert compare(capsys, runs["base"], runs["longer"], "--allow-changed-scenarios")[0] == 0


def test_changed_expectations_are_reported_not_gated(runs, capsys):
    base = json.loads(runs["base"].read_text())["episodes"][0]
    stricter = json.loads(runs["stricter"].read_text())["episodes"][0]
    assert base["simulation_hash"] == stricter["simulation_hash"]
    assert base["expectations_hash"] != stricter["expectations_hash"] and stricter["passed"]
    rc, lines = compare(capsys, runs["base"], runs["stricter"])
    assert rc == 0 and any("a/ccrs-30" in x and "expectations hash" in x for x in lines)


def test_a_base_written_before_the_hash_split_is_read(runs, capsys):
    doc = json.loads(runs["base"].read_text())
    for e in doc["episodes"]:
        del e["simulation_hash"], e["expectations_hash"]
    old = runs["root"] / "old.json"
    old.write_text(json.dumps(doc))
    assert compare(capsys, old, runs["base"])[0] == 0  # same scenarios: same scenario_hash
    # changed expectations cannot be told from a changed simulation by the old hash alone: gated, to be safe
    rc, lines = compare(capsys, old, runs["stricter"])
    assert rc == 1 and any(x.startswith("regression: a/ccrs-30: the scenario changed (scenario hash ") for x in lines)
    assert compare(capsys, old, runs["stricter"], "--allow-changed-scenarios")[0] == 0


def test_a_version_1_base_is_read_and_its_outcomes_derived(runs, capsys):
    doc = json.loads(runs["base"].read_text())
    outcomes = {e["episode_id"]: e.pop("outcome") for e in doc["episodes"]}
    assert doc["schema_version"] == 2 and outcomes == {"a/ccrs-30": "avoided", "a/follow": "safe", "b/ccrs-40": "avoided"}
    doc["schema_version"] = 1
    old = runs["root"] / "v1.json"
    old.write_text(json.dumps(doc))
    from testbed.results import load_results

    assert {e["episode_id"]: e["outcome"] for e in load_results(old)["episodes"]} == outcomes
    assert compare(capsys, old, runs["base"])[0] == 0  # a stored version-1 CI baseline keeps working
    rc, lines = compare(capsys, old, runs["none"], "--max-avoidance-drop", "1.0", "--allow-verdict-flips")
    assert rc == 0 and any("a/ccrs-30" in x and "avoided" in x and "collided" in x for x in lines)


def test_compare_help_documents_the_flags(capsys):
    assert main(["compare", "--help"]) == 0
    text = capsys.readouterr().out
    assert all(flag in text for flag in ("--allow-missing", "--allow-verdict-flips", "--allow-changed-scenarios"))
