"""``model:<checkpoint>`` as a closed-loop anticipator: frame → frame encoder → streaming step → P(accident)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from envs.errors import InputError
from envs.truth import EpisodeInfo, StepTruth
from model.anticipator import Anticipator
from model.checkpoint import load_checkpoint
from model.encoders.frame import FrameEncoder, SimCNNEncoder, get_frame_encoder


class LearnedAnticipator(Anticipator):
    """A trained Dual-Branch checkpoint run online.

    ``threshold`` is the learned τ in probability space, σ(τ): the model's P(accident) reaches it exactly when the
    threshold-adjusted accident logit beats the non-accident one. ``fps`` is the clip rate it was trained at.
    With ``vgg16`` each frame costs about 0.4 s on this CPU; ``simcnn`` about 2 ms.
    """

    needs_frames = True

    def __init__(self, model, encoder: FrameEncoder, fps: float, name: str) -> None:
        self.model = model.eval()
        self.encoder = encoder
        self.fps = int(round(fps)) if float(fps).is_integer() else fps  # type: ignore[assignment]
        self.threshold = model.threshold_probability
        self.name = name
        self.last_similarities: np.ndarray | None = None

    @classmethod
    def from_checkpoint(cls, path: str | Path, vgg16_weights: str = "",
                        threshold: float | None = None) -> "LearnedAnticipator":
        """Load ``path``.

        :param vgg16_weights: VGG-16 weights file for vgg16 checkpoints ("" = torchvision's cache)
        :param threshold: warning threshold in probability space instead of the learned σ(τ) (another operating point)
        """
        if threshold is not None and not 0.0 < threshold < 1.0:
            raise InputError(f"must be in (0, 1) (got {threshold})", field="threshold", file=f"model:{path}")
        ckpt = load_checkpoint(path)
        name = ckpt.encoder
        if name is None:
            raise InputError("checkpoint was trained on features of an unknown encoder; it cannot run on frames",
                             file=str(path), field="encoder")
        if name == "simcnn":
            encoder: FrameEncoder = SimCNNEncoder(state_dict=ckpt.encoder_state or None)
            # Per-frame simcnn + streaming step is a chain of tiny ops: intra-op threads only add synchronisation
            # (an episode took 14.7 s with 2 threads vs 0.75 s with 1 on this loaded 2-core machine).
            torch.set_num_threads(1)
        else:
            encoder = get_frame_encoder(name, vgg16_weights or None)
        if encoder.dim != ckpt.model.config.input_dim:
            raise InputError(f"{name} gives {encoder.dim}-d features but the model expects "
                             f"{ckpt.model.config.input_dim}-d", file=str(path), field="encoder")
        anticipator = cls(ckpt.model, encoder, ckpt.fps, f"model:{path}")
        if threshold is not None:
            anticipator.threshold = threshold
        return anticipator

    def reset(self, episode: EpisodeInfo) -> None:
        self.model.reset()
        self.last_similarities = None

    def step(self, frame: np.ndarray | None, truth: StepTruth) -> float:
        if frame is None:
            raise InputError("needs a rendered frame every step", field=self.name)
        feature = torch.from_numpy(self.encoder.encode(frame)[0])
        prob, sims = self.model.step(feature)
        self.last_similarities = sims.numpy()
        return prob
