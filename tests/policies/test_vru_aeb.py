"""``ttc-aeb`` against road users approaching from the side: the box-overlap TTC sees a pedestrian or cyclist
walking into the ego's path before it is in it, so the reference AEB brakes while the target is still beside
the path, and avoids or mitigates the Euro NCAP crossing classes."""

from __future__ import annotations

import pytest

from envs.loop import episode_steps
from envs.scenario import Scenario
from policies import make_policy

EGO_HALF_WIDTH_M = 0.9


def crossing(kind: str, speed_kmh: float, ego_kmh: float, side: str = "near") -> Scenario:
    actor = {"id": "vru", "type": kind, "speed_kmh": speed_kmh,
             "path": {"side": side, "impact_pct": 50, "start_m": 6.0, "accel_ms2": 1.5}}
    return Scenario.model_validate({
        "id": "x", "fps": 20, "physics_hz": 60, "duration_s": 7.0,
        "road": {"kind": "highway", "lanes": 2, "lane_width_m": 3.5}, "ego": {"lane": 1, "speed_kmh": ego_kmh},
        "actors": [actor], "expect": {"baseline": "collision"}})


@pytest.mark.parametrize("kind, speed_kmh, ego_kmh, side", [
    ("pedestrian", 5, 30, "near"), ("pedestrian", 8, 40, "far"), ("cyclist", 15, 40, "near"),
    ("cyclist", 20, 50, "far")])
def test_ttc_aeb_brakes_for_a_target_approaching_laterally(kind, speed_kmh, ego_kmh, side):
    policy = make_policy("ttc-aeb")
    steps = list(episode_steps(crossing(kind, speed_kmh, ego_kmh, side), 0, brake=policy.brake_config(),
                               policy=policy))
    baseline = list(episode_steps(crossing(kind, speed_kmh, ego_kmh, side), 0))
    hit_base = baseline[-1].truth.collision
    assert hit_base is not None
    onset = next(s for s in steps if s.brake_demand_ms2 > 0)
    target, ego = onset.truth.actor("vru"), onset.truth.ego
    # braking starts with the target still wholly beside the ego's path (its near edge outside the ego's width)
    assert abs(target.y_m - ego.y_m) - target.length_m / 2 > EGO_HALF_WIDTH_M
    assert onset.truth.lead_id == "vru" and onset.truth.ttc_s <= 1.5
    hit = steps[-1].truth.collision
    assert hit is None or hit.impact_speed_ms < hit_base.impact_speed_ms - 3.0
