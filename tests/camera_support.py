"""Hand-made roads, actors and truths for the dashcam tests (exact geometry, no simulation)."""

from __future__ import annotations

import numpy as np
from highway_env.road.road import Road, RoadNetwork

from envs.truth import Conditions, EpisodeInfo, StepTruth, VehicleState

LANE_M = 4.0  # highway-env's default lane width


def straight_road(lanes: int = 3, length_m: float = 1000.0) -> Road:
    return Road(network=RoadNetwork.straight_road_network(lanes, length=length_m, speed_limit=33))


def episode(weather="clear", lighting="day", surface="dry", seed=1, camera=None) -> EpisodeInfo:  # noqa: ANN001
    return EpisodeInfo("test-scenario", "test-suite", "ccrs", seed, 15, 15, 10.0,
                       Conditions(weather, lighting, surface), 0.8, camera=camera or {})


def vehicle(actor_id: str, x_m: float, y_m: float, kind: str = "car", rgb=(150, 150, 150), length_m=4.5,  # noqa: ANN001
            width_m=1.8, height_m=1.5, heading_rad=0.0, brake_light=False, indicator="off") -> VehicleState:
    return VehicleState(actor_id, kind, x_m, y_m, heading_rad, 20.0, 0.0, length_m, width_m, height_m,
                        int(round(y_m / LANE_M)), ("0", "1", int(round(y_m / LANE_M))), brake_light, indicator, rgb)


EGO = vehicle("ego", 100.0, LANE_M, kind="ego", rgb=(40, 110, 200))


def truth(*actors: VehicleState, time_s: float = 0.0, step: int = 0, ego: VehicleState = EGO) -> StepTruth:
    return StepTruth(step, time_s, ego, tuple(actors), None, float("inf"), float("inf"))


def luminance(img: np.ndarray) -> np.ndarray:
    """Rec. 601 luma of an RGB image."""
    return img[..., 0] * 0.299 + img[..., 1] * 0.587 + img[..., 2] * 0.114


def magenta(img: np.ndarray) -> np.ndarray:
    """Mask of pixels of a (shaded, possibly hazed) magenta body: red and blue high and equal, green low."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r > 90) & (b > 90) & (g < r - 50) & (abs(r - b) < 30)


MAGENTA = (230, 30, 230)


def baseline_run(scenario, seed: int):
    """A scenario's baseline through the one episode loop: (env, truths of every step, episode info)."""
    from envs.loop import episode_steps

    steps = list(episode_steps(scenario, seed))
    return steps[0].frames.env, [s.truth for s in steps], steps[0].episode
