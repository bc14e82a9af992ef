"""Learned braking policies: the decision env, its observation and reward, training, and ``--policy sb3:<zip>``."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import shutil

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env
from loop_support import approach, episode
from policy_support import write_tiny_suite

import policies
from envs.errors import InputError
from envs.loop import rollout
from envs.scenario import G_MS2
from model.registry import make_anticipator
from policies import make_policy
from policies.decision_env import TRAINING_BRAKE, BrakingDecisionEnv, RewardConfig
from policies.observation import ObservationBuilder, ObservationSpec
from testbed.cli import main


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """A crash (index 0 of the env pool) and a safe look-alike (index 1)."""
    return write_tiny_suite(tmp_path_factory.mktemp("suite"))


def train(tiny, out, seed=0, workers=1, steps=256):
    rc = main(["train-policy", "--suites", str(tiny), "--anticipator", "ttc-oracle", "--steps", str(steps),
               "--envs", "2", "--workers", str(workers), "--n-steps", "64", "--seed", str(seed),
               "--eval-suites", str(tiny), "--no-eval" if workers == 2 else "--eval-every=0", "--out", str(out),
               "--cache", str(out.parent / "cache")])
    assert rc == 0
    return json.loads(out.with_suffix(".json").read_text())


@pytest.fixture(scope="module")
def trained(tiny, tmp_path_factory):
    torch.set_num_threads(1)
    out = tmp_path_factory.mktemp("policy") / "ppo.zip"
    return out, train(tiny, out)


def weights(path):
    from stable_baselines3 import PPO

    return PPO.load(path, device="cpu").policy.state_dict()


# ------------------------------------------------------------------------------------------- the env


@pytest.mark.slow
def test_decision_env_passes_the_gymnasium_checker(tiny):
    env = gym.make(policies.DECISION_ENV_ID, suites=[str(tiny)], anticipator="ttc-oracle")
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and env.action_space.shape == (1,)
    assert env.action_space.low[0] == 0.0 and env.action_space.high[0] == 10.0


def test_observation_has_no_ground_truth_without_the_flag():
    assert not any(f.startswith("gt_") for f in ObservationSpec().fields())
    # two states that differ only in what the simulator knows: the gap and TTC to the lead
    near, far = approach(gap0_m=20.0)[3], approach(gap0_m=60.0)[3]
    assert near.gap_m != far.gap_m and near.ttc_s != far.ttc_s and near.ego == far.ego

    def vector(truth, spec):
        builder = ObservationBuilder(spec)
        builder.reset(episode())
        return builder.observe(truth, 0.3)

    plain = ObservationSpec()
    assert np.array_equal(vector(near, plain), vector(far, plain))  # nothing in it depends on gap or TTC
    expected = [0.0] * 9 + [0.3, near.ego.speed_ms / 40.0, near.ego.accel_ms2 / 10.0, near.brake_decel_ms2 / 10.0]
    np.testing.assert_allclose(vector(near, plain), np.array(expected, np.float32))
    opted = ObservationSpec(ground_truth=True)
    a, b = vector(near, opted), vector(far, opted)
    assert opted.fields()[-2:] == ("gt_gap", "gt_ttc") and not np.array_equal(a, b)
    np.testing.assert_allclose(a[-2:], [near.gap_m / 100.0, min(near.ttc_s / 10.0, 1.0)], rtol=1e-6)


@pytest.mark.slow
def test_env_observation_is_the_vehicles_view_of_the_loop(tiny):
    env = BrakingDecisionEnv(suites=[str(tiny)], anticipator="ttc-oracle")
    scenario, seed = env.pool[0]
    truths = rollout(scenario, seed)  # zero demand: the baseline
    oracle = make_anticipator("ttc-oracle")
    oracle.reset(episode(seed))
    probabilities = [oracle.step(None, t) for t in truths]
    obs, _ = env.reset(seed=0, options={"episode": 0})
    seen = [obs]
    while True:
        obs, _, terminated, truncated, _ = env.step(np.zeros(1, np.float32))
        seen.append(obs)
        if terminated or truncated:
            break
    assert len(seen) == len(truths) and all(o.shape == (13,) for o in seen)
    for i, (o, t) in enumerate(zip(seen, truths)):
        history = ([0.0] * 10 + probabilities[: i + 1])[-10:]
        expected = np.clip(np.array(history + [t.ego.speed_ms / 40, t.ego.accel_ms2 / 10, t.brake_decel_ms2 / 10],
                                    np.float32), *ObservationSpec().bounds())
        np.testing.assert_allclose(o, expected, atol=1e-6)


@pytest.mark.slow
def test_counterfactual_reward_in_closed_form(tiny):
    cfg = RewardConfig()
    env = BrakingDecisionEnv(suites=[str(tiny)], anticipator="ttc-oracle", reward=cfg)
    # the crash, no braking: one collision cost at contact, by the relative impact speed
    scenario, seed = env.pool[0]
    crash = rollout(scenario, seed)
    env.reset(seed=0, options={"episode": 0})
    rewards = []
    while True:
        _, r, terminated, truncated, info = env.step(np.zeros(1, np.float32))
        rewards.append(r)
        if terminated or truncated:
            break
    assert terminated and info["collided"] and crash[-1].collision is not None
    assert sum(rewards) == pytest.approx(-(cfg.collision_cost + cfg.impact_cost_per_ms * crash[-1].collision.impact_speed_ms))
    assert all(r == 0.0 for r in rewards[:-1])
    # the look-alike braked at a constant demand: its deceleration on the 0.25 g scale, one jerk cost for the step
    # to the demand, and, where the delivered deceleration reaches 0.25 g (2.45 m/s²), the false activation once
    scenario, seed = env.pool[1]
    dt = 1.0 / scenario.fps
    for demand, activates in ((3.0, True), (2.0, False)):
        braked = rollout(scenario, seed, demand=lambda truth: demand, brake=TRAINING_BRAKE)  # noqa: B023 - used at once
        env.reset(seed=0, options={"episode": 1})
        rewards = []
        while True:
            _, r, terminated, truncated, _ = env.step(np.array([demand], np.float32))
            rewards.append(r)
            if terminated or truncated:
                break
        expected = [-cfg.false_brake_cost * t.brake_decel_ms2 / (0.25 * G_MS2) * dt for t in braked[1:]]
        expected[0] -= cfg.jerk_cost * demand / 10.0
        reached = [i for i, t in enumerate(braked[1:]) if t.brake_decel_ms2 >= 0.25 * G_MS2]
        assert bool(reached) == activates
        if reached:  # the actuator's latency and jerk limit put it a few steps in
            assert 0 < reached[0] < len(expected) - 1
            expected[reached[0]] -= cfg.false_activation_cost
        last = braked[-1]
        if last.ego.speed_ms < 0.1 and last.lead_id is not None and last.gap_m > cfg.short_margin_m:
            expected[-1] -= cfg.short_cost * min((last.gap_m - cfg.short_margin_m) / 20.0, 1.0)
        assert max(t.brake_decel_ms2 for t in braked) == pytest.approx(demand)
        np.testing.assert_allclose(rewards, expected, rtol=1e-9, atol=1e-12)


@pytest.mark.slow
def test_an_expert_beside_the_agent_reports_the_demands_of_its_own_run(tiny):
    from envs.loop import episode_steps

    env = BrakingDecisionEnv(suites=[str(tiny)], anticipator="ttc-oracle", expert="warning-aeb")
    scenario, seed = env.pool[0]
    # independent: the expert itself in the loop, as testbed run drives it
    own = list(episode_steps(scenario, seed, brake=TRAINING_BRAKE, anticipator=make_anticipator("ttc-oracle"),
                             policy=make_policy("warning-aeb")))
    _, info = env.reset(seed=0, options={"episode": 0})
    demands, last = [info["expert_demand_ms2"]], info
    while True:
        _, _, terminated, truncated, last = env.step(np.array([demands[-1]], np.float32))
        if terminated or truncated:
            break
        demands.append(last["expert_demand_ms2"])
    assert demands == pytest.approx([s.brake_demand_ms2 for s in own[: len(demands)]])
    assert max(demands) > 0 and not last["collided"] and own[-1].truth.collision is None
    # the expert only watches: the agent's zero demand gives the baseline's collision
    env.reset(seed=0, options={"episode": 0})
    while True:
        _, _, terminated, truncated, last = env.step(np.zeros(1, np.float32))
        if terminated or truncated:
            break
    assert last["collided"] and max(demands) > 0


def test_reward_weights_parse_from_the_command_line():
    assert RewardConfig.parse("") == RewardConfig()
    assert RewardConfig.parse("false_activation_cost=20, jerk_cost=0") == dataclasses.replace(
        RewardConfig(), false_activation_cost=20.0, jerk_cost=0.0)
    for text, message in (("crash_cost=1", "unknown reward weight 'crash_cost' (valid: collision_cost"),
                          ("jerk_cost", "unknown reward weight 'jerk_cost'"),
                          ("jerk_cost=x", "jerk_cost must be a number"),
                          ("jerk_cost=-1", "must be a finite number >= 0"),
                          ("jerk_cost=inf", "must be a finite number >= 0")):
        with pytest.raises(InputError, match=re.escape(message)):
            RewardConfig.parse(text)


def test_the_snapshot_choice_keeps_the_most_points_within_the_false_activation_budget():
    from policies.training import choose_snapshot

    evals = [{"step": 0, "ncap_points": 10.0, "false_activations": 0},
             {"step": 100, "ncap_points": 14.0, "false_activations": 2},
             {"step": 200, "ncap_points": 12.0, "false_activations": 0},
             {"step": 300, "ncap_points": 12.0, "false_activations": 1}]
    assert choose_snapshot(evals, 0)["step"] == 200
    assert choose_snapshot(evals, 1)["step"] == 200  # a tie: the earlier step
    assert choose_snapshot(evals, 2)["step"] == 100
    assert choose_snapshot(evals[1:2], 1) is None


# ------------------------------------------------------------------------------------- train and run


@pytest.mark.slow
def test_trained_policy_runs_in_testbed_run_as_it_acted_in_training(trained, tiny, tmp_path):
    out, card = trained
    assert card["ground_truth"] is False and card["anticipator"]["name"] == "ttc-oracle" and card["seed"] == 0
    assert card["trained_steps"] >= 256 and card["observation"] == {"history": 10, "sensor": None, "ground_truth": False,
                                                                 "probability": "linear"}
    assert [e["step"] for e in card["evaluations"]] == [card["trained_steps"]]
    rc = main(["run", str(tiny), "--policy", f"sb3:{out}", "--anticipator", "ttc-oracle", "--out", str(tmp_path / "run"),
               "--no-cache", "--no-report", "--no-archive"])
    assert rc in (0, 1)
    doc = json.loads((tmp_path / "run" / "results.json").read_text())
    assert [e["status"] for e in doc["episodes"]] == ["ok", "ok"]
    assert doc["policy_info"]["ground_truth"] is False and doc["policy_info"]["policy_sha256"] == card["policy_sha256"]
    assert all(e["files_sha256"]["policy"] == card["policy_sha256"] for e in doc["episodes"])
    # the deployed policy brakes exactly as the agent did in the training env, step by step
    from testbed.runner import simulate

    env = BrakingDecisionEnv(suites=[str(tiny)], anticipator="ttc-oracle")
    policy = make_policy(f"sb3:{out}")
    for index, (scenario, seed) in enumerate(env.pool):
        obs, _ = env.reset(seed=0, options={"episode": index})
        demands = []
        while True:
            action, _ = policy.model.predict(obs, deterministic=True)
            demands.append(float(np.clip(action[0], 0.0, 10.0)))
            obs, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                break
        run = simulate(scenario, seed, policy.brake_config(), anticipator=make_anticipator("ttc-oracle"), policy=policy)
        assert run.log.brake_demand_ms2[: len(demands)] == pytest.approx(demands, abs=1e-6)


@pytest.mark.slow
def test_runs_refuse_another_anticipator_or_observation(trained, tiny, tmp_path, capsys):
    out, _ = trained
    args = [str(tiny), "--out", str(tmp_path / "r"), "--no-cache"]
    assert main(["run", *args, "--policy", f"sb3:{out}", "--anticipator", "noisy-oracle"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "trained with anticipator 'ttc-oracle'" in err and "noisy-oracle" in err
    assert main(["run", *args, "--policy", f"sb3:{out},history=4", "--anticipator", "ttc-oracle"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "trained with history=10" in err
    assert main(["run", *args, "--policy", f"sb3:{out},ground_truth=true", "--anticipator", "ttc-oracle"]) == 2
    assert "trained with ground_truth=False" in capsys.readouterr().err
    # the card must describe this very zip
    other = tmp_path / "other.zip"
    shutil.copy(out, other)
    card = json.loads(out.with_suffix(".json").read_text())
    other.with_suffix(".json").write_text(json.dumps({**card, "policy_sha256": "0" * 64}))
    with pytest.raises(InputError, match="the card describes another zip"):
        make_policy(f"sb3:{other}")
    other.with_suffix(".json").unlink()
    with pytest.raises(InputError, match="no card other.json"):
        make_policy(f"sb3:{other}")
    assert not (tmp_path / "r" / "results.json").exists()


def test_training_leaves_nothing_in_the_temp_dir(tiny, tmp_path, monkeypatch):
    """SB3's default logger makes an empty ``SB3-<time>`` folder in the temp dir on every ``learn()``."""
    import tempfile

    temp = tmp_path / "temp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))
    train(tiny, tmp_path / "quiet.zip")
    assert [p.name for p in temp.iterdir() if p.name.startswith("SB3-")] == []


