"""Training throughput of the Dual-Branch model: one batched forward+backward vs. a per-frame loop over the same batch.

The batched path is what :func:`model.train.train` runs; the baseline is the streaming step applied frame by frame
(forward only, no gradients), i.e. the cheapest thing a per-frame Python loop could do. Prints seconds per batch of
10 clips × 100 frames for the paper setup (4096 → 512) and a simulator setup (simcnn 1024 → 256), and the ratio. Run:
``.venv/bin/python bench/model_train.py``.
"""

from __future__ import annotations

import time

import torch

from model.dual_branch import DualBranchConfig
from model.info import default_model
from model.losses import LearnedLossWeights
from model.train import compute_losses


def main(batch: int = 10, frames: int = 100, repeats: int = 3) -> None:
    torch.set_num_threads(1)
    for input_dim, hidden in ((4096, 512), (1024, 256)):
        model = default_model(DualBranchConfig(input_dim=input_dim, hidden_dim=hidden))
        weights = LearnedLossWeights()
        optim = torch.optim.Adam(list(model.parameters()) + list(weights.parameters()), lr=1e-3)
        x = torch.randn(batch, frames, input_dim, generator=torch.Generator().manual_seed(0))
        labels = torch.tensor([1, 0] * (batch // 2))
        toas = torch.where(labels == 1, torch.tensor(90), torch.tensor(frames + 1))
        lengths = torch.full((batch,), frames)
        best = float("inf")
        for _ in range(repeats):
            model.train()
            start = time.perf_counter()
            loss, _ = compute_losses(model, weights, x, lengths, labels, toas, 20.0, 20)
            optim.zero_grad()
            loss.backward()
            optim.step()
            best = min(best, time.perf_counter() - start)
        model.eval()
        start = time.perf_counter()
        for clip in x:
            model.reset()
            for f in clip:
                model.step(f)
        loop = time.perf_counter() - start
        print(f"{input_dim:5d} → {hidden:3d}: batched fwd+bwd {best:6.3f} s/batch, per-frame forward loop "
              f"{loop:6.3f} s/batch, ratio {loop / best:5.2f}x; 1000 clips × 30 epochs ≈ {best * 100 * 30 / 60:5.1f} min")


if __name__ == "__main__":
    main()
