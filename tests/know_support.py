"""Hand-built ground truth for the knowledge tests (reports, alerts, archive): exact geometry, no simulator."""

from __future__ import annotations

import math

from envs.truth import Collision, Conditions, EpisodeInfo, StepTruth, VehicleState

LENGTH_M, WIDTH_M = 5.0, 2.0


def body(actor_id: str, x_m: float, y_m: float = 0.0, heading_rad: float = 0.0, speed_ms: float = 0.0, *,
         kind: str | None = None, lane_id: int = 1, accel_ms2: float = 0.0, length_m: float = LENGTH_M,
         width_m: float = WIDTH_M) -> VehicleState:
    return VehicleState(actor_id=actor_id, kind=kind or ("ego" if actor_id == "ego" else "car"), x_m=x_m, y_m=y_m,
                        heading_rad=heading_rad, speed_ms=speed_ms, accel_ms2=accel_ms2, length_m=length_m,
                        width_m=width_m, height_m=1.5, lane_id=lane_id, lane_index=("a", "b", lane_id))


def episode(scenario_id: str = "ccrs-v50-secret", seed: int = 7, *, weather: str = "clear", lighting: str = "day",
            surface: str = "dry", family: str = "ccrs", params: dict | None = None) -> EpisodeInfo:
    return EpisodeInfo(scenario_id=scenario_id, suite="hand", family=family, seed=seed, fps=10, physics_hz=10,
                       duration_s=10.0, conditions=Conditions(weather=weather, lighting=lighting, surface=surface),
                       friction_mu=0.9, params=params or {})


def rear_end(v_ms: float = 20.0, gap0_m: float = 30.0, lead_speed_ms: float = 0.0, dt_s: float = 0.1,
             lead_id: str = "lead-17") -> list[StepTruth]:
    """Ego at constant ``v_ms`` on a lead at constant ``lead_speed_ms``, ``gap0_m`` ahead (bumper to bumper);
    the trajectory ends at the first step whose gap is <= 0, which carries the Collision."""
    truths = []
    closing = v_ms - lead_speed_ms
    t_hit = gap0_m / closing
    for i in range(int(t_hit / dt_s) + 2):
        t = i * dt_s
        ego = body("ego", v_ms * t, speed_ms=v_ms)
        lead = body(lead_id, LENGTH_M + gap0_m + lead_speed_ms * t, speed_ms=lead_speed_ms)
        gap = gap0_m - closing * t
        collision = Collision(t_hit, lead_id, closing, v_ms) if gap <= 0 else None
        truths.append(StepTruth(step=i, time_s=t, ego=ego, actors=(lead,), lead_id=lead_id, gap_m=max(gap, 0.0),
                                ttc_s=max(gap, 0.0) / closing, collision=collision))
        if collision:
            break
    return truths


def follow_safely(v_ms: float = 20.0, gap_m: float = 40.0, steps: int = 30, dt_s: float = 0.1) -> list[StepTruth]:
    """Ego and lead at the same speed, constant gap: a safe rollout (TTC inf throughout)."""
    return [StepTruth(step=i, time_s=i * dt_s, ego=body("ego", v_ms * i * dt_s, speed_ms=v_ms),
                      actors=(body("lead-17", LENGTH_M + gap_m + v_ms * i * dt_s, speed_ms=v_ms),), lead_id="lead-17",
                      gap_m=gap_m, ttc_s=math.inf) for i in range(steps)]


def at_step(ego: VehicleState, *actors: VehicleState, gap_m: float = math.inf, ttc_s: float = math.inf,
            lead_id: str | None = None, step: int = 0) -> StepTruth:
    return StepTruth(step=step, time_s=step * 0.1, ego=ego, actors=tuple(actors), lead_id=lead_id, gap_m=gap_m,
                     ttc_s=ttc_s)