@pytest.mark.slow
def test_same_seed_same_weights_and_evaluations_for_any_workers(trained, tiny, tmp_path):
    out, card = trained
    again = train(tiny, tmp_path / "again.zip")
    subproc = train(tiny, tmp_path / "subproc.zip", workers=2)  # SubprocVecEnv: the same rollouts
    other = train(tiny, tmp_path / "seed1.zip", seed=1)
    first, second, third = weights(out), weights(tmp_path / "again.zip"), weights(tmp_path / "subproc.zip")
    assert all(torch.equal(first[k], second[k]) and torch.equal(first[k], third[k]) for k in first)
    assert any(not torch.equal(first[k], v) for k, v in weights(tmp_path / "seed1.zip").items())
    assert again["evaluations"] == card["evaluations"] and other["seed"] == 1 and subproc["evaluations"] == []
    strip = lambda c: {k: v for k, v in c.items() if k not in ("policy_sha256", "evaluations")}  # noqa: E731
    assert strip(again) == strip(card)


@pytest.mark.slow
def test_a_warm_start_clones_the_expert_and_the_budget_picks_the_snapshot(tiny, tmp_path, capsys):
    out = tmp_path / "warm.zip"
    argv = ["train-policy", "--suites", str(tiny), "--anticipator", "ttc-oracle", "--warm-start", "warning-aeb",
            "--warm-start-episodes", "8", "--warm-start-rounds", "3", "--steps", "128", "--envs", "2", "--workers", "1",
            "--n-steps", "32",
            "--eval-suites", str(tiny), "--eval-every", "64", "--max-false-activations", "0",
            "--reward", "false_activation_cost=20", "--out", str(out), "--cache", str(tmp_path / "cache")]
    assert main(argv) == 0
    card = json.loads(out.with_suffix(".json").read_text())
    warm = card["warm_start"]
    # three rounds (the expert drives 3 episodes, then the fitted policy 3 and 2, the expert labelling)
    assert warm["expert"] == "warning-aeb" and [d["episodes"] for d in warm["demonstrations"]] == [3, 3, 2]
    assert sum(d["braking_steps"] for d in warm["demonstrations"]) > 0
    assert warm["fit"]["agreement"] >= 0.98 and warm["fit"]["agreement_braking"] >= 0.95
    assert card["reward"]["false_activation_cost"] == 20.0 and card["max_false_activations"] == 0
    # step 0 is the warm policy: it acts as the expert does on these episodes (the crash avoided, the look-alike not
    # braked for); the kept snapshot is within the budget
    steps = [e["step"] for e in card["evaluations"]]
    assert steps == [0, 64, 128]
    assert card["evaluations"][0]["avoided"] == 1 and card["evaluations"][0]["false_activations"] == 0
    chosen = next(e for e in card["evaluations"] if e["step"] == card["chosen_step"])
    assert chosen["false_activations"] == 0
    assert "kept the snapshot of step" in capsys.readouterr().err
    # the same recipe gives the same weights
    again = tmp_path / "again.zip"
    assert main([*argv[:-4], "--out", str(again), "--cache", str(tmp_path / "cache")]) == 0
    for k, v in weights(out).items():
        assert torch.equal(v, weights(again)[k]), k


