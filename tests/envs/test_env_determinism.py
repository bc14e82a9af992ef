"""Determinism: same scenario and seed give byte-identical trajectories, in one process, across processes and
after another highway-env environment mutated IDMVehicle's class constants; gymnasium registration and API."""

from __future__ import annotations

import hashlib
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import envs
from envs.brake import BrakeConfig
from envs.loop import rollout
from envs.suite import load_suite

ROOT = Path(__file__).resolve().parents[2]
# seeded IDM background traffic, a scripted lane change with intervention braking, an intersection turn
CASES = [("false-alarm.yaml", "fa-adjacent-traffic"), ("cut-in.yaml", "cut-in-signalled-30m"),
         ("crossing.yaml", "left-turn-across-oncoming")]


def trajectory_hash(file: str, scenario_id: str, seed: int) -> str:
    sc = load_suite(ROOT / "scenarios" / file).get(scenario_id).model_copy(update={"duration_s": 3.0})
    truths = rollout(sc, seed=seed, demand=lambda t: 4.0 if t.ttc_s < 1.5 else 0.0, brake=BrakeConfig())
    h = hashlib.sha256()
    for t in truths:
        for s in (t.ego, *t.actors):
            h.update(np.array([s.x_m, s.y_m, s.heading_rad, s.speed_ms, s.accel_ms2], np.float64).tobytes())
        h.update(repr((t.lead_id, t.gap_m, t.ttc_s, t.brake_decel_ms2, t.collision)).encode())
    return h.hexdigest()


def test_same_seed_same_bytes_in_process_and_after_intersection_env():
    first = [trajectory_hash(f, i, 1) for f, i in CASES]
    assert first == [trajectory_hash(f, i, 1) for f, i in CASES]
    env = gymnasium.make("intersection-v0")  # sets IDMVehicle.DISTANCE_WANTED = 7, COMFORT_ACC_MAX = 6, ...
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env.reset(seed=0)
    env.close()
    assert first == [trajectory_hash(f, i, 1) for f, i in CASES]
    assert trajectory_hash(*CASES[0], 2) != first[0]  # the seed drives the background traffic


@pytest.mark.slow
def test_same_bytes_across_processes():
    code = ("import sys; sys.path[:0] = ['tests/envs', 'tests']; from test_env_determinism import CASES, trajectory_hash; "
            "print(' '.join(trajectory_hash(f, i, 1) for f, i in CASES))")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True,
                         env={"SDL_VIDEODRIVER": "offscreen", "PYTHONHASHSEED": "123", "PATH": ""}).stdout.split()
    assert out == [trajectory_hash(f, i, 1) for f, i in CASES]


def test_gymnasium_make_and_check_env():
    sc = load_suite(ROOT / "scenarios" / "ccr.yaml").get("ccrb-50kmh-12m-6ms2")
    env = gymnasium.make(envs.SCENARIO_ENV_ID, scenario=sc)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and info["truth"].lead_id == "target"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gymnasium recommends a symmetric action box; ours is a demand >= 0
        check_env(env.unwrapped, skip_render_check=True)
    with pytest.raises(TypeError):
        gymnasium.make(envs.SCENARIO_ENV_ID, scenario={"id": "not validated"})


@pytest.mark.parametrize("first", ["envs", "gymnasium"])
def test_registration_whichever_is_imported_first(first):
    """``import envs`` registers the env without importing gymnasium itself; gymnasium imported before or after it
    knows ``testbed/Scenario-v0`` (the import hook of envs/__init__.py)."""
    code = ("import sys\n"
            f"import {first}\n"
            "assert ('gymnasium' in sys.modules) == (sys.argv[1] == 'gymnasium'), 'envs imported gymnasium'\n"
            "import envs, gymnasium\n"
            "print(gymnasium.spec(envs.SCENARIO_ENV_ID).entry_point)\n")
    out = subprocess.run([sys.executable, "-c", code, first], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "envs.scenario_env:ScenarioEnv"
