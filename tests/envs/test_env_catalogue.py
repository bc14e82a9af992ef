"""The scenario catalogue: every scenario of scenarios/*.yaml and of the validation suites (scenarios/val/, whose
crash draws must collide and look-alikes end safely for the closed-loop model selection to mean anything) runs
without intervention and ends as its ``expect.baseline`` declares (one trial each: without background traffic the
trials are identical)."""

from __future__ import annotations

from pathlib import Path

import pytest

from envs.loop import rollout
from envs.suite import load_suites

pytestmark = pytest.mark.slow  # every test here takes seconds (many suites, simulations or renders)

CATALOGUE = Path(__file__).resolve().parents[2] / "scenarios"
SUITES = load_suites([CATALOGUE])
SCENARIOS = [sc for suite in SUITES for sc in suite.scenarios]
VALIDATION = load_suites([CATALOGUE / "val"])

REQUIRED_FAMILIES = {"ccrs", "ccrm", "ccrb", "ccrb2026", "nhtsa-fcw", "cut-in", "cut-out", "crossing", "merge",
                     "false-alarm", "cpna", "cpfa", "cpnco", "cpla", "cbna", "cbnao", "cbfa", "cbla", "cmrs", "cmrb"}


def test_catalogue_covers_the_families():
    assert REQUIRED_FAMILIES <= {sc.family for sc in SCENARIOS}
    assert {sc.road.kind for sc in SCENARIOS} == {"highway", "intersection", "merge"}
    assert all(sc.expect.baseline == "safe" for sc in SCENARIOS if sc.family == "false-alarm")


@pytest.mark.parametrize("suite", SUITES + VALIDATION, ids=[s.suite for s in SUITES + VALIDATION])
def test_baseline_outcomes(suite):
    wrong = []
    for sc in suite.scenarios:
        last = rollout(sc)[-1]
        outcome = "collision" if last.collided else "safe"
        if outcome != sc.expect.baseline:
            wrong.append(f"{sc.id}: {outcome}, declared {sc.expect.baseline}")
    assert not wrong, "\n".join(wrong)
