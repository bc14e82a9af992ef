"""Oracle anticipators: accident probability computed from the ground truth instead of from frames.

They give the closed loop an upper bound (``ttc-oracle``: a perfect, noise-free threat estimate) and a dial for
studying how good a learned model must be (``noisy-oracle``: the same estimate, late or early, noisy, with dropped
frames and spurious alarms). Both read only :class:`envs.truth.StepTruth` and never need rendered frames.

The probability is a logistic of the constant-velocity time to collision with the in-path lead::

    p = 1 / (1 + exp((ttc_s - ttc0_s) / scale_s))

so ``p = 0.5`` exactly at ``ttc_s == ttc0_s``; with the default threshold 0.5 a warning frame is one with
``ttc_s <= ttc0_s``. No lead, or a lead that is not closing (``ttc_s = inf``), gives ``p = 0``; after contact ``p = 1``.
"""

from __future__ import annotations

import math

import numpy as np

from envs.errors import InputError
from envs.truth import EpisodeInfo, StepTruth
from model.anticipator import Anticipator


def ttc_probability(ttc_s: float, ttc0_s: float, scale_s: float) -> float:
    """Logistic accident probability for a time to collision ``ttc_s`` [s]; 0.5 at ``ttc0_s`` [s]."""
    if not math.isfinite(ttc_s):
        return 0.0
    z = (ttc_s - ttc0_s) / scale_s
    if z > 50.0:  # exp overflows long before this matters
        return 0.0
    return 1.0 / (1.0 + math.exp(z))


class TTCOracle(Anticipator):
    """Perfect anticipator: logistic of the ground-truth TTC to the in-path lead.

    :param ttc0_s: TTC at which the probability is 0.5 [s]
    :param scale_s: logistic width [s]; smaller is sharper
    :param threshold: warning threshold on the probability
    :param fps: frame rate the oracle runs at [Hz]; 0 = every decision step of the scenario
    """

    name = "ttc-oracle"

    def __init__(self, ttc0_s: float = 2.5, scale_s: float = 0.3, threshold: float = 0.5, fps: int = 0) -> None:
        if scale_s <= 0:
            raise InputError(f"must be > 0 (got {scale_s})", file="--anticipator", field="scale_s")
        if not 0.0 < threshold < 1.0:
            raise InputError(f"must be in (0, 1) (got {threshold})", file="--anticipator", field="threshold")
        if fps < 0:
            raise InputError(f"must be >= 0 (got {fps})", file="--anticipator", field="fps")
        self.ttc0_s = float(ttc0_s)
        self.scale_s = float(scale_s)
        self.threshold = float(threshold)
        self.fps = int(fps) or None

    def reset(self, episode: EpisodeInfo) -> None:
        """Stateless: nothing to forget."""

    def probability(self, truth: StepTruth) -> float:
        """Noise-free accident probability of this step."""
        if truth.collided:
            return 1.0
        return ttc_probability(truth.ttc_s, self.ttc0_s, self.scale_s)

    def step(self, frame: np.ndarray | None, truth: StepTruth) -> float:
        return self.probability(truth)


class NoisyOracle(TTCOracle):
    """The TTC oracle degraded in controlled ways, seeded per episode.

    :param shift_s: warning delay [s]: the oracle reports the probability of ``ttc_s + shift_s``, so for a
        constant closing speed its warning comes ``shift_s`` later (negative = earlier)
    :param noise_std: std of Gaussian noise added to the logit of the probability
    :param dropout: per-frame probability that the frame is lost (reported probability 0)
    :param false_alarm_rate: per-frame probability of a spurious alarm (reported probability 1)
    :param seed: mixed with the episode seed, so every episode draws its own reproducible noise
    """

    name = "noisy-oracle"

    def __init__(
        self,
        ttc0_s: float = 2.5,
        scale_s: float = 0.3,
        threshold: float = 0.5,
        fps: int = 0,
        shift_s: float = 0.0,
        noise_std: float = 0.0,
        dropout: float = 0.0,
        false_alarm_rate: float = 0.0,
        seed: int = 0,
    ) -> None:
        super().__init__(ttc0_s=ttc0_s, scale_s=scale_s, threshold=threshold, fps=fps)
        for field, value in (("dropout", dropout), ("false_alarm_rate", false_alarm_rate)):
            if not 0.0 <= value <= 1.0:
                raise InputError(f"must be in [0, 1] (got {value})", file="--anticipator", field=field)
        if noise_std < 0:
            raise InputError(f"must be >= 0 (got {noise_std})", file="--anticipator", field="noise_std")
        self.shift_s = float(shift_s)
        self.noise_std = float(noise_std)
        self.dropout = float(dropout)
        self.false_alarm_rate = float(false_alarm_rate)
        self.seed = int(seed)
        self._rng = np.random.default_rng(self.seed)

    def reset(self, episode: EpisodeInfo) -> None:
        self._rng = np.random.default_rng([self.seed, episode.seed])

    def step(self, frame: np.ndarray | None, truth: StepTruth) -> float:
        # Draw all three variates every frame so one knob never changes the noise another knob sees.
        u_drop, u_alarm, z = self._rng.random(), self._rng.random(), self._rng.standard_normal()
        if u_drop < self.dropout:
            return 0.0
        if u_alarm < self.false_alarm_rate:
            return 1.0
        if truth.collided:
            return 1.0
        p = ttc_probability(truth.ttc_s + self.shift_s, self.ttc0_s, self.scale_s)
        if self.noise_std == 0.0 or p in (0.0, 1.0):
            return p
        logit = math.log(p / (1.0 - p)) + self.noise_std * z
        return 1.0 / (1.0 + math.exp(-max(-50.0, min(50.0, logit))))
