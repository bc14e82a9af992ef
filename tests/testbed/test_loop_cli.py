"""``testbed run`` / ``testbed compare`` end to end: outputs, exit codes, JUnit counts, resume after a kill, observers."""

from __future__ import annotations

import gzip
import json
import os
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path
from types import SimpleNamespace

import pytest

from envs.suite import load_suites
from testbed.cli import main
from testbed.observers import EpisodeObserver
from testbed.results import read_episode_csv
from testbed.runner import RunConfig, run_suites

SUITE = """\
suite: mini
defaults: {duration_s: 6.0, fps: 20, physics_hz: 60}
scenarios:
  - id: ccrs-{speed_kmh}
    family: ccrs
    ego: {speed_kmh: 40}
    actors: [{id: gvt, type: car, lane: 0, gap_m: 40.0, speed_kmh: 0}]
    matrix: {ego.speed_kmh: [SPEEDS]}
    expect: {baseline: collision, collision: false, warning_lead_s: {min: 2.0}}
  - id: follow
    family: false-alarm
    duration_s: 3.0
    ego: {speed_kmh: 72}
    actors: [{id: lead, type: car, lane: 0, gap_m: 40.0, speed_kmh: 72}]
    expect: {baseline: safe, warning: false}
  - id: fcw
    family: nhtsa-fcw
    trials: 3
    ego: {speed_kmh: 72}
    actors: [{id: gvt, type: car, lane: 0, gap_m: 80.0, speed_kmh: 0}]
    expect: {baseline: collision, nhtsa_fcw: {ttc_s: 2.1, required: 3}}
"""


def write_suite(tmp_path: Path, speeds=(30, 50)) -> Path:
    path = tmp_path / "mini.yaml"
    path.write_text(SUITE.replace("SPEEDS", ", ".join(str(s) for s in speeds)))
    return path


def results(out: Path) -> dict:
    return json.loads((out / "results.json").read_text())


def comparable(doc: dict) -> str:
    return json.dumps({k: doc[k] for k in ("episodes", "summary")}, sort_keys=True)


def test_run_writes_all_outputs_and_exit_codes(tmp_path, capsys):
    suite = write_suite(tmp_path)
    out = tmp_path / "ref"
    assert main(["run", str(suite), "--policy", "ttc-aeb", "--out", str(out), "--no-cache"]) == 1
    assert "3 failed" in capsys.readouterr().err  # the progress bar counts the failed FCW verdict too
    doc = results(out)
    assert doc["schema_version"] == 2 and doc["policy"] == "ttc-aeb" and doc["anticipator"] == "ttc-oracle"
    assert [e["episode_id"] for e in doc["episodes"]] == [
        "mini/ccrs-30", "mini/ccrs-50", "mini/follow", "mini/fcw@t0", "mini/fcw@t1", "mini/fcw@t2"]
    # ttc-aeb at 1.5 s avoids the CCRs cases but leads by < 2 s, and its warning TTC < 2.1 s fails the FCW criterion
    ccrs = doc["episodes"][0]
    assert not ccrs["collision"] and ccrs["failures"] == [f"warning_lead_s: {ccrs['warning_lead_s']:.3f}, expected >= 2"]
    assert doc["summary"]["nhtsa_fcw"][0] | {} == {**doc["summary"]["nhtsa_fcw"][0], "met": 0, "passed": False}

    tree = ET.parse(out / "junit.xml").getroot()
    assert (tree.get("tests"), tree.get("failures"), tree.get("errors")) == ("7", "3", "0")  # 6 episodes + 1 FCW
    cases = tree.findall("./testsuite/testcase")
    assert [c.get("name") for c in cases if c.find("failure") is not None] == ["mini/ccrs-30", "mini/ccrs-50", "fcw nhtsa-fcw"]
    assert "warning_lead_s" in cases[0].find("failure").get("message")

    with gzip.open(out / "episodes" / "mini_ccrs-50.csv.gz", "rt") as fh:
        header = fh.readline().strip().split(",")
    assert {"time_s", "ego_speed_ms", "gap_m", "ttc_s", "probability", "warning", "brake_demand_ms2"} <= set(header)
    html = (out / "report.html").read_text()
    # figures of the failing episodes (ccrs-30, ccrs-50), the passing ones summarised; the key drawn once
    assert html.count('<svg class="fig"') == 2 == sum(not e["passed"] for e in doc["episodes"])
    assert "<title>mini/ccrs-50 plots</title>" in html and "FAILURES" in html
    assert html.count('<svg class="key"') == 1

    assert main(["run", str(suite), "--policy", "ttc-aeb:ttc_s=3", "--out", str(tmp_path / "ok"), "--no-cache",
                 "--no-report"]) == 0
    capsys.readouterr()
    assert main(["run", str(suite), "--policy", "aeb", "--out", str(tmp_path / "bad")]) == 2
    err = capsys.readouterr().err
    assert err.strip() == ("error: --policy: unknown policy 'aeb' "
                           "(valid: none, ttc-aeb, warning-aeb, staged, driver, sb3:<policy.zip>)")
    assert main(["run", str(suite), "--plots", "some", "--out", str(tmp_path / "bad")]) == 2
    assert capsys.readouterr().err.strip() == "error: --plots: unknown choice 'some' (use failing or all)"


