"""Dashcam benchmark: median render time per frame at 224×224 and 640×360, against highway-env's own top-down
``render()`` at the same size in the same run.

Scenes: a testbed scenario (``scenarios/cut-in.yaml``, one actor, through ``ScenarioEnv``) and highway-v0 with 5 and
20 vehicles (its road and vehicles converted to a ground truth). Run: ``.venv/bin/python bench/camera.py [--repeat N]``.
Prints a rich table; the ratio column is dashcam / top-down (< 1: the dashcam is faster).
"""

from __future__ import annotations

import argparse
import itertools
import os
import statistics
import time

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")

import gymnasium as gym  # noqa: E402
import highway_env  # noqa: E402,F401  (registers highway-v0)
import numpy as np  # noqa: E402
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from envs.camera import Dashcam, TopDown  # noqa: E402
from envs.scenario_env import ScenarioEnv  # noqa: E402
from envs.suite import load_suite  # noqa: E402
from envs.truth import Conditions, EpisodeInfo, StepTruth, VehicleState  # noqa: E402

SIZES = ((224, 224), (640, 360))


def _medians_ms(fns: dict, repeat: int) -> dict:
    """Median wall time [ms] of each callable, timed interleaved (round-robin) so that the load of a shared machine
    hits all of them alike."""
    for fn in fns.values():
        fn()  # warm-up (caches, first pygame surface)
    times: dict = {name: [] for name in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            start = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - start)
    return {name: 1e3 * statistics.median(values) for name, values in times.items()}


def _state(vehicle, actor_id: str) -> VehicleState:  # noqa: ANN001
    x, y = (float(v) for v in vehicle.position)
    return VehicleState(actor_id, "car", x, y, float(vehicle.heading), float(vehicle.speed), 0.0,
                        float(vehicle.LENGTH), float(vehicle.WIDTH), 1.5, int(vehicle.lane_index[2]),
                        tuple(vehicle.lane_index), False, "off", (60, 90, 200))


def highway_scene(vehicles: int, size: tuple[int, int]):  # noqa: ANN201
    """highway-v0 after a few steps: (env rendering top-down at ``size``, road, truth from its vehicles)."""
    env = gym.make("highway-v0", render_mode="rgb_array",
                   config={"vehicles_count": vehicles, "screen_width": size[0], "screen_height": size[1],
                           "policy_frequency": 15, "simulation_frequency": 15})
    env.reset(seed=0)
    for _ in range(5):
        env.step(1)
    road = env.unwrapped.road
    ego = env.unwrapped.vehicle
    actors = tuple(_state(v, f"v{k}") for k, v in enumerate(road.vehicles) if v is not ego)
    truth = StepTruth(0, 0.0, _state(ego, "ego"), actors, None, float("inf"), float("inf"))
    return env, road, truth


def scenario_frames(size: tuple[int, int], steps: int = 40):  # noqa: ANN201
    scenario = load_suite("scenarios/cut-in.yaml").get("cut-in-20m-60kmh-lane0")
    env = ScenarioEnv(scenario)
    _, info = env.reset(seed=0)
    truths = [info["truth"]]
    for _ in range(steps):
        _, _, terminated, truncated, info = env.step(np.array([0.0], np.float32))
        truths.append(info["truth"])
        if terminated or truncated:
            break
    return env.unwrapped.road, info["episode"], truths


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=100, help="timed renders per measurement")
    args = parser.parse_args()
    episode = EpisodeInfo("bench", "bench", "bench", 0, 15, 15, 10.0, Conditions(), 0.9)
    table = Table(title="dashcam vs highway-env top-down render(), median ms per frame")
    columns = ("scene", "size", "dashcam", "dashcam night+rain", "top-down (ours)", "highway-env render()", "ratio")
    for column in columns:
        table.add_column(column, justify="right")
    night = EpisodeInfo("bench", "bench", "bench", 0, 15, 15, 10.0, Conditions("rain", "night_lit", "wet"), 0.9)
    for size in SIZES:
        label = f"{size[0]}x{size[1]}"
        for vehicles in (5, 20):
            env, road, truth = highway_scene(vehicles, size)
            cam, dark, view = Dashcam(road, episode, *size), Dashcam(road, night, *size), TopDown(road, *size)
            t = _medians_ms({"ours": lambda: cam.render(truth), "night": lambda: dark.render(truth),
                             "top": lambda: view.render(truth), "theirs": env.render}, args.repeat)
            table.add_row(f"highway-v0, {len(truth.actors)} NPC", label, f"{t['ours']:.2f}", f"{t['night']:.2f}",
                          f"{t['top']:.2f}", f"{t['theirs']:.2f}", f"{t['ours'] / t['theirs']:.2f}")
            env.close()
        road, ep, truths = scenario_frames(size)
        cam = Dashcam(road, ep, *size)
        frames = itertools.cycle(truths)
        env, _, _ = highway_scene(5, size)
        t = _medians_ms({"ours": lambda: cam.render(next(frames)), "theirs": env.render}, args.repeat)
        env.close()
        table.add_row("cut-in scenario, 1 actor", label, f"{t['ours']:.2f}", "", "", f"{t['theirs']:.2f}",
                      f"{t['ours'] / t['theirs']:.2f}")
    Console(width=130).print(table)


if __name__ == "__main__":
    main()
