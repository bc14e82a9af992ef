"""Synthetic clips in the paper's npz layout (``ffeat``/``label``/``toa``) for model tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def write_paper_split(folder: Path, n: int, seed: int, *, frames: int, dim: int, onset: int, toa: int) -> None:
    """Write ``n`` clips; every third is positive, feature 0 ramping up from ``onset`` toward its accident at ``toa``."""
    rng = np.random.default_rng(seed)
    folder.mkdir(parents=True)
    ramp_frames = toa - onset
    for i in range(n):
        label = int(i % 3 == 0)
        x = rng.normal(size=(frames, dim)).astype(np.float32)
        if label:
            x[:, 0] += np.clip((np.arange(frames) - onset) / (ramp_frames / 2), 0, None) * 2
        np.savez(folder / f"v{i:03d}.npz", ffeat=x, label=np.array(label), toa=np.array(toa if label else frames + 1))