@pytest.mark.slow
def test_compare_gates_regressions(tmp_path, capsys):
    suite = write_suite(tmp_path)
    for name, policy in (("base", "warning-aeb"), ("new", "none"), ("late", "ttc-aeb")):
        main(["run", str(suite), "--policy", policy, "--out", str(tmp_path / name), "--no-cache", "--no-report"])
    base, new = str(tmp_path / "base" / "results.json"), str(tmp_path / "new")
    assert main(["compare", base, base]) == 0
    capsys.readouterr()
    assert main(["compare", base, new]) == 1
    text = capsys.readouterr().out
    assert "avoidance rate dropped 100.0% → 0.0%" in text and "mini/ccrs-30" in text
    assert main(["compare", base, new, "--max-avoidance-drop", "1.0"]) == 1  # the verdicts still flip
    assert "regression: mini/ccrs-30: verdict pass → fail (collision: expected false, got true)" in capsys.readouterr().out
    assert main(["compare", base, new, "--max-avoidance-drop", "1.0", "--allow-verdict-flips"]) == 0
    capsys.readouterr()
    assert main(["compare", base, str(tmp_path / "late")]) == 1  # still avoids, but warns too late for FCW
    text = capsys.readouterr().out
    assert "mini/fcw: NHTSA FCW verdict pass → fail (0/3 trials, need 3)" in text and "avoidance rate" not in text
    assert main(["compare", base, str(tmp_path / "missing.json")]) == 2


@pytest.mark.slow
def test_resume_after_kill_equals_an_unbroken_run(tmp_path):
    suite = write_suite(tmp_path, speeds=(20, 25, 30, 35, 40, 45, 50, 55))
    unbroken = tmp_path / "unbroken"
    rc = main(["run", str(suite), "--out", str(unbroken), "--no-cache", "--no-report"])
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "testbed.cli", "run", str(suite), "--out", str(out), "--no-cache", "--no-report"]
    env = {**os.environ, "SDL_VIDEODRIVER": "offscreen"}
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    progress = out / "episodes.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not (progress.exists() and len(progress.read_text().splitlines()) >= 3):
        time.sleep(0.01)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (out / "results.json").exists(), "the run finished before it was killed"
    done_before = len(progress.read_text().splitlines())
    assert 3 <= done_before < 12
    assert main(["run", str(suite), "--out", str(out), "--no-cache", "--no-report", "--resume"]) == rc
    assert comparable(results(out)) == comparable(results(unbroken))
    ids = [json.loads(line)["episode_id"] for line in progress.read_text().splitlines() if line.strip()]
    assert len(ids) == len(set(ids)) == 12  # finished episodes were not run again
    assert main(["run", str(suite), "--policy", "none", "--out", str(out), "--resume"]) == 2  # other config


