"""A small suite for the scale-out tests (executors, shards, merge): six short episodes of four families, one
NHTSA FCW scenario whose three trials a shard split spreads over several shards."""

from __future__ import annotations

import json
import os
from pathlib import Path

SUITE = """\
suite: scale
defaults: {duration_s: 3.0, fps: 20, physics_hz: 60}
scenarios:
  - id: ccrs-{speed_kmh}
    family: ccrs
    ego: {speed_kmh: 40}
    actors: [{id: gvt, type: car, lane: 0, gap_m: 20.0, speed_kmh: 0}]
    matrix: {ego.speed_kmh: [30, 50]}
    expect: {baseline: collision, collision: false}
  - id: follow
    family: false-alarm
    duration_s: 2.0
    ego: {speed_kmh: 72}
    actors: [{id: lead, type: car, lane: 0, gap_m: 40.0, speed_kmh: 72}]
    expect: {baseline: safe, warning: false}
  - id: fcw
    family: nhtsa-fcw
    trials: 3
    duration_s: 4.0
    ego: {speed_kmh: 72}
    actors: [{id: gvt, type: car, lane: 0, gap_m: 60.0, speed_kmh: 0}]
    expect: {baseline: collision, nhtsa_fcw: {ttc_s: 2.1, required: 3}}
"""
EPISODES = 6


def write_scale_suite(folder: Path) -> Path:
    path = Path(folder) / "scale.yaml"
    path.write_text(SUITE)
    return path


def comparable(doc: dict) -> str:
    """A results document without what may differ between identical runs (``created``, the shard section)."""
    return json.dumps({k: doc[k] for k in ("episodes", "summary", "suites", "policy", "anticipator", "seed")},
                      sort_keys=True)


# jobs for the executors' tests (importable by Ray's workers: the fixture puts tests/ on their path)
def negate(x: int) -> int:
    return -x


def double(x: int) -> int:
    return 2 * x


def dies_on_two(x: int) -> int:
    if x == 2:
        os._exit(3)  # the worker's process dies, as on a lost node
    return -x


def raises_on_two(x: int) -> int:
    if x == 2:
        raise ValueError("two")
    return -x
