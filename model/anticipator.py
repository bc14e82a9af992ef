"""The anticipator interface: anything that turns a stream of dashcam frames into an accident probability.

An anticipator runs online, one decision step at a time. The closed loop calls :meth:`Anticipator.reset` at the
start of each episode and :meth:`Anticipator.step` once per frame the anticipator consumes (the runner decimates
the scenario's frame stream to the anticipator's ``fps`` when the rates divide exactly, and refuses otherwise).
Oracles read the ground truth; learned models read only the frame.
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from envs.truth import EpisodeInfo, StepTruth


@dataclass(frozen=True)
class OperatingPoint:
    """How an anticipator's probabilities become warnings by default: the threshold and the warning logic's
    debounce and latch (:class:`policies.warning.WarningLogic`). A policy's own ``threshold``/``k``/``n``/``hold_s``
    keys override each field.

    :param threshold: probability at or above which a frame is a warning frame
    :param k: warning frames needed among the last ``n``
    :param n: debounce window [frames]
    :param hold_s: latch time [s]
    """

    threshold: float = 0.5
    k: int = 1
    n: int = 1
    hold_s: float = 0.0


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

    @property
    def operating_point(self) -> OperatingPoint:
        """The default warning operating point: :attr:`threshold` with a plain (1-of-1, no latch) warning; a learned
        checkpoint stores the one chosen for it in the closed loop."""
        return OperatingPoint(self.threshold)

    def compute_info(self) -> dict[str, object]:
        """Where and in which precision the anticipator's frame encoder runs (``results.json``'s per-episode
        ``compute``): ``{encoder, device, precision, channels_last}``; empty for anticipators without one."""
        return {}

    @abstractmethod
    def reset(self, episode: EpisodeInfo) -> None:
        """Forget all state; a new episode starts."""

    @abstractmethod
    def step(self, frame: np.ndarray | None, truth: StepTruth) -> float:
        """Consume one frame (uint8 H×W×3 RGB, or None when ``needs_frames`` is False) and return P(accident) in [0, 1]."""

    def fork(self) -> Anticipator:
        """An independent copy for another episode run at the same time (lockstep batching): its own per-episode
        state, whatever is read-only (weights, encoders) shared where a subclass says so. Default: a deep copy."""
        return copy.deepcopy(self)

    def step_batch(self, forks: Sequence[Anticipator], frames: Sequence[np.ndarray | None],
                   truths: Sequence[StepTruth]) -> list[float]:
        """:meth:`step` of each of ``forks`` (this anticipator's :meth:`fork` copies, one per episode) on its own
        frame and truth, in one call: where a subclass can, one batched pass (a frame encoder encodes the frames
        together); the probabilities equal the forks' own steps. Default: one step after another."""
        return [a.step(f, t) for a, f, t in zip(forks, frames, truths)]
