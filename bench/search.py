"""Falsification search against uniform random sampling and a dense grid sweep (issue 18).

    .venv/bin/python bench/search.py [--policy ttc-aeb] [--anticipator ttc-oracle] [--budget 48] [--grid 10]
        [--only ccrb|ccrb-protocol|cut-in] [--no-grid]

    # the shipped model drives warning-aeb:
    .venv/bin/python bench/search.py --policy warning-aeb --anticipator model:model/checkpoints/default/model.safetensors \
        --budget 32 --no-grid

Per case (CCRb: speed, headway, lead deceleration, surface; cut-in: gap, speed, lane-change duration, signal):

* failures per 100 episodes: ``testbed search`` (TPE, seed 0) against uniform random sampling (optuna's
  RandomSampler, seed 0) over the same 4-parameter space and budget, and their ratio;
* boundary agreement: on a 2-parameter slice (``bench/spaces/*-2d.yaml``), a dense grid sweep of ``grid`` x ``grid``
  points is the reference; the search's (random's, and a ``--objective boundary`` search's) evaluated points
  classify the grid points by 5-nearest
  neighbours (the safety map's estimate); agreement = share of grid points classified as the sweep found them
  (pass / failure).

Episodes run through the runner as in ``testbed run`` (1 worker; the baseline cache under bench/out/search/).
Writes bench/out/search.json and prints a markdown table.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import time
from pathlib import Path

import numpy as np

os.environ.setdefault("SDL_VIDEODRIVER", "offscreen")

from testbed.runner import RunConfig  # noqa: E402
from testbed.search import (  # noqa: E402
    SearchConfig,
    evaluate_points,
    knn_classify,
    prepare_search,
    run_search,
)

CASES = {
    "ccrb": ("scenarios/ccr.yaml", "ccrb2026-50kmh-lat0m", "bench/spaces/ccrb.yaml", "bench/spaces/ccrb-2d.yaml"),
    "cut-in": ("scenarios/cut-in.yaml", "cut-in-signalled-30m", "bench/spaces/cut-in.yaml", "bench/spaces/cut-in-2d.yaml"),
    "ccrb-protocol": ("scenarios/ccr.yaml", "ccrb2026-50kmh-lat0m", "bench/spaces/ccrb-protocol.yaml",
                      "bench/spaces/ccrb-2d.yaml"),
}
OUT = Path("bench/out/search")


def _search(suite: str, sid: str, space: str, run: RunConfig, sampler: str, budget: int, out: Path,
            objective: str = "failure") -> list[dict]:
    config = SearchConfig(Path(suite), sid, Path(space), run, sampler=sampler, seed=0, batch=8, objective=objective)
    return run_search(config, budget, out).trials


def _unit(state, records) -> np.ndarray:
    cols = []
    for axis in state.space.axes:
        lo, hi = float(axis.values[0]), float(axis.values[1])
        cols.append([(float(r["params"][axis.path]) - lo) / (hi - lo) for r in records])
    return np.array(cols).T


def _rate(records: list[dict]) -> float:
    return 100.0 * sum(1 for r in records if r.get("failure")) / len(records)


def case(name: str, policy: str, anticipator: str, budget: int, grid: int) -> dict:
    suite, sid, space4, space2 = CASES[name]
    run = RunConfig(policy=policy, anticipator=anticipator, cache_dir=OUT / "baselines")
    tag = policy if anticipator == "ttc-oracle" else f"{policy}-{Path(anticipator).parent.name}"
    tag = tag.replace(":", "_").replace(",", "_").replace("/", "_")
    t0 = time.perf_counter()
    tpe = _search(suite, sid, space4, run, "tpe", budget, OUT / f"{name}-{tag}-tpe")
    rnd = _search(suite, sid, space4, run, "random", budget, OUT / f"{name}-{tag}-random")
    row = {"case": name, "policy": policy, "anticipator": anticipator, "budget": budget,
           "failures_per_100": {"tpe": _rate(tpe), "random": _rate(rnd)},
           "ratio": _rate(tpe) / _rate(rnd) if _rate(rnd) else None}
    if not grid:
        return {**row, "grid_points": 0, "wall_s": time.perf_counter() - t0}
    # the 2-parameter slice: grid sweep (reference), search and random with the same budget
    state = prepare_search(SearchConfig(Path(suite), sid, Path(space2), run))
    levels = [np.linspace(float(a.values[0]), float(a.values[1]), grid) for a in state.space.axes]
    points = [{a.path: round(float(v), 3) for a, v in zip(state.space.axes, combo)} for combo in itertools.product(*levels)]
    sweep = evaluate_points(state, points, run, OUT / f"{name}-{tag}-grid")
    truth = np.array([1 if r.get("failure") else 0 for r in sweep])
    agreement = {}
    slice_rates = {}
    for sampler, objective, label in (("tpe", "failure", "tpe"), ("random", "failure", "random"),
                                      ("tpe", "boundary", "boundary")):
        recs = [r for r in _search(suite, sid, space2, run, sampler, budget, OUT / f"{name}-{tag}-2d-{label}", objective)
                if r["status"] == "ok"]
        labels = np.array([1 if r.get("failure") else 0 for r in recs])
        est = knn_classify(_unit(state, recs), labels, _unit(state, sweep), 5, 2)
        agreement[label] = float((est == truth).mean())
        slice_rates[label] = _rate(recs)
    return {**row, "grid_points": len(points), "grid_failure_share": float(truth.mean()), "boundary_agreement": agreement,
            "slice_failures_per_100": slice_rates, "wall_s": time.perf_counter() - t0}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy", default="ttc-aeb")
    parser.add_argument("--budget", type=int, default=48)
    parser.add_argument("--grid", type=int, default=10)
    parser.add_argument("--anticipator", default="ttc-oracle")
    parser.add_argument("--only", choices=sorted(CASES))
    parser.add_argument("--no-grid", action="store_true", help="failure rates only (no grid sweep, no slice)")
    args = parser.parse_args()
    grid = 0 if args.no_grid else args.grid
    rows = [case(name, args.policy, args.anticipator, args.budget, grid) for name in CASES if args.only in (None, name)]
    OUT.mkdir(parents=True, exist_ok=True)
    path = Path("bench/out/search.json")
    old = json.loads(path.read_text()) if path.exists() else []
    def key(r: dict) -> tuple:
        return r["case"], r["policy"], r.get("anticipator", "ttc-oracle")

    keep = [r for r in old if key(r) not in {key(x) for x in rows}]
    path.write_text(json.dumps(keep + rows, indent=2) + "\n")
    print("| case | policy @ anticipator | budget | failures/100 search (TPE) | failures/100 random | ratio | grid | "
          "boundary agreement search / random / boundary search |")
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        ratio = "–" if r["ratio"] is None else f"{r['ratio']:.2f}x"
        grid_cells = ("– | –" if not r["grid_points"] else
                      f"{r['grid_points']} pts, {100 * r['grid_failure_share']:.0f}% fail | "
                      f"{100 * r['boundary_agreement']['tpe']:.0f}% / {100 * r['boundary_agreement']['random']:.0f}% / "
                      f"{100 * r['boundary_agreement']['boundary']:.0f}%")
        print(f"| {r['case']} | {r['policy']} @ {r['anticipator']} | {r['budget']} | {r['failures_per_100']['tpe']:.1f} | "
              f"{r['failures_per_100']['random']:.1f} | {ratio} | {grid_cells} |  ({r['wall_s']:.0f} s)")


if __name__ == "__main__":
    main()
