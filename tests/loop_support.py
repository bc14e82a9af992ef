"""Hand-made ground truth for the loop tests: an ego closing on a lead on a straight lane, exact kinematics.

Not a simulator: a closed-form constant-deceleration approach, so scoring and policies can be checked against
answers computed by hand, independently of highway-env.
"""

from __future__ import annotations

import math

from envs.truth import Collision, Conditions, EpisodeInfo, StepTruth, VehicleState


def vehicle(actor_id: str, x_m: float, speed_ms: float, accel_ms2: float = 0.0) -> VehicleState:
    return VehicleState(actor_id=actor_id, kind="car" if actor_id == "ego" else "obstacle", x_m=x_m, y_m=0.0,
                        heading_rad=0.0, speed_ms=speed_ms, accel_ms2=accel_ms2, length_m=4.5, width_m=1.8,
                        height_m=1.5, lane_id=0, lane_index=("a", "b", 0))


def episode(seed: int = 0, fps: int = 20, scenario_id: str = "hand") -> EpisodeInfo:
    return EpisodeInfo(scenario_id=scenario_id, suite="hand", family="ccrs", seed=seed, fps=fps, physics_hz=fps,
                       duration_s=10.0, conditions=Conditions(), friction_mu=0.9)


def approach(v0_ms: float = 20.0, gap0_m: float = 40.0, fps: int = 20, duration_s: float = 5.0,
             lead_speed_ms: float = 0.0, brake_from_s: float | None = None, decel_ms2: float = 0.0,
             lead_present: bool = True) -> list[StepTruth]:
    """Ego at ``v0_ms`` closing on a lead ``gap0_m`` ahead (bumper gap); optional constant braking from ``brake_from_s``.

    Ends at first contact (its step carries the Collision), when the ego has stopped, or at ``duration_s``.
    """
    dt = 1.0 / fps
    truths: list[StepTruth] = []
    v, x, lead_x = v0_ms, 0.0, gap0_m + 4.5
    accel = 0.0
    for step in range(int(round(duration_s * fps)) + 1):
        t = step * dt
        gap = lead_x - x - 4.5
        closing = v - lead_speed_ms
        collision = None
        if lead_present and gap <= 0.0:
            collision = Collision(time_s=t, actor_id="lead", impact_speed_ms=closing, ego_speed_ms=v)
            gap = 0.0
        braking = brake_from_s is not None and t >= brake_from_s - 1e-9 and v > 0
        ttc = gap / closing if (lead_present and closing > 0 and collision is None) else math.inf
        truths.append(StepTruth(
            step=step, time_s=t, ego=vehicle("ego", x, v, accel),
            actors=(vehicle("lead", lead_x, lead_speed_ms),) if lead_present else (),
            lead_id="lead" if lead_present else None, gap_m=gap if lead_present else math.inf, ttc_s=ttc,
            brake_demand_ms2=decel_ms2 if braking else 0.0, brake_decel_ms2=decel_ms2 if braking else 0.0,
            collision=collision,
        ))
        if collision is not None or (v == 0.0 and step > 0):
            break
        a = -decel_ms2 if braking else 0.0
        v_next = max(0.0, v + a * dt)
        x += 0.5 * (v + v_next) * dt
        accel = (v_next - v) / dt
        v = v_next
        lead_x += lead_speed_ms * dt
    return truths


class BrakingDriver:
    """A nominal driver of the ego (:class:`envs.drivers.Driver`) that brakes at a constant ``decel_ms2``."""

    def __init__(self, decel_ms2: float) -> None:
        self.decel_ms2 = decel_ms2

    def reset(self, episode: EpisodeInfo) -> None:
        """Stateless."""

    def accel_ms2(self, obs, truth: StepTruth) -> float:
        return -self.decel_ms2
