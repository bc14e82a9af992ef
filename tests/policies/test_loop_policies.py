"""Oracles, spec parsing, warning logic and policies on hand-made ground truth (closed-form answers)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from loop_support import approach, episode

from envs.errors import InputError
from envs.specs import parse_spec
from model.oracles import NoisyOracle, TTCOracle, ttc_probability
from model.registry import make_anticipator
from policies import make_policy
from policies.warning import WarningLogic


def first_time(truths, flags):
    return next(t.time_s for t, f in zip(truths, flags) if f)


def run_policy(spec, truths, anticipator=None, fps=20, seed=0):
    policy = make_policy(spec)
    policy.reset(episode(seed=seed, fps=fps), anticipator.threshold if anticipator else 0.5)
    if anticipator:
        anticipator.reset(episode(seed=seed, fps=fps))
    return [policy.step(t, anticipator.step(None, t) if anticipator else 0.0) for t in truths]


# ----------------------------------------------------------------------------------------------- oracles


def test_ttc_probability_is_the_logistic():
    assert ttc_probability(2.5, 2.5, 0.3) == 0.5
    assert ttc_probability(2.5 - 0.3 * math.log(3), 2.5, 0.3) == pytest.approx(0.75)
    assert ttc_probability(math.inf, 2.5, 0.3) == 0.0
    assert ttc_probability(1e6, 2.5, 0.3) == 0.0


def test_ttc_oracle_warns_at_ttc0_and_is_certain_after_contact():
    truths = approach(v0_ms=20.0, gap0_m=60.0)  # TTC = 3 - t
    oracle = TTCOracle(ttc0_s=1.5)
    p = [oracle.step(None, t) for t in truths]
    assert first_time(truths, [x >= 0.5 for x in p]) == pytest.approx(1.5)
    assert truths[-1].collided and p[-1] == 1.0


def test_noisy_oracle_shift_delays_the_warning_by_shift_s():
    truths = approach(v0_ms=20.0, gap0_m=60.0)
    late = NoisyOracle(ttc0_s=1.5, shift_s=0.5)
    late.reset(episode())
    p = [late.step(None, t) for t in truths]
    assert first_time(truths, [x >= 0.5 for x in p]) == pytest.approx(2.0)


def test_noisy_oracle_dropout_false_alarms_and_seeding():
    truths = approach(v0_ms=20.0, gap0_m=60.0)
    for kwargs, value in (({"dropout": 1.0}, 0.0), ({"false_alarm_rate": 1.0}, 1.0)):
        o = NoisyOracle(**kwargs)
        o.reset(episode())
        assert {o.step(None, t) for t in truths} == {value}

    def series(seed, episode_seed):
        o = NoisyOracle(noise_std=1.0, dropout=0.2, seed=seed)
        o.reset(episode(seed=episode_seed))
        return [o.step(None, t) for t in truths]

    assert series(1, 5) == series(1, 5)
    assert series(1, 5) != series(1, 6) != series(2, 5)


def test_spec_parsing_and_errors_list_valid_names_and_keys():
    assert parse_spec("model:ckpt/a.pt,threshold=0.4", "x") == ("model", ["ckpt/a.pt"], {"threshold": "0.4"})
    assert make_anticipator("noisy-oracle:shift_s=0.5,seed=3").seed == 3
    assert make_policy("ttc-aeb:jerk_ms3=inf").jerk_ms3 == math.inf
    with pytest.raises(InputError, match="valid: ttc-oracle, noisy-oracle, objects, model:<checkpoint>"):
        make_anticipator("oracle")
    with pytest.raises(InputError, match=r"--policy: decel: unknown key \(valid: threshold, k, n, hold_s, decel_ms2"):
        make_policy("warning-aeb:decel=3")
    with pytest.raises(InputError, match="valid: none, ttc-aeb, warning-aeb, staged, driver"):
        make_policy("aeb")
    with pytest.raises(InputError, match="k: need 1 <= k <= n"):
        make_policy("none:k=3,n=2")
    with pytest.raises(InputError, match="expected float"):
        make_policy("staged:t1_s=soon")
    with pytest.raises(InputError, match="checkpoint not found"):
        make_anticipator("model:/nonexistent/ckpt.pt")


# ------------------------------------------------------------------------------------------ warning logic


def test_k_of_n_debounce_and_latch():
    logic = WarningLogic(threshold=0.5, k=2, n=3)
    p = [0.9, 0.1, 0.1, 0.9, 0.1, 0.9, 0.9, 0.1, 0.1]
    # last-3 windows: [1] [1,0] [1,0,0] [0,0,1] [0,1,0] [1,0,1] [0,1,1] [1,1,0] [1,0,0]
    assert [logic.update(0.1 * i, x) for i, x in enumerate(p)] == [False] * 5 + [True, True, True, False]
    latch = WarningLogic(threshold=0.5, hold_s=0.25)
    states = [latch.update(0.05 * i, x) for i, x in enumerate([0.9, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])]
    assert states == [True, True, True, True, True, False, False]  # held until 0.25 s after t=0


def test_frames_between_anticipator_steps_keep_the_state():
    logic = WarningLogic(threshold=0.5)
    assert [logic.update(0.05 * i, p) for i, p in enumerate([0.9, None, None, 0.1, None])] == [True, True, True, False, False]


# ------------------------------------------------------------------------------------------------ policies


def test_ttc_aeb_brakes_at_ttc_and_holds_until_not_closing():
    truths = approach(v0_ms=20.0, gap0_m=60.0, brake_from_s=2.0, decel_ms2=8.0)  # TTC 1.0 s at t = 2.0 s
    decisions = run_policy("ttc-aeb:ttc_s=1.0,decel_ms2=8", truths)
    assert first_time(truths, [d.brake_demand_ms2 > 0 for d in decisions]) == pytest.approx(2.0)
    after = [d for t, d in zip(truths, decisions) if t.time_s >= 2.0 - 1e-9]
    # TTC grows above 1 s while braking, but the threat (a closing lead) stays: the brake stays on to standstill.
    assert all(d.brake_demand_ms2 == 8.0 for d in after[:-1])
    assert not all(d.warning for d in after)


def test_release_when_warning_down_and_threat_gone():
    truths = approach(v0_ms=20.0, gap0_m=60.0, lead_speed_ms=20.0)  # never closing: no threat
    oracle = NoisyOracle(false_alarm_rate=1.0)
    decisions = run_policy("warning-aeb:k=1,n=1", truths[:5], oracle)
    assert all(d.brake_demand_ms2 == 8.0 for d in decisions)
    p = make_policy("warning-aeb")
    p.reset(episode(), 0.5)
    demands = [p.step(t, prob).brake_demand_ms2 for t, prob in zip(truths[:4], [1.0, 1.0, 0.0, 0.0])]
    assert demands == [8.0, 8.0, 0.0, 0.0]


def test_staged_stages_count_from_the_warning():
    truths = approach(v0_ms=20.0, gap0_m=60.0)
    decisions = run_policy("staged:decel1_ms2=3,t1_s=0.5,t2_s=1.0,decel_ms2=9", truths, TTCOracle(ttc0_s=2.0))
    demand_at = {round(t.time_s, 3): d.brake_demand_ms2 for t, d in zip(truths, decisions)}
    assert first_time(truths, [d.warning for d in decisions]) == pytest.approx(1.0)
    assert (demand_at[1.45], demand_at[1.5], demand_at[1.95], demand_at[2.0]) == (0.0, 3.0, 3.0, 9.0)


def test_driver_brakes_reaction_s_after_the_warning_with_a_ramp():
    truths = approach(v0_ms=20.0, gap0_m=100.0)
    decisions = run_policy("driver:reaction_s=1.2,ramp_ms3=20", truths, TTCOracle(ttc0_s=4.0))
    warn = first_time(truths, [d.warning for d in decisions])
    onset = first_time(truths, [d.brake_demand_ms2 > 0 for d in decisions])
    assert warn == pytest.approx(1.0) and onset - warn == pytest.approx(1.2)
    ramp = [d.brake_demand_ms2 for t, d in zip(truths, decisions) if t.time_s >= onset - 1e-9][:9]
    assert ramp == pytest.approx([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 8.0])  # 20 m/s³ × 0.05 s steps, capped at 8


def test_driver_miss_probability_is_seeded():
    truths = approach(v0_ms=20.0, gap0_m=100.0)
    assert not any(d.brake_demand_ms2 for d in run_policy("driver:miss_prob=1", truths, TTCOracle(ttc0_s=4.0)))
    outcomes = [any(d.brake_demand_ms2 for d in run_policy("driver:miss_prob=0.5", truths, TTCOracle(ttc0_s=4.0), seed=s))
                for s in range(40)]
    again = [any(d.brake_demand_ms2 for d in run_policy("driver:miss_prob=0.5", truths, TTCOracle(ttc0_s=4.0), seed=s))
             for s in range(40)]
    assert outcomes == again and 5 < sum(outcomes) < 35


def test_none_warns_but_never_brakes():
    truths = approach(v0_ms=20.0, gap0_m=60.0)
    decisions = run_policy("none", truths, TTCOracle())
    assert any(d.warning for d in decisions) and not any(d.brake_demand_ms2 for d in decisions)
    assert make_policy("none").latency_s == 0.0


def test_each_policy_key_is_checked_once_and_named_with_its_spec():
    from envs.brake import BrakeConfig
    from policies.params import DriverParams

    cases = {"driver:miss_prob=2": "--policy: miss_prob: must be in [0, 1] (got 2.0)",
             "ttc-aeb:ttc_s=0": "--policy: ttc_s: must be > 0 (got 0.0)",
             "warning-aeb:decel_ms2=-1": "--policy: decel_ms2: must be > 0 (got -1.0)",
             "warning-aeb:latency_s=-0.1": "--policy: latency_s: must be finite and >= 0 (got -0.1)",
             "staged:jerk_ms3=0": "--policy: jerk_ms3: must be > 0 (got 0.0)",
             "staged:t1_s=2,t2_s=1": "--policy: t1_s: need 0 <= t1_s <= t2_s (got 2.0, 1.0)",
             "none:threshold=1.5": "--policy: threshold: must be in [0, 1] (got 1.5)"}
    for spec, message in cases.items():
        with pytest.raises(InputError) as err:
            make_policy(spec)
        assert str(err.value) == message, spec
    with pytest.raises(InputError, match="ramp_ms3: must be > 0"):
        DriverParams(ramp_ms3=0.0)  # the dataclass is the check, with or without a spec
    with pytest.raises(InputError, match="latency_s: must be finite"):
        BrakeConfig(latency_s=math.inf)


def test_spec_docs_are_generated_from_the_parameter_dataclasses():
    from policies import POLICIES
    from policies.params import POLICY_PARAMS, spec_help, spec_markdown
    from testbed.commands.run import RUN_HELP

    assert {name: cls.params_type for name, cls in POLICIES.items()} == POLICY_PARAMS
    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert spec_markdown() in readme.splitlines(), "README's --policy row: regenerate with policies.params.spec_markdown()"
    assert " ".join(spec_help().split()) in " ".join(RUN_HELP.split())
    assert "staged[:decel1_ms2=4,t1_s=0.6,t2_s=1.2]" in spec_help() and "jerk_ms3 (40, inf = step)" in spec_help()
