"""testbed/Scenario-v0 trains with stable-baselines3 as a new user would: PPO under SB3's Monitor and Gymnasium's
RecordEpisodeStatistics. Both write their episode statistics to ``info["episode"]``; the env's own episode info
lives under ``info["testbed_episode"]`` (before the rename PPO crashed in ``dump_logs``)."""

from __future__ import annotations

import gymnasium as gym
import pytest
import torch

import envs  # noqa: F401  (registers testbed/Scenario-v0)
from envs.scenario import Scenario
from envs.truth import EpisodeInfo

SHORT = Scenario(id="ccrs-short", family="ccrs", suite="sb3", duration_s=1.5, fps=10, physics_hz=60,
                 ego={"speed_kmh": 50.0},
                 actors=[{"id": "gvt", "type": "car", "lane": 0, "gap_m": 30.0, "speed_kmh": 0.0}],
                 expect={"baseline": "collision"})
"""A 1.5 s episode at 10 Hz (at most 16 decision steps): a few hundred PPO steps see dozens of episodes end."""


def test_info_carries_the_episode_under_its_own_key():
    env = gym.make("testbed/Scenario-v0", scenario=SHORT)
    _, info = env.reset(seed=3)
    assert "episode" not in info and isinstance(info["testbed_episode"], EpisodeInfo)
    assert info["testbed_episode"].seed == 3
    _, _, _, _, info = env.step(env.action_space.sample() * 0)
    assert "episode" not in info and info["testbed_episode"].scenario_id == "ccrs-short"


@pytest.mark.slow
def test_ppo_learns_on_scenario_env_under_monitor_and_record_episode_statistics(tmp_path):
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger
    from stable_baselines3.common.monitor import Monitor

    torch.set_num_threads(1)
    env = Monitor(gym.wrappers.RecordEpisodeStatistics(gym.make("testbed/Scenario-v0", scenario=SHORT)),
                  filename=str(tmp_path / "monitor"))
    model = PPO("MlpPolicy", env, n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu", verbose=0)
    model.set_logger(Logger(folder=None, output_formats=[]))  # no SB3-<time> folder in the temp dir
    model.learn(total_timesteps=256, log_interval=1)  # dump_logs after every rollout: it read EpisodeInfo before
    assert model.num_timesteps == 256
    episodes = list(model.ep_info_buffer)
    assert len(episodes) >= 256 // 16  # every episode ended within its 16 steps and was recorded
    assert all(set(ep) >= {"r", "l", "t"} for ep in episodes)
    assert all(1 <= ep["l"] <= 16 for ep in episodes)
    # the monitor's returns are the env's: minus the impact speed, never positive
    assert all(ep["r"] <= 0.0 for ep in episodes)
    assert (tmp_path / "monitor.monitor.csv").read_text().count("\n") >= len(episodes)
