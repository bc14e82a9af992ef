"""Run-folder files: JSON without infinities, atomic writes, resume bookkeeping, deterministic step logs, JUnit."""

from __future__ import annotations

import hashlib
import json
import math
import stat
import xml.etree.ElementTree as ET

import pytest
from loop_support import approach

from envs.errors import InputError
from envs.suite import load_suites
from testbed.junit import junit_tree
from testbed.results import (
    BaselineCache,
    RunDir,
    atomic_write,
    dumps,
    load_results,
    truth_from_dict,
    truth_to_dict,
    write_episode_csv,
)
from testbed.runner import RunConfig, plan_episodes, run_identity
from testbed.scoring import StepLog, summarize


def test_json_has_no_infinities_and_atomic_files_are_readable(tmp_path):
    text = dumps({"ttc_s": math.inf, "p": math.nan, "lane_index": ("a", "b", 0), "gap_m": 1.5})
    assert json.loads(text) == {"ttc_s": None, "p": None, "lane_index": ["a", "b", 0], "gap_m": 1.5}
    path = tmp_path / "x" / "f.json"
    atomic_write(path, b"{}")
    assert path.read_bytes() == b"{}" and stat.S_IMODE(path.stat().st_mode) & 0o044  # not mkstemp's 0600
    assert [p.name for p in path.parent.iterdir()] == ["f.json"]  # no temporary left behind


def test_resume_bookkeeping(tmp_path):
    run = {"policy": "ttc-aeb", "seed": 0}
    d = RunDir(tmp_path, run, resume=False)
    d.append({"episode_id": "s/a", "x": 1})
    with open(d.progress, "a") as fh:
        fh.write('{"episode_id": "s/b", "x"')  # killed mid-write
    resumed = RunDir(tmp_path, run, resume=True)
    assert set(resumed.finished()) == {"s/a"}
    resumed.append({"episode_id": "s/c", "x": 3})  # must not be glued onto the torn "s/b"
    assert resumed.finished() == {"s/a": {"episode_id": "s/a", "x": 1}, "s/c": {"episode_id": "s/c", "x": 3}}
    assert d.progress.read_text() == '{"episode_id": "s/a", "x": 1}\n{"episode_id": "s/c", "x": 3}\n'
    with pytest.raises(InputError, match="cannot resume: policy differ"):
        RunDir(tmp_path, {**run, "policy": "none"}, resume=True)
    assert RunDir(tmp_path, run, resume=False).finished() == {}  # no --resume: start over


def test_resume_needs_an_interrupted_run(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "episodes.jsonl").write_text('{"episode_id": "s/a"}\n')  # someone else's progress, no run.json
    with pytest.raises(InputError) as err:
        RunDir(out, {"policy": "none"}, resume=True)
    assert (err.value.file, err.value.field) == (str(out), "--resume") and "no run.json" in err.value.reason
    assert (out / "episodes.jsonl").read_text() == '{"episode_id": "s/a"}\n'  # left untouched
    assert sorted(p.name for p in out.iterdir()) == ["episodes.jsonl"]
    with pytest.raises(InputError, match="no run.json"):
        RunDir(tmp_path / "nowhere", {"policy": "none"}, resume=True)
    assert not (tmp_path / "nowhere").exists()


def test_a_fresh_run_clears_the_previous_outputs(tmp_path):
    run = {"policy": "none"}
    d = RunDir(tmp_path, run, resume=False)
    d.append({"episode_id": "s/a"})
    stale = [tmp_path / n for n in ("results.json", "junit.xml", "report.html")] + [
        tmp_path / "episodes" / n for n in ("s_a.csv.gz", "s_a.mp4")]
    for path in stale:
        path.write_text("old")
    kept = [tmp_path / "archive.sqlite", tmp_path / "notes.txt"]
    for path in kept:
        path.write_text("mine")
    RunDir(tmp_path, run, resume=True)  # resuming keeps everything
    assert all(p.exists() for p in stale) and d.finished() == {"s/a": {"episode_id": "s/a"}}
    RunDir(tmp_path, run, resume=False)
    assert [p.name for p in stale if p.exists()] == [] and not d.progress.exists()
    assert all(p.read_text() == "mine" for p in kept) and (tmp_path / "run.json").is_file()


