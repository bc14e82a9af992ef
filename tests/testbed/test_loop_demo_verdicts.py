"""The demo suite's verdicts: what its look-alikes expect, and the reference ``ttc-aeb`` passing them closed loop."""

from __future__ import annotations

from pathlib import Path

import pytest

from envs.suite import load_suite
from testbed.runner import RunConfig, plan_episodes, run_episode

ROOT = Path(__file__).resolve().parents[2]
DEMO = load_suite(ROOT / "scenarios" / "demo.yaml")
LOOKALIKES = [s for s in DEMO.scenarios if s.family == "false-alarm"]


def test_demo_lookalikes_state_their_own_expectations():
    """A look-alike's ``expect`` replaces the default crash expectation: no warning-lead bound inherited."""
    assert len(LOOKALIKES) == 9
    for scenario in LOOKALIKES:
        assert scenario.expect.model_dump(exclude_none=True) == {"baseline": "safe", "warning": False}, scenario.id
    crashes = [s for s in DEMO.scenarios if s.family != "false-alarm"]
    assert len(crashes) == 19
    for scenario in crashes:
        assert scenario.expect.model_dump(exclude_none=True) == {
            "baseline": "collision", "warning": True, "warning_lead_s": {"min": 1.0}}, scenario.id


@pytest.mark.parametrize("job", [j for j in plan_episodes([DEMO]) if j.scenario.family == "false-alarm"],
                         ids=lambda j: j.scenario.id)
def test_ttc_aeb_passes_every_demo_lookalike(job):
    """The reference AEB on perfect state neither warns nor collides in a safe look-alike: each one passes."""
    result = run_episode(job, RunConfig(policy="ttc-aeb", anticipator="ttc-oracle"))
    assert result["status"] == "ok", result.get("error")
    assert not result["baseline"]["collision"] and not result["collision"]
    assert result["first_warning_time_s"] is None
    assert result["failures"] == [] and result["passed"]
