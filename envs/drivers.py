"""Nominal longitudinal drivers of the ego.

A driver is asked once per decision step for an acceleration [m/s²]; the environment holds it for the step's
physics ticks, caps it at the friction limit and, while the intervention's brake delivers, applies the harder of
the two (the brake never cancels the driver's own braking). Lane keeping is not the driver's job (the ego's
lateral controller does it). Anything with these two methods is a driver, e.g. a stable-baselines3 policy wrapped
by ``policies/``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from envs.truth import EpisodeInfo, StepTruth


@runtime_checkable
class Driver(Protocol):
    """Longitudinal driver of the ego."""

    def reset(self, episode: EpisodeInfo) -> None:
        """A new episode starts."""

    def accel_ms2(self, obs: np.ndarray, truth: StepTruth) -> float:
        """Acceleration command for the next decision step [m/s²] (negative = braking)."""


class CruiseDriver:
    """Holds the current speed (zero acceleration): a test driver with no ACC who does not react — the
    near-crash case the interventions are tested on. After an intervention releases, it keeps the lower speed."""

    def reset(self, episode: EpisodeInfo) -> None:
        """Stateless."""

    def accel_ms2(self, obs: np.ndarray, truth: StepTruth) -> float:
        return 0.0


@dataclass
class IDMDriver:
    """Intelligent Driver Model on the in-path lead of the ground truth.

    a = a_max·[1 − (v/v0)^δ − (s*/s)²],  s* = s0 + v·T + v·Δv / (2·sqrt(a_max·b))

    with s the bumper-to-bumper gap [m] and Δv the closing speed [m/s]. The defaults are highway-env's IDM
    constants (its ``DISTANCE_WANTED`` = 5 m + 5 m car length is a centre distance; s0 here is the bumper gap).

    :param target_speed_ms: desired speed v0 [m/s]
    :param accel_max_ms2: a_max [m/s²]
    :param comfort_decel_ms2: b [m/s²]
    :param time_headway_s: T [s]
    :param jam_gap_m: s0 [m]
    :param delta: acceleration exponent δ
    :param decel_limit_ms2: the driver never brakes harder than this [m/s²]
    """

    target_speed_ms: float
    accel_max_ms2: float = 3.0
    comfort_decel_ms2: float = 5.0
    time_headway_s: float = 1.5
    jam_gap_m: float = 5.0
    delta: float = 4.0
    decel_limit_ms2: float = 6.0

    def reset(self, episode: EpisodeInfo) -> None:
        """Stateless."""

    def accel_ms2(self, obs: np.ndarray, truth: StepTruth) -> float:
        v = truth.ego.speed_ms
        a = self.accel_max_ms2 * (1.0 - (v / max(self.target_speed_ms, 0.1)) ** self.delta)
        lead = truth.lead
        if lead is not None and math.isfinite(truth.gap_m):
            dv = v - lead.speed_ms
            s_star = self.jam_gap_m + max(
                0.0, v * self.time_headway_s + v * dv / (2.0 * math.sqrt(self.accel_max_ms2 * self.comfort_decel_ms2))
            )
            a -= self.accel_max_ms2 * (s_star / max(truth.gap_m, 0.1)) ** 2
        return float(np.clip(a, -self.decel_limit_ms2, self.accel_max_ms2))


def make_driver(name: str, target_speed_ms: float) -> Driver:
    """The scenario's named nominal driver (``cruise`` or ``idm``)."""
    if name == "cruise":
        return CruiseDriver()
    if name == "idm":
        return IDMDriver(target_speed_ms=target_speed_ms)
    raise ValueError(f"unknown driver {name!r}")
