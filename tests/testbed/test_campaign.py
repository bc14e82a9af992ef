"""``testbed.run_campaign``: what ``testbed run`` does, from Python, with the same outputs."""

from __future__ import annotations

import json

import pytest
from suite_support import crash_and_lookalike

import testbed
from envs.errors import InputError
from testbed.cli import main


def test_run_campaign_writes_what_the_cli_writes(tmp_path, write_yaml):
    suite = write_yaml("suite.yaml", crash_and_lookalike("lib", "ccrs-50", 50))
    doc = testbed.run_campaign([suite], testbed.RunConfig(policy="ttc-aeb"), tmp_path / "lib", report=False)
    assert {p.name for p in (tmp_path / "lib").iterdir()} >= {"results.json", "junit.xml", "archive.sqlite", "run.json"}
    assert [e["outcome"] for e in doc["episodes"]] == ["avoided", "safe"]
    assert main(["run", str(suite), "--policy", "ttc-aeb", "--out", str(tmp_path / "cli"), "--no-report",
                 "--no-cache"]) == 0
    cli = json.loads((tmp_path / "cli" / "results.json").read_text())
    assert cli["episodes"] == doc["episodes"]
    assert cli["summary"] == doc["summary"]


def test_run_campaign_validates_before_writing(tmp_path, write_yaml):
    suite = write_yaml("suite.yaml", crash_and_lookalike("lib", "ccrs-50", 50))
    with pytest.raises(InputError, match="--alerts: unknown alert backend"):
        testbed.run_campaign([suite], testbed.RunConfig(), tmp_path / "out", alerts="loud")
    with pytest.raises(InputError, match="--policy"):
        testbed.run_campaign([suite], testbed.RunConfig(policy="warning-aeb:decel_ms2=0"), tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_a_campaign_on_two_workers_writes_what_one_writes(tmp_path, monkeypatch):
    from shard_support import comparable, write_scale_suite

    import testbed.report as report

    monkeypatch.setattr(report, "POOL_MIN_EPISODES", 2)  # the figures too are drawn on the campaign's warm pool
    suite = write_scale_suite(tmp_path)
    one = testbed.run_campaign([suite], testbed.RunConfig(policy="ttc-aeb"), tmp_path / "one", workers=1, plots="all")
    two = testbed.run_campaign([suite], testbed.RunConfig(policy="ttc-aeb"), tmp_path / "two", workers=2, plots="all")
    assert comparable(one) == comparable(two)
    page = (tmp_path / "two" / "report.html").read_text()
    figures = page.count('<svg class="fig"')
    assert figures == (tmp_path / "one" / "report.html").read_text().count('<svg class="fig"') == len(two["episodes"])
