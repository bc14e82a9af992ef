"""Cost of one ScenarioEnv decision step (no rendering) against highway-v0's own ``env.step`` with the same
vehicle count and the same simulation / policy rates, measured in this process.

    .venv/bin/python bench/env_step.py [--steps 200] [--repeats 5]

Prints ms per step (median over repeats) and the ratio ScenarioEnv / highway-v0 (target: <= 0.5).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
import warnings

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")

import gymnasium  # noqa: E402
import highway_env  # noqa: E402,F401  (registers highway-v0)
import numpy as np  # noqa: E402

from envs.scenario import Scenario  # noqa: E402
from envs.scenario_env import ScenarioEnv  # noqa: E402

FPS, PHYSICS_HZ = 20, 60


def scenario(vehicles: int) -> Scenario:
    """Ego at 100 km/h in the middle lane of 3, ``vehicles - 1`` IDM vehicles around it."""
    return Scenario.model_validate({
        "id": f"bench-{vehicles}", "fps": FPS, "physics_hz": PHYSICS_HZ, "duration_s": 600.0,
        "ego": {"lane": 1, "speed_kmh": 100},
        "traffic": {"count": vehicles - 1, "lanes": [0, 1, 2], "speed_kmh": [90, 110], "x_range_m": [-150, 350],
                    "min_spacing_m": 15.0},
        "expect": {"baseline": "safe"}})


def time_steps(step, reset, steps: int, repeats: int) -> float:
    """Median over repeats of the mean wall time of one step [ms]."""
    per_step = []
    for r in range(repeats):
        reset(r)
        t0 = time.perf_counter()
        for _ in range(steps):
            if step():
                reset(r)
        per_step.append((time.perf_counter() - t0) / steps * 1e3)
    return statistics.median(per_step)


def bench_scenario_env(vehicles: int, steps: int, repeats: int) -> float:
    env = ScenarioEnv(scenario(vehicles))
    action = np.zeros(1, np.float32)

    def step() -> bool:
        _, _, terminated, truncated, _ = env.step(action)
        return terminated or truncated

    return time_steps(step, lambda r: env.reset(seed=r), steps, repeats)


def bench_highway(vehicles: int, steps: int, repeats: int) -> float:
    env = gymnasium.make("highway-v0", config={
        "lanes_count": 3, "vehicles_count": vehicles - 1, "simulation_frequency": PHYSICS_HZ,
        "policy_frequency": FPS, "duration": 600})
    idle = 1  # DiscreteMetaAction IDLE

    def step() -> bool:
        _, _, terminated, truncated, _ = env.step(idle)
        return terminated or truncated

    return time_steps(step, lambda r: env.reset(seed=r), steps, repeats)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--vehicles", type=int, nargs="+", default=[2, 5, 10])
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    print(f"decision step at {FPS} Hz with {PHYSICS_HZ // FPS} physics ticks, {args.steps} steps x {args.repeats}")
    print(f"{'vehicles':>8} {'ScenarioEnv ms':>15} {'highway-v0 ms':>14} {'ratio':>6}")
    for n in args.vehicles:
        ours, theirs = bench_scenario_env(n, args.steps, args.repeats), bench_highway(n, args.steps, args.repeats)
        print(f"{n:>8} {ours:>15.3f} {theirs:>14.3f} {ours / theirs:>6.2f}")


if __name__ == "__main__":
    main()
