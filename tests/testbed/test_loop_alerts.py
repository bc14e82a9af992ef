"""``testbed run`` with issue 7's observers wired in: template alerts and the accident archive on by default."""

from __future__ import annotations

import html
import json

from suite_support import crash_and_lookalike

from testbed.archive import Archive
from testbed.cli import main
from testbed.results import read_episode_csv

SUITE = crash_and_lookalike("alerted", "ccrs-50", 50)


def test_run_alerts_every_warning_and_archives_by_default(tmp_path, capsys):
    suite = tmp_path / "alerted.yaml"
    suite.write_text(SUITE)
    out = tmp_path / "run"
    assert main(["run", str(suite), "--out", str(out), "--no-cache"]) == 0
    doc = json.loads((out / "results.json").read_text())
    ccrs, follow = doc["episodes"]
    [entry] = ccrs["alerts"]  # one warning onset, one alert
    alert = entry["alert"]
    assert entry["time_s"] == ccrs["first_warning_time_s"] and follow["alerts"] == []
    assert alert["backend"] == "template" and alert["urgency"] in ("low", "medium", "high", "critical")
    assert alert["message"] and alert["accident_class"] == "rear_end"
    # in the leftmost lane the template's "change lane left" is illegal: the legality stage drops it
    assert not alert["legality"]["passed"] and "change_lane_left" not in [r["action"] for r in alert["recommendations"]]
    rows = read_episode_csv(out / "episodes" / "alerted_ccrs-50.csv.gz")
    logged = [json.loads(r["alert"]) for r in rows if r["alert"]]
    assert logged == [alert]
    page = (out / "report.html").read_text()
    assert html.escape(alert["message"]) in page and alert["urgency"] in page and "corrected" in page
    assert "change_lane_left: no_solid_line_crossing → dropped" in page
    with Archive(out / "archive.sqlite") as archive:
        assert archive.conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0] == 2
        reports = archive.conn.execute("SELECT origin, alert_json FROM reports ORDER BY id").fetchall()
    warned = [json.loads(a) for o, a in reports if o == "warning"]
    assert len(warned) == 1 and warned[0]["message"] == alert["message"]  # the alert is archived with its report
    assert {o for o, _ in reports} == {"warning", "safe", "baseline_collision"}

    capsys.readouterr()
    assert main(["run", str(suite), "--out", str(out), "--no-cache", "--resume", "--alerts", "none"]) == 2
    assert "alerts differ" in capsys.readouterr().err  # a resumed run may not mix alerted and silent episodes
    quiet = tmp_path / "quiet"
    assert main(["run", str(suite), "--out", str(quiet), "--no-cache", "--no-report", "--alerts", "none",
                 "--no-archive"]) == 0
    assert [e["alerts"] for e in json.loads((quiet / "results.json").read_text())["episodes"]] == [[], []]
    assert not (quiet / "archive.sqlite").exists()
    own = tmp_path / "elsewhere" / "runs.sqlite"
    assert main(["run", str(suite), "--out", str(tmp_path / "third"), "--no-cache", "--no-report",
                 "--archive", str(own)]) == 0
    with Archive(own) as archive:
        assert archive.conn.execute("SELECT COUNT(*) FROM episodes").fetchone()[0] == 2
    capsys.readouterr()
    assert main(["run", str(suite), "--out", str(tmp_path / "bad"), "--alerts", "gpt"]) == 2
    assert "--alerts: unknown alert backend 'gpt'" in capsys.readouterr().err
    assert main(["run", str(suite), "--out", str(tmp_path / "bad"), "--alerts", "llm"]) == 2
    assert "--alert-llm-url" in capsys.readouterr().err
