"""The shield of a learned braking policy: the cap in closed form, the decision env applying it step by step, and
a shielded policy braking in ``testbed run`` as it did in training."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
from policy_support import write_tiny_suite

from envs.errors import InputError
from envs.scenario import G_MS2
from model.registry import make_anticipator
from policies import make_policy
from policies.decision_env import BrakingDecisionEnv
from policies.observation import ObservationBuilder
from policies.shield import DEFAULT_CAP_MS2, Shield
from testbed.cli import main


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A crash 3.2 s ahead (index 0: the gate fires after a while) and a safe look-alike (index 1)."""
    return write_tiny_suite(tmp_path_factory.mktemp("suite"), gap_m=45.0, duration_s=5.0)


def test_the_cap_holds_only_while_the_gate_does_not_brake():
    shield = Shield("warning-aeb")
    assert shield.cap_ms2 == DEFAULT_CAP_MS2 == 0.0  # by default no braking before the gate's
    assert shield.apply(8.0, 0.0) == 0.0 and shield.apply(1.0, 0.0) == 0.0
    assert shield.apply(8.0, 6.0) == 8.0 and shield.apply(2.0, 6.0) == 2.0  # the gate brakes: any demand
    assert shield.apply(0.0, 6.0) == 0.0
    gentle = Shield("staged", 1.5)  # pre-braking below 0.25 g allowed
    assert gentle.apply(1.0, 0.0) == 1.0 and gentle.apply(8.0, 0.0) == 1.5 and gentle.apply(8.0, 0.1) == 8.0
    assert Shield.from_dict(gentle.to_dict()) == gentle and Shield.from_dict(None) is None
    assert Shield.from_dict({"gate": "staged", "cap_ms2": 1.5}) == gentle  # a card from before the floor: none


def test_the_floor_lets_learning_only_add_to_the_gates_braking():
    floor = Shield("warning-aeb", floor=True)
    assert floor.apply(0.0, 8.0) == 8.0 and floor.apply(2.0, 8.0) == 8.0  # never softer than the gate
    assert floor.apply(9.5, 8.0) == 9.5  # harder: the learned demand
    assert floor.apply(9.5, 0.0) == 0.0  # the cap still holds until the gate brakes
    assert Shield("staged", 1.5, True).apply(0.0, 0.0) == 0.0 and Shield("staged", 1.5, True).apply(0.0, 3.0) == 3.0
    assert Shield.from_dict(floor.to_dict()) == floor and floor.to_dict()["floor"] is True
    assert floor.with_gate("staged") == Shield("staged", 0.0, True)


def test_a_bad_shield_is_one_input_error():
    with pytest.raises(InputError, match=r"--shield-cap: must be in \[0, 2.4525\) m/s², below 0.25 g"):
        Shield("warning-aeb", 0.25 * G_MS2)
    with pytest.raises(InputError, match="--shield-cap"):
        Shield("warning-aeb", -0.1)
    with pytest.raises(InputError, match="--shield: must be a hand-written policy, not a learned one"):
        Shield("sb3:policy.zip")
    with pytest.raises(InputError, match="unknown policy 'aeb'"):
        Shield("aeb")
    with pytest.raises(InputError, match="--shield-floor: must be true or false"):
        Shield("warning-aeb", floor="yes")  # type: ignore[arg-type]