def test_a_warm_start_needs_ppo_and_a_budget_needs_evaluations(tiny, tmp_path, capsys):
    base = ["train-policy", "--suites", str(tiny), "--anticipator", "ttc-oracle", "--steps", "10",
            "--out", str(tmp_path / "p.zip")]
    assert main([*base, "--algo", "sac", "--warm-start", "warning-aeb", "--no-eval"]) == 2
    assert "a warm start fits PPO's Gaussian policy" in capsys.readouterr().err
    assert main([*base, "--max-false-activations", "0", "--no-eval"]) == 2
    assert "drop --no-eval" in capsys.readouterr().err
    assert main([*base, "--warm-start", "sb3:x.zip", "--no-eval"]) == 2
    assert capsys.readouterr().err.strip()
    assert main([*base, "--reward", "nope=1", "--no-eval"]) == 2
    assert "unknown reward weight 'nope'" in capsys.readouterr().err
    assert not (tmp_path / "p.zip").exists()


def test_observation_spec_checks_its_keys():
    with pytest.raises(InputError, match="history: must be an integer >= 1"):
        ObservationSpec(history=0)
    with pytest.raises(InputError, match="unknown sensor 'lidar'"):
        ObservationSpec(sensor="lidar")
    spec = ObservationSpec(history=3, sensor="objects", ground_truth=True)
    assert spec.dim == 3 + 3 + 3 + 2 and ObservationSpec.from_dict(spec.to_dict()) == spec
    assert dataclasses.asdict(spec) == {"history": 3, "sensor": "objects", "ground_truth": True,
                                        "probability": "linear"}
    low, high = spec.bounds()
    assert low.shape == high.shape == (spec.dim,) and bool(np.all(low < high))
    assert not math.isnan(float(high.sum()))
    with pytest.raises(InputError, match="unknown probability scale 'log'"):
        ObservationSpec(probability="log")
    # a card written before the probability scale existed reads as linear
    assert ObservationSpec.from_dict({"history": 3, "sensor": None, "ground_truth": False}).probability == "linear"


