"""Suite files the closed-loop tests share: one crash scenario and one safe look-alike."""

from __future__ import annotations

CRASH_AND_LOOKALIKE = """\
suite: {suite}
defaults: {{duration_s: 6.0, fps: 20, physics_hz: 60}}
scenarios:
  - id: {crash_id}
    family: ccrs
    ego: {{speed_kmh: {speed_kmh}}}
    actors: [{{id: gvt, type: car, lane: 0, gap_m: 40.0, speed_kmh: 0}}]
    expect: {{baseline: collision, collision: false{crash_expect}}}
  - id: follow
    family: false-alarm
    duration_s: 3.0
    ego: {{speed_kmh: 72}}
    actors: [{{id: lead, type: car, lane: 0, gap_m: 40.0, speed_kmh: 72}}]
    expect: {{baseline: safe, warning: false}}
"""
"""A CCRs crash at ``speed_kmh`` against a parked car 40 m ahead (``expect`` plus ``crash_expect``) and a
72 km/h car-following look-alike that must not warn."""


def crash_and_lookalike(suite: str, crash_id: str, speed_kmh: int, crash_expect: str = "") -> str:
    """The :data:`CRASH_AND_LOOKALIKE` suite text; ``crash_expect`` e.g. ``", warning_lead_s: {min: 1.0}"``."""
    return CRASH_AND_LOOKALIKE.format(suite=suite, crash_id=crash_id, speed_kmh=speed_kmh, crash_expect=crash_expect)
