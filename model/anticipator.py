"""The anticipator interface: anything that turns a stream of dashcam frames into an accident probability.

An anticipator runs online, one decision step at a time. The closed loop calls :meth:`Anticipator.reset` at the
start of each episode and :meth:`Anticipator.step` once per frame the anticipator consumes (the runner decimates
the scenario's frame stream to the anticipator's ``fps`` when the rates divide exactly, and refuses otherwise).
Oracles read the ground truth; learned models read only the frame.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from envs.truth import EpisodeInfo, StepTruth


class Anticipator(ABC):
    """Online accident anticipator.

    :attr name: spec name, e.g. ``"ttc-oracle"``
    :attr threshold: probability at or above which a frame counts as a warning frame
    :attr fps: frame rate the anticipator expects [Hz]; ``None`` accepts any rate
    :attr needs_frames: whether :meth:`step` needs a rendered frame (the runner skips rendering otherwise)
    """

    name: str = "anticipator"
    threshold: float = 0.5
    fps: int | None = None
    needs_frames: bool = False

    @abstractmethod
    def reset(self, episode: EpisodeInfo) -> None:
        """Forget all state; a new episode starts."""

    @abstractmethod
    def step(self, frame: np.ndarray | None, truth: StepTruth) -> float:
        """Consume one frame (uint8 H×W×3 RGB, or None when ``needs_frames`` is False) and return P(accident) in [0, 1]."""