def test_resume_identity_holds_the_digests_of_the_model_files(tmp_path):
    ckpt, drv = tmp_path / "model.safetensors", tmp_path / "drv.zip"
    ckpt.write_bytes(b"weights v1")
    drv.write_bytes(b"driver v1")
    (tmp_path / "s.yaml").write_text(
        "suite: s\nscenarios:\n  - id: a\n    ego: {speed_kmh: 30, driver: 'sb3:drv.zip'}\n"
        "    actors: [{id: gvt, lane: 0, gap_m: 40, speed_kmh: 0}]\n    expect: {baseline: collision}\n")
    suites = load_suites([tmp_path / "s.yaml"])
    config = RunConfig(anticipator=f"model:{ckpt},threshold=0.4")

    def identity() -> dict:
        return run_identity(suites, plan_episodes(suites), config, {"alerts": None})

    first = identity()
    assert first["files_sha256"] == {f"model:{ckpt},threshold=0.4": hashlib.sha256(b"weights v1").hexdigest(),
                                     f"sb3:{drv}": hashlib.sha256(b"driver v1").hexdigest()}
    out = tmp_path / "out"
    RunDir(out, first, resume=False)
    for path, retrained in ((ckpt, b"weights v2, retrained"), (drv, b"driver v2, retrained")):
        before = path.read_bytes()
        path.write_bytes(retrained)  # retrained at the same path: the run may not resume into a mixed one
        with pytest.raises(InputError, match="cannot resume: files_sha256 differ"):
            RunDir(out, identity(), resume=True)
        path.write_bytes(before)
    assert RunDir(out, identity(), resume=True).finished() == {}


def test_load_results_errors(tmp_path):
    (tmp_path / "results.json").write_text('{"schema_version": 0}')
    with pytest.raises(InputError, match="expected schema_version 1 or 2"):
        load_results(tmp_path)
    with pytest.raises(InputError, match="no such file"):
        load_results(tmp_path / "nope.json")


def test_step_log_csv_is_byte_identical_and_truths_round_trip(tmp_path):
    truths = approach()
    for name in ("a", "b"):
        write_episode_csv(tmp_path / f"{name}.csv.gz", StepLog.passive(truths), StepLog.passive(truths))
    assert (tmp_path / "a.csv.gz").read_bytes() == (tmp_path / "b.csv.gz").read_bytes()
    assert [truth_from_dict(truth_to_dict(t)) for t in truths] == truths
    cache = BaselineCache(tmp_path / "cache")
    key = cache.key("abc", 3, None)
    assert cache.get(key) is None
    cache.put(key, truths)
    assert cache.get(key) == truths and key != cache.key("abc", 4, None) != cache.key("abc", 3, "sb3:x.zip")


def test_junit_counts_failures_errors_and_fcw_verdicts():
    ok = {"episode_id": "s/a", "suite": "s", "family": "ccrs", "scenario_id": "a", "status": "ok", "passed": True,
          "failures": [], "seed": 0, "collision": False, "baseline": {"collision": True}, "impact_speed_ms": None,
          "first_warning_time_s": 1.0, "ttc_at_warning_s": 2.5, "warning_lead_s": 2.0, "min_gap_m": 3.0,
          "ncap_points": 1.0, "false_warning": False, "false_activation_g": None,
          "impact_speed_reduction_ms": 10.0, "neuroncap_score": 5.0}
    bad = {**ok, "episode_id": "s/b", "scenario_id": "b", "passed": False, "failures": ["collision: expected false, got true"]}
    err = {"episode_id": "t/c", "suite": "t", "family": "cut-in", "scenario_id": "c", "status": "error",
           "error": "ValueError: boom", "traceback": "Traceback ...", "passed": False}
    episodes = [ok, bad, err]
    doc = {"policy": "p", "anticipator": "a", "episodes": episodes,
           "summary": summarize(episodes, {("s", "a"): {"nhtsa_fcw": {"ttc_s": 3.0, "required": 1}}})}
    root = ET.fromstring(ET.tostring(junit_tree(doc).getroot()))
    assert (root.get("tests"), root.get("failures"), root.get("errors")) == ("4", "2", "1")
    s, t = root.findall("testsuite")
    assert (s.get("name"), s.get("tests"), s.get("failures"), t.get("errors")) == ("s", "3", "2", "1")
    assert s.find("./testcase[@name='s/b']/failure").get("message") == "collision: expected false, got true"
    assert "in 0 of 1 trials, need 1" in s.find("./testcase[@name='a nhtsa-fcw']/failure").get("message")
    assert t.find("./testcase/error").get("message") == "ValueError: boom"
