"""An SB3 model as the ego's nominal driver: trained and saved here (tiny), loaded with SB3's own loader."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium import spaces

from envs.brake import BrakeConfig
from envs.errors import InputError
from envs.scenario import Scenario
from envs.scenario_env import OBS_HIGH, OBS_LOW, ScenarioEnv
from policies.sb3_driver import make_sb3_driver
from testbed.runner import EpisodeJob, RunConfig, run_episode, simulate


class _SpeedHold(gym.Env):
    """Observations in the scenario env's space; reward for a small acceleration (trains in a few dozen steps)."""

    observation_space = spaces.Box(OBS_LOW, OBS_HIGH, dtype=np.float32)
    action_space = spaces.Box(-2.0, 2.0, shape=(1,), dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), -float(action[0]) ** 2, False, False, {}


@pytest.fixture(scope="module")
def model_zip(tmp_path_factory):
    from stable_baselines3 import PPO
    from stable_baselines3.common.logger import Logger

    torch.set_num_threads(1)
    path = tmp_path_factory.mktemp("sb3") / "driver.zip"
    model = PPO("MlpPolicy", _SpeedHold(), n_steps=32, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.set_logger(Logger(folder=None, output_formats=[]))  # no SB3-<time> folder in the temp dir
    model.learn(total_timesteps=32)
    model.save(path)
    return path


def test_sb3_driver_drives_the_ego_and_interventions_override_it(model_zip):
    scenario = Scenario(id="follow", family="ccrm", suite="loop", duration_s=3.0, fps=20, physics_hz=60,
                        ego={"speed_kmh": 60.0},
                        actors=[{"id": "lead", "type": "car", "lane": 0, "gap_m": 200.0, "speed_kmh": 60.0}],
                        expect={"baseline": "safe"})
    driver = make_sb3_driver(f"sb3:{model_zip},algo=ppo")
    truths = simulate(scenario, 0, BrakeConfig(), driver).log.truths
    env = ScenarioEnv(scenario)
    obs, _ = env.reset(seed=0)
    expected = float(np.clip(driver.model.predict(obs, deterministic=True)[0][0], -2.0, 2.0))
    assert truths[1].ego.accel_ms2 == pytest.approx(expected, abs=1e-4)  # the model's first action, held one step
    r = run_episode(EpisodeJob(scenario, 0, 0), RunConfig(policy="warning-aeb", driver=f"sb3:{model_zip}",
                                                         anticipator="noisy-oracle:false_alarm_rate=1"))
    assert r["status"] == "ok" and r["max_decel_ms2"] == pytest.approx(8.0, abs=0.05)  # the AEB overrides the model


def test_sb3_driver_spec_errors(model_zip, tmp_path):
    with pytest.raises(InputError, match="model file not found"):
        make_sb3_driver(f"sb3:{tmp_path / 'missing.zip'}")
    with pytest.raises(InputError, match="unknown algorithm 'ppo2'"):
        make_sb3_driver(f"sb3:{model_zip},algo=ppo2")
    with pytest.raises(InputError, match="unknown key"):
        make_sb3_driver(f"sb3:{model_zip},speed=3")


SB3_SUITE = """\
suite: sb3suite
scenarios:
  - id: follow
    family: ccrm
    duration_s: 2.0
    ego: {speed_kmh: 60, driver: "DRIVER"}
    actors: [{id: lead, type: car, lane: 0, gap_m: 200.0, speed_kmh: 60}]
    expect: {baseline: safe}
"""


def _suite(folder, driver: str):
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "suite.yaml"
    path.write_text(SB3_SUITE.replace("DRIVER", driver))
    return path


def test_sb3_driver_from_the_suite_file_resolves_against_its_folder(model_zip, tmp_path, monkeypatch):
    from envs.suite import load_suites
    from testbed.results import read_episode_csv
    from testbed.runner import plan_episodes, run_suites

    (tmp_path / "suites" / "models").mkdir(parents=True)
    (tmp_path / "suites" / "models" / "driver.zip").write_bytes(model_zip.read_bytes())
    suite = _suite(tmp_path / "suites", "sb3:models/driver.zip,algo=PPO")
    (tmp_path / "elsewhere").mkdir()
    monkeypatch.chdir(tmp_path / "elsewhere")  # the model path is relative to the suite file, not the cwd
    loaded = load_suites([suite])
    [job] = plan_episodes(loaded)
    assert job.driver == f"sb3:{tmp_path / 'suites' / 'models' / 'driver.zip'},algo=PPO"
    out = tmp_path / "out"
    doc = run_suites(loaded, RunConfig(policy="none", cache_dir=tmp_path / "cache"), out)
    assert doc["episodes"][0]["status"] == "ok", doc["episodes"][0].get("error")
    driver = make_sb3_driver(f"sb3:{model_zip}")
    obs, _ = ScenarioEnv(loaded[0].scenarios[0], driver=driver).reset(seed=0)
    expected = float(np.clip(driver.model.predict(obs, deterministic=True)[0][0], -2.0, 2.0))
    rows = [r for r in read_episode_csv(out / "episodes" / "sb3suite_follow.csv.gz") if r["run"] == "baseline"]
    assert float(rows[1]["ego_accel_ms2"]) == pytest.approx(expected, abs=1e-4)  # the model drove, in both runs
    again = run_suites(loaded, RunConfig(policy="none", cache_dir=tmp_path / "cache"), tmp_path / "out2")
    assert again["episodes"][0]["min_gap_m"] == doc["episodes"][0]["min_gap_m"]  # cached baseline, same episode


def test_sb3_driver_in_a_suite_file_errors(model_zip, tmp_path):
    from envs.suite import load_suites
    from testbed.runner import plan_episodes, validate

    suite = _suite(tmp_path, "sb3:missing.zip")
    loaded = load_suites([suite])
    with pytest.raises(InputError) as err:
        validate(plan_episodes(loaded), RunConfig())
    assert str(err.value) == f"{suite}: follow.ego.driver: model file not found ({tmp_path / 'missing.zip'})"
    (tmp_path / "driver.zip").write_bytes(model_zip.read_bytes())
    with pytest.raises(InputError, match=r"follow\.ego\.driver: unknown algorithm 'ppo2'"):
        validate(plan_episodes(load_suites([_suite(tmp_path, "sb3:driver.zip,algo=ppo2")])), RunConfig())
    for bad in ("sb3:", "sb3:,algo=PPO", "ppo", "sb3:driver.zip,algo"):
        with pytest.raises(InputError, match=r"scenarios\[0\]\.ego\.driver: must be cruise, idm or sb3:<model\.zip>"):
            load_suites([_suite(tmp_path, bad)])