def test_a_logit_history_is_the_log_odds_scaled_and_clipped():
    from policies.observation import LOGIT_SCALE

    spec = ObservationSpec(history=4, probability="logit")
    assert spec.bounds()[0][:4].tolist() == [-1.0] * 4 and spec.describe().endswith(",probability=logit")
    builder = ObservationBuilder(spec)
    builder.reset(episode(0))
    truth = approach()[0]
    for p in (0.5, 0.98, 1.0):
        obs = builder.observe(truth, p)
    expected = [-1.0, 0.0, math.log(0.98 / 0.02) / LOGIT_SCALE, 1.0]  # the empty slot (0) is the bound
    np.testing.assert_allclose(obs[:4], expected, rtol=1e-6)
    assert obs[4] == pytest.approx(truth.ego.speed_ms / 40)


def test_unknown_policy_lists_the_learned_one():
    with pytest.raises(InputError, match=r"sb3:<policy.zip>"):
        make_policy("ppo")
    with pytest.raises(InputError, match="policy file not found"):
        make_policy("sb3:/nonexistent/policy.zip")


def test_train_policy_refuses_bad_input(tiny, tmp_path, capsys):
    base = ["train-policy", "--suites", str(tiny), "--anticipator", "ttc-oracle", "--steps", "10", "--no-eval"]
    assert main([*base, "--algo", "dqn", "--out", str(tmp_path / "p.zip")]) == 2
    assert "unknown algorithm 'dqn'" in capsys.readouterr().err
    assert main([*base, "--out", str(tmp_path / "p.bin")]) == 2
    assert "must end in .zip" in capsys.readouterr().err
    assert main([*base, "--sensor", "lidar", "--out", str(tmp_path / "p.zip")]) == 2
    assert "unknown sensor" in capsys.readouterr().err
    assert not (tmp_path / "p.zip").exists()


