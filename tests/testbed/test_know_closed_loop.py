"""Knowledge observers in the real closed loop: highway-env episodes through the runner, alerted and archived."""

from __future__ import annotations

import json

from envs.suite import load_suites
from testbed.alerts.observer import AlertObserver, roads_of
from testbed.archive import Archive
from testbed.archive.observer import ArchiveObserver
from testbed.runner import RunConfig, plan_episodes, run_episode


def test_ccrs_episode_is_alerted_and_archived(tmp_path):
    suites = load_suites(["scenarios/ccr.yaml"])
    job = next(j for j in plan_episodes(suites) if j.scenario.id == "ccrs-50kmh-lat0m")
    path = tmp_path / "archive.sqlite"
    observers = [AlertObserver("template", roads=roads_of(suites)),
                 ArchiveObserver(path, "warning-aeb@ttc-oracle")]
    config = RunConfig(policy="warning-aeb", anticipator="ttc-oracle", driver=None, seed=0, video=False,
                       cache_dir=None)
    result = run_episode(job, config, None, observers)
    assert result["status"] == "ok" and result["baseline"]["collision"], result.get("error")
    alert = result["alerts"][0]["alert"]
    assert alert["accident_class"] == "rear_end" and alert["agents"][0]["side"] == "ahead"
    assert alert["legality"]["passed"] and alert["message"]
    with Archive(path) as archive:
        rows = archive.conn.execute("SELECT origin, report_json FROM reports ORDER BY id").fetchall()
    origins = [o for o, _ in rows]
    assert origins[0] == "warning" and "baseline_collision" in origins
    base = json.loads(dict(rows)["baseline_collision"])
    # a centred stationary target at 50 km/h: a rear end on the ego's front bumper, Δv = half of 13.9 m/s
    assert (base["collision_type"], base["parties"][0]["damage_area"], base["severity"]) == (
        "rear_end", "front_bumper", "moderate")
    assert base["parties"][1]["damage_area"] == "rear_bumper" and base["parties"][1]["movement"] == "stopped"
    assert base["delta_v_ms"] == round(result["baseline"]["impact_speed_ms"] / 2, 3)
    assert "ccrs-50kmh" not in json.dumps(rows)  # the scenario id is hashed
