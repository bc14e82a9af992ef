"""Synthetic clips for model tests: the paper's npz layout (``ffeat``/``label``/``toa``) and the ``sim`` layout."""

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


def write_sim_clip(folder: Path, name: str, seed: int, t: int = 6, slots: int = 19) -> tuple[np.ndarray, ...]:
    """One clip in the exact ``sim`` layout (testbed.clips.make_clip's keys), its object arrays by hand: two tracked
    actors in every frame, a false positive in frames 2-3, the other slots empty."""
    from envs.camera.detector import FALSE_POSITIVE_ID0
    from testbed.clips import write_clip

    rng = np.random.default_rng(seed)
    det = np.zeros((t, slots, 6), np.float32)
    tracks = np.zeros((t, slots), np.int64)
    for f in range(t):
        det[f, 0] = (100 + 2 * f, 110, 130 + 2 * f, 130 + f, 0.9, 1)  # a car drifting right and looming
        det[f, 1] = (20, 100, 60, 140, 0.8, 2)  # a truck
        tracks[f, :2] = (1, 2)
        if f in (2, 3):
            det[f, 2] = (150, 105, 160, 112, 0.4, 1)
            tracks[f, 2] = FALSE_POSITIVE_ID0
    filled = det[..., 5] > 0
    crops = np.where(filled[..., None, None, None], rng.integers(0, 256, (t, slots, 32, 32, 3)), 0).astype(np.uint8)
    sensor = np.where(filled[..., None], rng.normal(size=(t, slots, 7)), 0).astype(np.float32)
    write_clip(folder / f"{name}.npz", {
        "frames": rng.integers(0, 256, (t, 32, 32, 3)).astype(np.uint8), "signals": np.zeros((t, 9), np.float32),
        "det": det, "tracks": tracks, "crops": crops, "sensor": sensor, "object_truth": sensor.copy(),
        "ego": np.stack([np.full(t, 15.0 + seed), np.linspace(0.0, -2.0, t)], axis=1).astype(np.float32),
        "frame_size": np.array((224, 224), np.int64), "label": np.int64(seed % 2), "toa": np.int64(4),
        "fps": np.float64(20.0), "meta": np.array('{"family": "ccrs", "scenario_id": "s", "suite": "x", "seed": 1}'),
    })
    return det, tracks, crops, sensor
