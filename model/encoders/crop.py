"""The crop encoder: 32×32 object crops (N×32×32×3 uint8) → N×32 appearance features.

A small CNN (four 3×3 convolutions, three of them strided, global average and max pooling, a linear layer) trained
by :func:`model.pretrain.pretrain_crops` to read what a crop shows and a box cannot: lit brake lamps, a flashing
indicator on either side, whether the box frames a road user at all (false positives). Those are the cues a
rule on range and range rate does not have. The weights ship inside each checkpoint that uses them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch
from torch import nn

from envs.errors import InputError
from model.encoders.compute import SMALL_CNN_COMPUTE
from model.encoders.frame import load_into, load_state_dict_file
from model.objects import CROP_PX

CROP_DIM = 32


class CropCNN(nn.Module):
    """32×32 RGB → :data:`CROP_DIM` features."""

    def __init__(self) -> None:
        super().__init__()
        self.body = nn.Sequential(
            nn.Conv2d(3, 16, 3, padding=1), nn.ReLU(),
            nn.Conv2d(16, 32, 3, stride=2, padding=1), nn.ReLU(),
            nn.Conv2d(32, 48, 3, stride=2, padding=1), nn.ReLU(),
            nn.Conv2d(48, 64, 3, stride=2, padding=1), nn.ReLU(),
        )
        self.out = nn.Linear(128, CROP_DIM)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        h = self.body(x)
        return torch.relu(self.out(torch.cat((h.mean(dim=(2, 3)), h.amax(dim=(2, 3))), dim=1)))


class CropEncoder:
    """Frozen :class:`CropCNN` (seeded initialisation, a weights file or a checkpoint's state dict).

    :attr name: ``"cropcnn"``
    :attr dim: :data:`CROP_DIM`
    """

    name = "cropcnn"
    dim = CROP_DIM

    def __init__(self, weights: str | Path | None = None, seed: int = 0,
                 state_dict: dict[str, torch.Tensor] | None = None) -> None:
        torch.manual_seed(seed)
        net = CropCNN()
        if state_dict is not None:
            load_into(net, state_dict, "checkpoint")
        elif weights:
            load_into(net, load_state_dict_file(weights), weights)
        self.net = SMALL_CNN_COMPUTE.prepare(net.eval())

    def state_dict(self) -> dict[str, torch.Tensor]:
        return SMALL_CNN_COMPUTE.plain_state_dict(self.net)

    @staticmethod
    def preprocess(crops: np.ndarray) -> torch.Tensor:
        """N×32×32×3 uint8 → N×3×32×32 float in [-1, 1]."""
        crops = np.asarray(crops)
        if crops.ndim != 4 or crops.shape[1:] != (CROP_PX, CROP_PX, 3) or crops.dtype != np.uint8:
            raise InputError(f"crops must be uint8 N×{CROP_PX}×{CROP_PX}×3 (got {crops.dtype} {crops.shape})",
                             field="crops")
        return torch.from_numpy(crops).permute(0, 3, 1, 2).float().div(127.5).sub(1.0).contiguous()

    @torch.inference_mode()
    def encode(self, crops: np.ndarray) -> np.ndarray:
        """N crops → N×dim float32 (N may be 0)."""
        if len(crops) == 0:
            return np.zeros((0, self.dim), dtype=np.float32)
        return self.net(SMALL_CNN_COMPUTE.input(self.preprocess(crops))).numpy()
