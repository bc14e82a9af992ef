"""Warning logic shared by every policy: threshold, k-of-n debounce, latch.

A *warning frame* is an anticipator frame whose probability is at or above the threshold. The warning is raised
when at least ``k`` of the last ``n`` frames are warning frames, and it stays up (is latched) until ``hold_s``
seconds have passed since that condition last held. ``k = n = 1, hold_s = 0`` is the plain threshold.
A warning *event* starts at each rising edge; the first event's time is the episode's warning time.
"""

from __future__ import annotations

from collections import deque

from envs.errors import InputError

_EPS_S = 1e-9  # float slack for time comparisons on a 1/fps grid


class WarningLogic:
    """Debounced, latched warning state over a stream of anticipator frames.

    :param threshold: probability at or above which a frame is a warning frame
    :param k: warning frames needed ...
    :param n: ... among the last ``n`` frames
    :param hold_s: latch time after the k-of-n condition last held [s]
    """

    def __init__(self, threshold: float, k: int = 1, n: int = 1, hold_s: float = 0.0, source: str = "--policy") -> None:
        if not 0.0 <= threshold <= 1.0:
            raise InputError(f"must be in [0, 1] (got {threshold})", file=source, field="threshold")
        if n < 1 or not 1 <= k <= n:
            raise InputError(f"need 1 <= k <= n (got k={k}, n={n})", file=source, field="k")
        if hold_s < 0:
            raise InputError(f"must be >= 0 (got {hold_s})", file=source, field="hold_s")
        self.threshold = float(threshold)
        self.k = int(k)
        self.n = int(n)
        self.hold_s = float(hold_s)
        self.reset()

    def reset(self) -> None:
        """Forget all frames; no warning."""
        self._frames: deque[bool] = deque(maxlen=self.n)
        self._met = False
        self._last_met_s: float | None = None
        self.active = False

    def update(self, time_s: float, probability: float | None) -> bool:
        """Advance to ``time_s`` [s]; ``probability`` is a new anticipator frame, or None when none arrived.

        Returns whether the warning is active at ``time_s``.
        """
        if probability is not None:  # between frames the condition keeps its last value
            self._frames.append(probability >= self.threshold)
            self._met = sum(self._frames) >= self.k
        if self._met:
            self._last_met_s = time_s
        latched = self._last_met_s is not None and time_s < self._last_met_s + self.hold_s - _EPS_S
        self.active = self._met or latched
        return self.active
