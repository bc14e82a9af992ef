"""A tiny suite for the learned-braking tests: a stationary-target crash (index 0 of a decision env's pool) and a
safe look-alike following at the same speed (index 1)."""

from __future__ import annotations

from pathlib import Path


def write_tiny_suite(folder: Path, *, gap_m: float = 25.0, duration_s: float = 3.0) -> Path:
    """``folder/tiny.yaml``: the ego at 50 km/h towards a stopped car ``gap_m`` ahead (a crash within
    ``duration_s`` for the defaults), and at 72 km/h 40 m behind a car at its own speed (safe, no warning)."""
    path = folder / "tiny.yaml"
    path.write_text(f"""\
suite: tiny
defaults: {{duration_s: {duration_s}, fps: 20, physics_hz: 60}}
scenarios:
  - id: ccrs-50
    family: ccrs
    ego: {{speed_kmh: 50}}
    actors: [{{id: gvt, type: car, lane: 0, gap_m: {gap_m}, speed_kmh: 0}}]
    expect: {{baseline: collision}}
  - id: follow
    family: false-alarm
    ego: {{speed_kmh: 72}}
    actors: [{{id: lead, type: car, lane: 0, gap_m: 40.0, speed_kmh: 72}}]
    expect: {{baseline: safe, warning: false}}
""")
    return path