@pytest.mark.slow
def test_objects_sensor_reads_the_lead_with_noise_not_truth(tiny):
    spec = ObservationSpec(history=2, sensor="objects")
    env = BrakingDecisionEnv(suites=[str(tiny)], anticipator="ttc-oracle", observation=spec)
    scenario, seed = env.pool[0]  # the parked car ahead in the ego's lane
    truths = rollout(scenario, seed)
    obs, _ = env.reset(seed=0, options={"episode": 0})
    seen = [obs]
    for _ in range(10):
        obs, *_ = env.step(np.zeros(1, np.float32))
        seen.append(obs)
    assert spec.fields()[-3:] == ("obj_present", "obj_range", "obj_range_rate") and seen[0].shape == (spec.dim,)
    detected = [(o, t) for o, t in zip(seen, truths) if o[-3] == 1.0]
    assert len(detected) >= 8  # the detector misses now and then (seeded), never most of the time at 30 m
    assert all(list(o[-3:]) == [0.0, 2.5, 0.0] for o, _ in zip(seen, truths) if o[-3] != 1.0)  # a miss reads "nothing"
    for o, t in detected:
        range_m, rate_ms = o[-2] * 100.0, o[-1] * 30.0
        assert range_m == pytest.approx(t.gap_m, rel=0.1, abs=0.6)  # range noise: 2 % + 0.15 m (1 sigma)
        assert rate_ms == pytest.approx(-t.ego.speed_ms, abs=1.6)  # the car is parked: it closes at the ego's speed
    assert any(abs(o[-2] * 100.0 - t.gap_m) > 1e-3 for o, t in detected)  # measured, not copied


