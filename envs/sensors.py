"""An object-list sensor (the kind a radar–camera fusion unit reports), for the perception-free ``objects`` reference.

Per object the detector (:mod:`envs.camera.detector`) reports, it gives the object's position and velocity relative
to the ego — longitudinal distance between the bodies, lateral offset, their rates — and its brake-light and
indicator lamps as lit in this frame, all with seeded measurement noise: Gaussian errors that grow with range and
lamp flags that flip now and then. It never reports TTC or anything about the future. A false-positive box gets a
seeded spurious reading (a ghost at the box's bearing).

Frame: x ahead of the ego, y to its right (the world convention of :mod:`envs.truth`), SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from envs.camera.dashcam import blink_on
from envs.camera.detector import Detection
from envs.truth import EpisodeInfo, StepTruth, VehicleState

STATE_FIELDS: tuple[str, ...] = ("range_m", "lateral_m", "range_rate_ms", "lateral_speed_ms", "brake_light",
                                 "indicator_left", "indicator_right")
"""Columns of :meth:`ObjectSensor.measure` rows, in order."""


@dataclass(frozen=True)
class ObjectSensorConfig:
    """Measurement noise (standard deviations) and lamp-flag flip probability.

    :param range_frac: range error per metre of range
    :param range_m: range error floor [m]
    :param lateral_m: lateral error [m] (plus ``lateral_frac`` per metre of range)
    :param lateral_frac: lateral error per metre of range
    :param rate_ms: range-rate error [m/s]
    :param lateral_rate_ms: lateral-speed error [m/s]
    :param flag_flip: probability that a lamp flag reads wrong in a frame
    """

    range_frac: float = 0.02
    range_m: float = 0.15
    lateral_m: float = 0.1
    lateral_frac: float = 0.004
    rate_ms: float = 0.4
    lateral_rate_ms: float = 0.25
    flag_flip: float = 0.05


def relative_state(truth: StepTruth, actor: VehicleState) -> np.ndarray:
    """Exact :data:`STATE_FIELDS` of ``actor`` seen from the ego (lamps as lit at ``truth.time_s``)."""
    ego = truth.ego
    c, s = math.cos(ego.heading_rad), math.sin(ego.heading_rad)
    dx, dy = actor.x_m - ego.x_m, actor.y_m - ego.y_m
    fwd, lat = dx * c + dy * s, -dx * s + dy * c
    (avx, avy), (evx, evy) = actor.velocity_ms, ego.velocity_ms
    rvx, rvy = avx - evx, avy - evy
    gap = math.copysign(max(abs(fwd) - 0.5 * (ego.length_m + actor.length_m), 0.0), fwd)
    lit = blink_on(truth.time_s)
    left = actor.indicator in ("left", "hazard") and lit
    right = actor.indicator in ("right", "hazard") and lit
    return np.array((gap, lat, rvx * c + rvy * s, -rvx * s + rvy * c, float(actor.brake_light),
                     float(left), float(right)), dtype=np.float32)


class ObjectSensor:
    """Seeded object-list sensor of one episode.

    :param episode: the episode (``seed`` seeds the noise)
    :param config: noise settings
    """

    def __init__(self, episode: EpisodeInfo, config: ObjectSensorConfig = ObjectSensorConfig()) -> None:
        self.config = config
        self.rng = np.random.default_rng([int(episode.seed) & 0xFFFFFFFF, 0x0B1EC7])

    def measure(self, truth: StepTruth, detections: tuple[Detection, ...]) -> np.ndarray:
        """One noisy :data:`STATE_FIELDS` row per detection (len(detections)×7 float32)."""
        cfg = self.config
        out = np.zeros((len(detections), len(STATE_FIELDS)), dtype=np.float32)
        for i, det in enumerate(detections):
            draw = self.rng.standard_normal(4)
            flips = self.rng.random(3) < cfg.flag_flip
            if det.actor_id is None:  # a ghost: somewhere along the box's bearing, not moving with the road
                exact = np.array((self.rng.uniform(20.0, 90.0), 0.0, -truth.ego.speed_ms, 0.0, 0.0, 0.0, 0.0),
                                 dtype=np.float32)
            else:
                exact = relative_state(truth, truth.actor(det.actor_id))
            rng_m = abs(float(exact[0]))
            sigma = (cfg.range_frac * rng_m + cfg.range_m, cfg.lateral_m + cfg.lateral_frac * rng_m, cfg.rate_ms,
                     cfg.lateral_rate_ms)
            out[i, :4] = exact[:4] + draw * np.array(sigma)
            out[i, 4:] = np.where(flips, 1.0 - exact[4:], exact[4:])
        return out
