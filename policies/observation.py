"""What a learned braking policy observes: only what a vehicle would have, unless ground truth is opted into.

One :class:`ObservationSpec` names the vector, one :class:`ObservationBuilder` builds it, step by step, from the
decision step's truth and the anticipator's probability in force. The training environment
(:class:`policies.decision_env.BrakingDecisionEnv`) and the deployed policy (:class:`policies.learned.LearnedPolicy`)
share the builder, so a policy sees at run time exactly what it saw in training.

The vector, in order (:meth:`ObservationSpec.fields`), every entry scaled to about unit range:

* ``p_0 .. p_{history-1}``: the anticipator's probability over the last ``history`` decision steps, oldest first (the
  probability in force, held between the anticipator's frames; 0 before the episode's first step); with
  ``probability="logit"`` its log-odds ln(p / (1 − p)) / :data:`LOGIT_SCALE`, clipped to [−1, 1], which spreads
  the values near 1 where warning thresholds lie (0.95 and 0.98 become 0.29 and 0.39: 0.10 apart, not 0.03);
* ``ego_speed``: the ego's speed [m/s] / 40; ``ego_accel``: its acceleration [m/s²] / 10 (the car's own
  odometry and IMU); ``brake_level``: the deceleration the brake delivers now [m/s²] / 10;
* with ``sensor=objects``: ``obj_present``, ``obj_range``, ``obj_range_rate``: the object-list sensor's
  (:class:`envs.sensors.ObjectSensor`, on the detector's boxes) nearest reading ahead within the ego's lane
  corridor, range [m] / 100 and range rate [m/s] / 30 (noisy measurements, never TTC);
* only with ``ground_truth=true``: ``gt_gap`` (the simulator's bumper gap to the in-path lead [m] / 100, capped
  at 2.5) and ``gt_ttc`` (its TTC [s] / 10, capped at 1; no lead or not closing = 1).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from envs.errors import InputError
from envs.truth import EpisodeInfo, StepTruth

SENSORS = ("objects",)
"""Named sensors an observation may add (``sensor=NAME``)."""
PROBABILITY_SCALES = ("linear", "logit")
"""How the probability history enters the vector (``probability=``)."""
LOGIT_SCALE = 10.0
"""Log-odds are divided by this (so ±10, p ≈ 4.5e-5 and 1 − 4.5e-5, reach ±1)."""

SPEED_SCALE_MS = 40.0
ACCEL_SCALE_MS2 = 10.0
RANGE_SCALE_M = 100.0
RATE_SCALE_MS = 30.0
TTC_SCALE_S = 10.0
LANE_CORRIDOR_M = 2.0
"""An object-list reading counts as ahead in the ego's lane when its lateral offset is within this [m]."""

_BOUNDS: dict[str, tuple[float, float]] = {
    "ego_speed": (0.0, 2.5), "ego_accel": (-3.0, 3.0), "brake_level": (0.0, 2.5),
    "obj_present": (0.0, 1.0), "obj_range": (0.0, 2.5), "obj_range_rate": (-3.0, 3.0),
    "gt_gap": (0.0, 2.5), "gt_ttc": (0.0, 1.0),
}
"""Bounds of the scaled entries (the probabilities lie in [0, 1]); values are clipped into them."""