def test_anticipator_identity_is_the_checkpoint_not_the_path(tmp_path):
    from model.registry import OBJECTS_CHECKPOINT
    from policies.learned import anticipator_identity, same_anticipator

    copy = tmp_path / "copy.safetensors"
    shutil.copy(OBJECTS_CHECKPOINT, copy)
    shipped = anticipator_identity("objects")
    assert same_anticipator(shipped, anticipator_identity(f"model:{copy}"))
    assert same_anticipator({**shipped, "name": "objects"}, anticipator_identity(f"objects:checkpoint={copy}"))
    assert not same_anticipator(shipped, anticipator_identity(f"model:{copy},threshold=0.5"))
    copy.write_bytes(copy.read_bytes() + b" ")
    assert not same_anticipator(shipped, anticipator_identity(f"model:{copy}"))
    assert not same_anticipator(anticipator_identity("ttc-oracle"), anticipator_identity("noisy-oracle"))
    assert same_anticipator(anticipator_identity("noisy-oracle:seed=1,dropout=0"),
                            anticipator_identity("noisy-oracle:dropout=0,seed=1"))


def test_report_names_the_ground_truth_flag_of_a_learned_policy():
    from testbed.report import _learned_policy_note

    assert _learned_policy_note(None) == ""
    assert "ppo policy, ground truth in its observation: no" in _learned_policy_note({"algo": "ppo", "ground_truth": False})
    assert "<b>yes</b>" in _learned_policy_note({"algo": "sac", "ground_truth": True})


def test_decision_env_is_registered_under_its_id(tiny):
    env = gym.make(f"policies.decision_env:{policies.DECISION_ENV_ID}", suites=[str(tiny)], anticipator="ttc-oracle")
    assert isinstance(env.unwrapped, BrakingDecisionEnv) and len(env.unwrapped.pool) == 2
    assert gym.make(policies.DECISION_ENV_ID, suites=[str(tiny)]).unwrapped.anticipator_spec == "ttc-oracle"
