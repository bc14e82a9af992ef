"""The dashcam on real scenarios: recognisable content, no effect on the simulation, determinism across processes,
and the ``testbed render`` command."""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from envs.camera import Dashcam
from envs.scenario_env import ScenarioEnv
from envs.suite import load_suite
from testbed.cli import main

ROOT = Path(__file__).resolve().parents[2]
SUITE = ROOT / "scenarios" / "cut-in.yaml"
SCENARIO = "cut-in-20m-60kmh-lane0"
STEPS = 12

HASH_SCRIPT = f"""
import os, sys
os.environ["SDL_VIDEODRIVER"] = "offscreen"
sys.path.insert(0, {str(Path(__file__).parent)!r})
sys.path.insert(0, {str(Path(__file__).parent.parent)!r})
from test_camera_env import frame_digest
print(frame_digest())
"""


def _episode(render: bool, steps: int = STEPS, size=(96, 64)):  # noqa: ANN001, ANN202
    scenario = load_suite(SUITE).get(SCENARIO)
    env = ScenarioEnv(scenario)
    _, info = env.reset(seed=3)
    cam = Dashcam(env.unwrapped.road, info["testbed_episode"], *size) if render else None
    truths, frames = [info["truth"]], []
    for _ in range(steps):
        if cam is not None:
            frames.append(cam.render(truths[-1]))
        _, _, terminated, truncated, info = env.step(np.array([0.0], np.float32))
        truths.append(info["truth"])
        if terminated or truncated:
            break
    return truths, frames


def frame_digest() -> str:
    """SHA-256 of the dashcam frames of the test episode (also run in a child process)."""
    digest = hashlib.sha256()
    for frame in _episode(render=True)[1]:
        digest.update(frame.tobytes())
    return digest.hexdigest()


def test_rendering_never_changes_the_simulation():
    with_camera, frames = _episode(render=True)
    without, _ = _episode(render=False)
    assert len(frames) == STEPS
    assert with_camera == without


def test_frames_show_the_cutting_car_left_of_centre_growing():
    truths, frames = _episode(render=True, steps=STEPS, size=(160, 120))
    cutter = truths[0].actor("cutter")
    assert cutter.y_m < truths[0].ego.y_m  # it starts in the lane to the left
    reds = [(f[..., 0].astype(int) > f[..., 2].astype(int) + 60) & (np.arange(160) < 80)[None, :] for f in frames]
    assert reds[0].sum() > 0
    assert reds[-1].sum() > reds[0].sum()  # closing in: it grows


@pytest.mark.slow
def test_frames_are_identical_across_two_processes():
    here = frame_digest()
    env = dict(os.environ, SDL_VIDEODRIVER="offscreen")
    digests = []
    for hash_seed in ("1", "2"):
        out = subprocess.run([sys.executable, "-c", HASH_SCRIPT], capture_output=True, text=True, cwd=ROOT,
                             env=dict(env, PYTHONHASHSEED=hash_seed), check=True)
        digests.append(out.stdout.strip().splitlines()[-1])
    assert digests == [here, here]


def test_render_command_writes_every_step(tmp_path):
    out = tmp_path / "frames"
    code = main(["render", str(SUITE), "--scenario", SCENARIO, "--view", "both", "--size", "64x48", "--out", str(out)])
    assert code == 0
    pngs = sorted(out.glob("frame_*.png"))
    truths, _ = _episode(render=False, steps=10_000)
    assert len(pngs) == len(truths)  # the reset frame plus one per step, up to the collision
    import imageio

    assert imageio.imread(pngs[0]).shape == (48, 128, 3)  # dashcam | top-down


def test_render_command_suggests_close_scenario_ids(capsys, tmp_path):
    code = main(["render", str(SUITE), "--scenario", "cut-in-20m-60kmh-lane1", "--out", str(tmp_path / "x.mp4")])
    assert code == 2
    err = capsys.readouterr().err
    assert "close matches" in err and "cut-in-20m-60kmh-lane0" in err
    assert main(["render", str(SUITE), "--scenario", SCENARIO, "--size", "big", "--out", str(tmp_path / "x.mp4")]) == 2