def test_resume_needs_run_json_and_leaves_the_folder_alone(tmp_path, capsys):
    suite = write_suite(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    (out / "episodes.jsonl").write_text('{"episode_id": "mini/follow"}\n')
    assert main(["run", str(suite), "--out", str(out), "--no-cache", "--no-report", "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {out}: --resume: cannot resume: no run.json") and "\n" not in err
    assert sorted(p.name for p in out.iterdir()) == ["episodes.jsonl"]


class FailsOnce(EpisodeObserver):
    """Raises at the end of one episode, once (a transient fault: a full disk, a dropped connection)."""

    def __init__(self, episode_id: str) -> None:
        self.episode_id, self.raised, self.ended = episode_id, False, []

    def on_episode_end(self, result, episode, baseline_truths, intervention_truths):
        self.ended.append(result["episode_id"])
        if result["episode_id"] == self.episode_id and not self.raised:
            self.raised = True
            raise OSError("no space left on device")


def test_resume_retries_errored_episodes(tmp_path):
    suites = load_suites([write_suite(tmp_path)])
    observer = FailsOnce("mini/ccrs-50")
    first = run_suites(suites, RunConfig(), tmp_path / "o", observers=[observer])
    assert [e["episode_id"] for e in first["episodes"] if e["status"] == "error"] == ["mini/ccrs-50"]
    observer.ended.clear()
    again = run_suites(suites, RunConfig(), tmp_path / "o", resume=True, observers=[observer])
    assert observer.ended == ["mini/ccrs-50"]  # only the errored episode ran again
    assert [e["status"] for e in again["episodes"]] == ["ok"] * 6 and again["summary"]["overall"]["errors"] == 0
    unbroken = run_suites(suites, RunConfig(), tmp_path / "u")
    assert comparable(again) == comparable(unbroken)


class AlertOnWarning(EpisodeObserver):
    def __init__(self) -> None:
        self.ended: list[str] = []

    def on_warning(self, episode, truth, probability):
        return {"level": "warn", "gap_m": round(truth.gap_m, 3), "p": round(probability, 3)}

    def on_episode_end(self, result, episode, baseline_truths, intervention_truths):
        assert baseline_truths[0].step == 0 and intervention_truths[0].step == 0
        self.ended.append(result["episode_id"])


def test_observers_get_warnings_and_episode_ends(tmp_path):
    suites = load_suites([write_suite(tmp_path)])
    observer = AlertOnWarning()
    doc = run_suites(suites, RunConfig(), tmp_path / "o", observers=[observer])
    assert observer.ended == [e["episode_id"] for e in doc["episodes"]]
    ccrs = doc["episodes"][0]
    assert len(ccrs["alerts"]) == 1 and ccrs["alerts"][0]["time_s"] == ccrs["first_warning_time_s"]
    assert ccrs["alerts"][0]["alert"]["level"] == "warn" and ccrs["alerts"][0]["alert"]["p"] >= 0.5
    assert doc["episodes"][2]["alerts"] == []  # the safe follow never warns
    rows = read_episode_csv(tmp_path / "o" / "episodes" / "mini_ccrs-30.csv.gz")
    alerts = [(float(r["time_s"]), json.loads(r["alert"])) for r in rows if r["alert"]]
    assert alerts == [(ccrs["first_warning_time_s"], ccrs["alerts"][0]["alert"])]


def test_an_episode_that_raises_is_recorded_and_the_suite_goes_on(tmp_path):
    suites = load_suites([write_suite(tmp_path)])
    bad_lane = suites[0].scenarios[0].actors[0].model_copy(update={"lane": 7})  # no such lane: the env raises
    broken = SimpleNamespace(suite="broken", scenarios=[
        suites[0].scenarios[0].model_copy(update={"id": "bad", "suite": "broken", "actors": [bad_lane]})])
    doc = run_suites([broken, *suites], RunConfig(), tmp_path / "o")
    assert doc["episodes"][0]["status"] == "error" and "lane 7" in doc["episodes"][0]["error"]
    assert doc["summary"]["overall"]["errors"] == 1 and doc["episodes"][1]["status"] == "ok"
    assert not doc["summary"]["overall"]["all_passed"]
