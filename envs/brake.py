"""The ego's brake model: the only physics of our own beside highway-env's kinematics.

An intervention requests a deceleration (the *brake demand*, [m/s², >= 0]) once per decision step. The actuator
runs at the physics rate and delivers

* the demand of ``latency_s`` earlier (a pure transport delay, quantised to physics ticks),
* capped at ``min(max_decel_ms2, mu * g)`` (the tyres cannot transmit more than the friction allows),
* reached at no more than ``jerk_ms3`` per second on build-up and release (``inf`` = a step),

and the environment never lets the ego reverse: braking stops at zero speed.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from envs.errors import InputError
from envs.scenario import G_MS2


@dataclass(frozen=True)
class BrakeConfig:
    """Brake actuator parameters.

    :param latency_s: delay from demand to actuation [s]
    :param jerk_ms3: largest rate of change of the delivered deceleration [m/s³]; ``math.inf`` = instantaneous
    :param max_decel_ms2: the brake system's own limit [m/s²], before the friction cap
    """

    latency_s: float = 0.1
    jerk_ms3: float = 40.0
    max_decel_ms2: float = 9.81

    def __post_init__(self) -> None:
        """The one check of the actuator parameters (a policy's ``latency_s``/``jerk_ms3`` included)."""
        if not (self.latency_s >= 0.0 and math.isfinite(self.latency_s)):
            raise InputError(f"must be finite and >= 0 (got {self.latency_s})", field="latency_s")
        if not self.jerk_ms3 > 0.0:
            raise InputError(f"must be > 0 (got {self.jerk_ms3})", field="jerk_ms3")
        if not self.max_decel_ms2 > 0.0:
            raise InputError(f"must be > 0 (got {self.max_decel_ms2})", field="max_decel_ms2")

    @classmethod
    def ideal(cls) -> BrakeConfig:
        """No latency, instantaneous build-up: the friction cap is the only limit."""
        return cls(latency_s=0.0, jerk_ms3=math.inf, max_decel_ms2=math.inf)


class BrakeActuator:
    """Brake actuator state for one episode, advanced once per physics tick.

    :param config: actuator parameters
    :param friction_mu: tyre-road friction coefficient
    :param physics_hz: tick rate [Hz]
    """

    def __init__(self, config: BrakeConfig, friction_mu: float, physics_hz: int) -> None:
        self.config = config
        self.dt = 1.0 / physics_hz
        self.cap_ms2 = min(config.max_decel_ms2, friction_mu * G_MS2)
        self.delay_ticks = int(round(config.latency_s * physics_hz))
        self._queue: deque[float] = deque([0.0] * self.delay_ticks)
        self.level_ms2 = 0.0

    @property
    def engaged(self) -> bool:
        """Whether the brake is delivering (or about to deliver) deceleration: it then overrides the driver."""
        return self.level_ms2 > 0.0 or any(d > 0.0 for d in self._queue)

    def tick(self, demand_ms2: float) -> float:
        """Feed this tick's demand [m/s²]; return the deceleration delivered during the tick [m/s², >= 0]."""
        self._queue.append(max(0.0, float(demand_ms2)))
        target = min(self._queue.popleft(), self.cap_ms2)
        step = self.config.jerk_ms3 * self.dt
        if target > self.level_ms2:
            self.level_ms2 = min(target, self.level_ms2 + step)
        else:
            self.level_ms2 = max(target, self.level_ms2 - step)
        return self.level_ms2
