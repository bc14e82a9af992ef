"""Closed-loop throughput on the CCR suite with ``ttc-oracle``: 1 worker against 2, measured in this process.

    .venv/bin/python bench/closed_loop.py [--suite scenarios/ccr.yaml] [--policy warning-aeb] [--limit N]

Each episode is simulated twice (baseline + intervention; the baseline cache is off). Prints, per worker count,
episodes per minute and simulated seconds per wall second (both runs counted), and the 2-worker / 1-worker ratio.
The report is not built (bench/report.py measures it).
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path
from types import SimpleNamespace

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")

from envs.suite import load_suites  # noqa: E402
from testbed.runner import RunConfig, run_suites  # noqa: E402


def measure(suites, config: RunConfig, workers: int) -> tuple[float, float, int]:
    """(episodes per minute, simulated seconds per wall second, episodes) of one full run."""
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        doc = run_suites(suites, config, Path(tmp), workers=workers)
        wall = time.perf_counter() - start
    episodes = doc["episodes"]
    errors = [e for e in episodes if e["status"] != "ok"]
    if errors:
        raise SystemExit(f"{len(errors)} episodes errored, first: {errors[0]['error']}")
    sim_s = sum(e["duration_s"] + e["baseline"]["duration_s"] for e in episodes)
    return len(episodes) / wall * 60.0, sim_s / wall, len(episodes)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--suite", default="scenarios/ccr.yaml")
    parser.add_argument("--policy", default="warning-aeb")
    parser.add_argument("--limit", type=int, default=0, help="only the first N scenarios (0 = all)")
    args = parser.parse_args()
    suites = load_suites([args.suite])
    if args.limit:
        suites = [SimpleNamespace(suite=s.suite, path=s.path, scenarios=s.scenarios[: args.limit]) for s in suites]
    config = RunConfig(policy=args.policy, anticipator="ttc-oracle", cache_dir=None)
    print(f"suite {args.suite}, policy {args.policy}, anticipator ttc-oracle, {os.cpu_count()} CPUs")
    rates = {}
    for workers in (1, 2):
        per_min, sim_rate, n = measure(suites, config, workers)
        rates[workers] = per_min
        print(f"workers={workers}: {n} episodes, {per_min:.1f} episodes/min, {sim_rate:.1f} simulated s per wall s")
    print(f"ratio 2 workers / 1 worker: {rates[2] / rates[1]:.2f}x")


if __name__ == "__main__":
    main()
