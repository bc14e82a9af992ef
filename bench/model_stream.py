"""Streaming cost of the Dual-Branch model: KV-cached step vs. recomputing the batch forward over the prefix.

Prints ms per frame of both and their ratio, measured in this process on the same model and frames (paper setup:
VGG-16 fc7 4096-d → D 512, W 50), plus simcnn's encoding time per 112×112 frame. Run:
``.venv/bin/python bench/model_stream.py``.
"""

from __future__ import annotations

import time

import numpy as np
import torch

from model.dual_branch import DualBranchConfig
from model.encoders.frame import SimCNNEncoder
from model.info import default_model


def main(frames: int = 150) -> None:
    torch.set_num_threads(1)
    model = default_model(DualBranchConfig()).eval()
    x = torch.randn(frames, model.config.input_dim, generator=torch.Generator().manual_seed(0))
    model.reset()
    start = time.perf_counter()
    for t in range(frames):
        model.step(x[t])
    stream_ms = (time.perf_counter() - start) / frames * 1e3
    start = time.perf_counter()
    with torch.no_grad():
        for t in range(frames):  # what a model without a cache must do: the whole prefix again every frame
            model(x[None, : t + 1])
    recompute_ms = (time.perf_counter() - start) / frames * 1e3
    enc = SimCNNEncoder()
    imgs = np.random.default_rng(0).integers(0, 256, (50, 112, 112, 3), dtype=np.uint8)
    start = time.perf_counter()
    for img in imgs:
        enc.encode(img)
    simcnn_ms = (time.perf_counter() - start) / len(imgs) * 1e3
    print(f"stream step          {stream_ms:8.3f} ms/frame")
    print(f"prefix recompute     {recompute_ms:8.3f} ms/frame   ratio recompute/stream {recompute_ms / stream_ms:6.1f}x"
          f"  ({frames} frames)")
    print(f"simcnn encode 112²   {simcnn_ms:8.3f} ms/frame")


if __name__ == "__main__":
    main()
