"""Dashcam benchmark: median render time per frame at 224×224 and 640×360, against highway-env's own top-down
``render()`` at the same size in the same run.

Scenes: testbed scenarios through ``ScenarioEnv`` (``scenarios/cut-in.yaml``, one actor; the VRU catalogue's CPNCO, a
child behind a parked car, and CBNA, a crossing cyclist) and highway-v0 with 5 and 20 vehicles (its road and
vehicles converted to a ground truth). Run: ``.venv/bin/python bench/camera.py [--repeat N]``.
Each scene is drawn on a clear day and at night in rain on a wet road (street lights, headlight cone, haze, rain
streaks, wet reflections), all timed interleaved in one run. Prints a rich table: the contract column checks the
issue's limits (2 ms at 224×224, 4 ms at 640×360); the ratio column is dashcam / highway-env ``render()`` (< 1: the
dashcam is faster).
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import os
import statistics
import time

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")

import gymnasium as gym  # noqa: E402
import highway_env  # noqa: E402,F401  (registers highway-v0)
from rich.console import Console  # noqa: E402
from rich.table import Table  # noqa: E402

from envs.camera import Dashcam, TopDown  # noqa: E402
from envs.loop import episode_steps  # noqa: E402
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


SCENARIO_SCENES = (("cut-in scenario, 1 actor", "scenarios/cut-in.yaml", "cut-in-20m-60kmh-lane0"),
                   ("CPNCO: child + parked car", "scenarios/vru.yaml", "cpnco-50pct-40kmh"),
                   ("CBNA: cyclist crossing", "scenarios/vru.yaml", "cbna-50pct-40kmh"))
"""Testbed scenarios timed: (row label, suite file, scenario id); the VRU ones draw pedestrians and cyclists."""


def scenario_frames(size: tuple[int, int], steps: int = 40, suite: str = "scenarios/cut-in.yaml",  # noqa: ANN201
                    scenario_id: str = "cut-in-20m-60kmh-lane0"):
    """The first ``steps`` decision steps of a scenario's baseline (the one episode loop): (road, episode, truths)."""
    scenario = load_suite(suite).get(scenario_id)
    run = list(itertools.islice(episode_steps(scenario, 0), steps + 1))
    return run[0].frames.env.unwrapped.road, run[0].episode, [step.truth for step in run]


CONDITIONS = {"clear day": Conditions(), "night+rain+wet": Conditions("rain", "night_lit", "wet")}
LIMIT_MS = {(224, 224): 2.0, (640, 360): 4.0}
"""The issue's speed contract: median dashcam ms per frame at each size."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=100, help="timed renders per measurement")
    args = parser.parse_args()
    table = Table(title="dashcam vs highway-env top-down render(), median ms per frame (same run, interleaved)")
    columns = ("scene", "size", "conditions", "dashcam", "contract", "top-down (ours)", "highway-env render()",
               "ratio")
    for column in columns:
        table.add_column(column, justify="right")

    def add_rows(scene: str, label: str, limit: float, t: dict) -> None:
        for name in CONDITIONS:
            ours = t[name]
            table.add_row(scene, label, name, f"{ours:.2f}", f"{'ok' if ours <= limit else 'OVER'} (<= {limit:g})",
                          f"{t['top']:.2f}" if "top" in t else "", f"{t['theirs']:.2f}", f"{ours / t['theirs']:.2f}")

    for size in SIZES:
        label, limit = f"{size[0]}x{size[1]}", LIMIT_MS[size]
        for vehicles in (5, 20):
            env, road, truth = highway_scene(vehicles, size)
            fns = {}
            for name, conditions in CONDITIONS.items():
                cam = Dashcam(road, EpisodeInfo("bench", "bench", "bench", 0, 15, 15, 10.0, conditions, 0.9), *size)
                fns[name] = lambda cam=cam, truth=truth: cam.render(truth)
            view = TopDown(road, *size)
            fns |= {"top": lambda view=view, truth=truth: view.render(truth), "theirs": env.render}
            add_rows(f"highway-v0, {len(truth.actors)} NPC", label, limit, _medians_ms(fns, args.repeat))
            env.close()
        for scene, suite, scenario_id in SCENARIO_SCENES:
            road, ep, truths = scenario_frames(size, suite=suite, scenario_id=scenario_id)
            fns = {}
            for name, conditions in CONDITIONS.items():
                cam = Dashcam(road, dataclasses.replace(ep, conditions=conditions), *size)
                frames = itertools.cycle(truths)
                fns[name] = lambda cam=cam, frames=frames: cam.render(next(frames))
            env, _, _ = highway_scene(5, size)
            fns["theirs"] = env.render
            add_rows(scene, label, limit, _medians_ms(fns, args.repeat))
            env.close()
    Console(width=150).print(table)


if __name__ == "__main__":
    main()