def test_train_policy_refuses_a_gate_other_than_the_expert_in_one_line(tiny, tmp_path, capsys):
    base = ["train-policy", "--suites", str(tiny), "--anticipator", "ttc-oracle", "--steps", "10", "--no-eval",
            "--out", str(tmp_path / "p.zip")]
    assert main([*base, "--warm-start", "warning-aeb", "--shield", "staged"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--shield: the shield's gate 'staged' and the warm start's expert 'warning-aeb'" in err[0]
    assert main([*base, "--shield", "warning-aeb", "--shield-cap", "3"]) == 2
    assert "--shield-cap: must be in [0, 2.4525)" in capsys.readouterr().err
    for flag in (["--shield-floor"], ["--shield-cap", "1"]):  # a shield's options without a shield
        assert main([*base, *flag]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"{flag[0]}: needs --shield" in err[0]
    assert not (tmp_path / "p.zip").exists()


@pytest.mark.slow
def test_the_env_caps_the_agents_demand_until_the_gate_brakes(tiny):
    from envs.loop import episode_steps
    from policies.decision_env import TRAINING_BRAKE

    cap = 1.5
    env = BrakingDecisionEnv(suites=[str(tiny)], anticipator="ttc-oracle", shield=Shield("warning-aeb", cap))
    with pytest.raises(InputError, match="the shield's gate 'warning-aeb' and the warm start's expert 'staged' must be the same"):
        BrakingDecisionEnv(suites=[str(tiny)], anticipator="ttc-oracle", expert="staged", shield=Shield("warning-aeb"))
    for index, gate_fires in ((0, True), (1, False)):  # the crash: the gate fires; the look-alike: it never does
        _, info = env.reset(seed=0, options={"episode": index})
        gate, applied = [info["expert_demand_ms2"]], []
        while True:  # the agent asks for 10 m/s² at every step
            _, _, terminated, truncated, info = env.step(np.array([10.0], np.float32))
            applied.append(info["brake_demand_ms2"])
            if terminated or truncated:
                break
            gate.append(info["expert_demand_ms2"])
        assert applied == [10.0 if g > 0 else pytest.approx(cap) for g in gate[: len(applied)]]
        assert (max(gate) > 0) == gate_fires and applied[0] == pytest.approx(cap)
    assert not info["baseline_collided"] and max(applied) < 0.25 * G_MS2  # the look-alike: never 0.25 g

    # cap 0 (the default): until the gate first brakes, the shielded run is the gate's own run, step for step
    env = BrakingDecisionEnv(suites=[str(tiny)], anticipator="ttc-oracle", shield=Shield("warning-aeb"))
    for index in (0, 1):
        scenario, seed = env.pool[index]
        own = list(episode_steps(scenario, seed, brake=TRAINING_BRAKE, anticipator=make_anticipator("ttc-oracle"),
                                 policy=make_policy("warning-aeb")))
        first = next((i for i, s in enumerate(own) if s.brake_demand_ms2 > 0), len(own) - 1)
        builder = ObservationBuilder(env.observation_spec)
        builder.reset(own[0].episode)
        expected = [builder.observe(s.truth, s.probability) for s in own[: first + 1]]
        obs, _ = env.reset(seed=0, options={"episode": index})
        seen = [obs]
        for _ in range(first):
            obs, *_ = env.step(np.array([10.0], np.float32))
            seen.append(obs)
        np.testing.assert_array_equal(np.array(seen), np.array(expected))
        assert (first < len(own) - 1) == (index == 0)  # the gate fires in the crash only


@pytest.mark.slow
def test_with_the_floor_an_agent_that_never_brakes_drives_the_gates_own_run(tiny):
    from envs.loop import episode_steps
    from policies.decision_env import TRAINING_BRAKE

    env = BrakingDecisionEnv(suites=[str(tiny)], anticipator="ttc-oracle", shield=Shield("warning-aeb", floor=True))
    for index in (0, 1):  # the whole episode, not only until the gate fires: the floor is the gate's demand
        scenario, seed = env.pool[index]
        own = list(episode_steps(scenario, seed, brake=TRAINING_BRAKE, anticipator=make_anticipator("ttc-oracle"),
                                 policy=make_policy("warning-aeb")))
        builder = ObservationBuilder(env.observation_spec)
        builder.reset(own[0].episode)
        expected = [builder.observe(s.truth, s.probability) for s in own]
        obs, _ = env.reset(seed=0, options={"episode": index})
        seen, applied = [obs], []
        for _ in range(len(own) - 1):
            obs, _, terminated, truncated, info = env.step(np.array([0.0], np.float32))
            seen.append(obs)
            applied.append(info["brake_demand_ms2"])
        assert terminated or truncated
        np.testing.assert_array_equal(np.array(seen), np.array(expected))
        assert applied == [s.brake_demand_ms2 for s in own[:-1]]
        assert (max(applied) > 0) == (index == 0)
    # an agent asking 9.5 m/s² throughout gets 0 until the gate fires and 9.5, not the gate's 8, after
    _, info = env.reset(seed=0, options={"episode": 0})
    gate, applied = [info["expert_demand_ms2"]], []
    while True:
        _, _, terminated, truncated, info = env.step(np.array([9.5], np.float32))
        applied.append(info["brake_demand_ms2"])
        if terminated or truncated:
            break
        gate.append(info["expert_demand_ms2"])
    assert applied == [9.5 if g > 0 else 0.0 for g in gate[: len(applied)]] and 9.5 in applied


@pytest.mark.slow
def test_a_shielded_policy_brakes_in_testbed_run_as_in_training(tiny, tmp_path, capsys):
    torch.set_num_threads(1)
    out = tmp_path / "shielded.zip"
    rc = main(["train-policy", "--suites", str(tiny), "--anticipator", "ttc-oracle", "--warm-start", "warning-aeb",
               "--warm-start-episodes", "4", "--shield", "warning-aeb", "--shield-floor", "--steps", "128", "--envs", "2",
               "--workers", "1", "--n-steps", "32", "--no-eval", "--out", str(out)])
    assert rc == 0
    card = json.loads(out.with_suffix(".json").read_text())
    assert card["shield"] == {"gate": "warning-aeb", "cap_ms2": DEFAULT_CAP_MS2, "floor": True}
    policy = make_policy(f"sb3:{out}")
    assert policy.record()["shield"] == card["shield"] and make_policy(f"sb3:{out},shield=none").shield is None
    assert make_policy(f"sb3:{out},shield=staged").shield == Shield("staged", DEFAULT_CAP_MS2, floor=True)
    # step by step, the deployed policy's demands are the ones the training env's brake got for the same actions
    from testbed.runner import simulate

    env = BrakingDecisionEnv(suites=[str(tiny)], anticipator="ttc-oracle", shield=Shield("warning-aeb", floor=True))
    for index, (scenario, seed) in enumerate(env.pool):
        obs, _ = env.reset(seed=0, options={"episode": index})
        applied = []
        while True:
            action, _ = policy.model.predict(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step(action)
            applied.append(info["brake_demand_ms2"])
            if terminated or truncated:
                break
        run = simulate(scenario, seed, policy.brake_config(), anticipator=make_anticipator("ttc-oracle"), policy=policy)
        assert run.log.brake_demand_ms2[: len(applied)] == pytest.approx(applied, abs=1e-6)
    rc = main(["run", str(tiny), "--policy", f"sb3:{out}", "--anticipator", "ttc-oracle", "--out", str(tmp_path / "r"),
               "--no-cache", "--no-report", "--no-archive"])
    doc = json.loads((tmp_path / "r" / "results.json").read_text())
    assert rc in (0, 1) and doc["policy_info"]["shield"] == card["shield"]
    assert main(["run", str(tiny), "--policy", f"sb3:{out},shield=sb3:x.zip", "--anticipator", "ttc-oracle",
                 "--out", str(tmp_path / "bad"), "--no-cache"]) == 2
    assert "must be a hand-written policy" in capsys.readouterr().err.strip().splitlines()[-1]