@dataclass(frozen=True)
class ObservationSpec:
    """The observation of a learned braking policy.

    :param history: decision steps of anticipator probability history (>= 1)
    :param sensor: a named sensor of :data:`SENSORS` added to the vector, or None
    :param ground_truth: add the simulator's gap and TTC (off by default; recorded with the policy and in results)
    """

    history: int = 10
    sensor: str | None = None
    ground_truth: bool = False
    probability: str = "linear"

    def __post_init__(self) -> None:
        if not isinstance(self.history, int) or self.history < 1:
            raise InputError(f"must be an integer >= 1 (got {self.history!r})", field="history")
        if self.sensor is not None and self.sensor not in SENSORS:
            raise InputError(f"unknown sensor {self.sensor!r} (valid: {', '.join(SENSORS)})", field="sensor")
        if self.probability not in PROBABILITY_SCALES:
            raise InputError(f"unknown probability scale {self.probability!r} (valid: {', '.join(PROBABILITY_SCALES)})",
                             field="probability")

    def fields(self) -> tuple[str, ...]:
        """Names of the vector's entries, in order."""
        names = [f"p_{i}" for i in range(self.history)] + ["ego_speed", "ego_accel", "brake_level"]
        if self.sensor == "objects":
            names += ["obj_present", "obj_range", "obj_range_rate"]
        if self.ground_truth:
            names += ["gt_gap", "gt_ttc"]
        return tuple(names)

    @property
    def dim(self) -> int:
        """Length of the vector."""
        return len(self.fields())

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Low and high bound of every entry (float32)."""
        p_bounds = (-1.0, 1.0) if self.probability == "logit" else (0.0, 1.0)
        pairs = [_BOUNDS.get(name, p_bounds) for name in self.fields()]
        return (np.array([lo for lo, _ in pairs], dtype=np.float32), np.array([hi for _, hi in pairs], dtype=np.float32))

    def to_dict(self) -> dict[str, Any]:
        """The spec as JSON data."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ObservationSpec:
        """The spec of :meth:`to_dict`'s data."""
        return cls(history=int(data["history"]), sensor=data.get("sensor"), ground_truth=bool(data.get("ground_truth", False)),
                   probability=str(data.get("probability", "linear")))  # cards before the field: linear

    def describe(self) -> str:
        """``history=10,sensor=none,ground_truth=false``: the spec as the keys of ``sb3:<zip>`` (and
        ``,probability=logit`` when not linear)."""
        text = f"history={self.history},sensor={self.sensor or 'none'},ground_truth={str(self.ground_truth).lower()}"
        return text if self.probability == "linear" else f"{text},probability={self.probability}"


class ObservationBuilder:
    """Builds the :class:`ObservationSpec` vector of one episode, a decision step at a time.

    :param spec: what to observe
    """

    def __init__(self, spec: ObservationSpec) -> None:
        self.spec = spec
        self.low, self.high = spec.bounds()
        self._history: deque[float] = deque([0.0] * spec.history, maxlen=spec.history)
        self._detector: Any = None
        self._sensor: Any = None

    def reset(self, episode: EpisodeInfo) -> None:
        """A new episode: empty history; a named sensor is seeded by the episode."""
        self._history = deque([0.0] * self.spec.history, maxlen=self.spec.history)
        if self.spec.sensor == "objects":
            from envs.camera.detector import Detector  # the camera geometry loads only for observations that use it
            from envs.sensors import ObjectSensor

            self._detector, self._sensor = Detector(episode), ObjectSensor(episode)

    def observe(self, truth: StepTruth, probability: float) -> np.ndarray:
        """The vector at ``truth``'s decision step; ``probability`` is the anticipator's probability in force
        (NaN counts as 0). Call once per decision step, in order."""
        self._history.append(0.0 if math.isnan(probability) else float(probability))
        values = list(self._history) if self.spec.probability == "linear" else [_logit(p) for p in self._history]
        values += [truth.ego.speed_ms / SPEED_SCALE_MS, truth.ego.accel_ms2 / ACCEL_SCALE_MS2,
                   truth.brake_decel_ms2 / ACCEL_SCALE_MS2]
        if self.spec.sensor == "objects":
            values += self._objects(truth)
        if self.spec.ground_truth:
            ttc = truth.ttc_s if math.isfinite(truth.ttc_s) else math.inf
            gap = truth.gap_m if math.isfinite(truth.gap_m) else math.inf
            values += [min(gap / RANGE_SCALE_M, 2.5), min(ttc / TTC_SCALE_S, 1.0)]
        return np.clip(np.asarray(values, dtype=np.float32), self.low, self.high)

    def _objects(self, truth: StepTruth) -> list[float]:
        """``[present, range, range rate]`` of the nearest object-list reading ahead in the lane corridor."""
        assert self._detector is not None and self._sensor is not None
        readings = self._sensor.measure(truth, self._detector.detect(truth))
        ahead = [row for row in readings if row[0] > 0.0 and abs(row[1]) <= LANE_CORRIDOR_M]
        if not ahead:
            return [0.0, 2.5, 0.0]
        nearest = min(ahead, key=lambda row: float(row[0]))
        return [1.0, float(nearest[0]) / RANGE_SCALE_M, float(nearest[2]) / RATE_SCALE_MS]


def _logit(p: float) -> float:
    """ln(p / (1 − p)) / :data:`LOGIT_SCALE`, clipped to [−1, 1] (0 and 1 included)."""
    if p <= 0.0:
        return -1.0
    if p >= 1.0:
        return 1.0
    return max(-1.0, min(1.0, math.log(p / (1.0 - p)) / LOGIT_SCALE))
