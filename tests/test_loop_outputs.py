"""Run-folder files: JSON without infinities, atomic writes, resume bookkeeping, deterministic step logs, JUnit."""

from __future__ import annotations

import json
import math
import stat
import xml.etree.ElementTree as ET

import pytest
from loop_support import approach

from envs.errors import InputError
from testbed.junit import junit_tree
from testbed.results import (BaselineCache, RunDir, atomic_write, dumps, load_results, truth_from_dict, truth_to_dict,
                             write_episode_csv)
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
    assert set(RunDir(tmp_path, run, resume=True).finished()) == {"s/a"}
    with pytest.raises(InputError, match="cannot resume: policy differ"):
        RunDir(tmp_path, {**run, "policy": "none"}, resume=True)
    assert RunDir(tmp_path, run, resume=False).finished() == {}  # no --resume: start over


def test_load_results_errors(tmp_path):
    (tmp_path / "results.json").write_text('{"schema_version": 0}')
    with pytest.raises(InputError, match="expected schema_version 1"):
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
