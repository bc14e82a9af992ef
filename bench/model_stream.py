"""Streaming cost of the Dual-Branch model: KV-cached step vs. recomputing the batch forward over the prefix.

Prints ms per frame (median over frames, after the window has filled) of the full step (P(accident) and the text
branch's similarities), of the probability-only step the closed loop runs (``step_probability``) and of the prefix
recompute, with their ratios, measured in this process on the same model and frames (paper setup: VGG-16 fc7
4096-d → D 512, W 50, 8 heads, one thread), plus simcnn's encoding time per 112×112 frame. Target: the closed
loop's step (``step_probability``) <= 0.5 ms.

Then the shipped pixel model's shape (object slots, no frame features; its config read from
``model/checkpoints/default``): one model's ``step_probability`` against an ensemble of ``--members`` of that shape
(:mod:`model.ensemble`), stepped as one batched step and, for comparison, member by member, with the largest
difference between the two ways. Run: ``.venv/bin/python bench/model_stream.py [--frames 150] [--members 3]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from model.checkpoint import read_metadata
from model.dual_branch import DualBranchConfig, DualBranchModel
from model.encoders.frame import SimCNNEncoder
from model.ensemble import DualBranchEnsemble
from model.info import SLOTS_TIMED, default_model

SHIPPED = Path(__file__).resolve().parents[1] / "model" / "checkpoints" / "default" / "model.safetensors"


def per_frame_ms(fn: Callable[[int], object], frames: range) -> float:
    """Median wall time of ``fn(t)`` over ``frames`` [ms]."""
    times = []
    for t in frames:
        start = time.perf_counter()
        fn(t)
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=150, help="frames streamed after the window has filled")
    parser.add_argument("--members", type=int, default=3, help="members of the timed ensemble")
    args = parser.parse_args()
    torch.set_num_threads(1)
    model = default_model(DualBranchConfig()).eval()
    w = model.config.window
    x = torch.randn(w + args.frames, model.config.input_dim, generator=torch.Generator().manual_seed(0))
    timed = range(w, w + args.frames)

    def streamed(step: Callable[[torch.Tensor], object]) -> float:
        model.reset()
        for t in range(w):
            step(x[t])
        return per_frame_ms(lambda t: step(x[t]), timed)

    step_ms = streamed(model.step)
    prob_ms = streamed(model.step_probability)
    with torch.inference_mode():  # what a model without a cache must do: the whole prefix again every frame
        recompute_ms = per_frame_ms(lambda t: model(x[None, max(0, t - 2 * w): t + 1]), timed[:30])
    enc = SimCNNEncoder()
    imgs = np.random.default_rng(0).integers(0, 256, (50, 112, 112, 3), dtype=np.uint8)
    simcnn_ms = per_frame_ms(lambda i: enc.encode(imgs[i]), range(len(imgs)))
    print(f"paper configuration {model.config.input_dim} → {model.config.hidden_dim}, W {w}, "
          f"{model.config.num_heads} heads, 1 thread; median ms per frame")
    print(f"stream step (P + similarities) {step_ms:8.3f} ms/frame")
    print(f"stream step_probability        {prob_ms:8.3f} ms/frame   ratio to step {prob_ms / step_ms:5.2f}")
    print(f"recompute over 2W frames       {recompute_ms:8.3f} ms/frame   ratio recompute/step "
          f"{recompute_ms / step_ms:6.1f}x")
    print(f"simcnn encode 112²             {simcnn_ms:8.3f} ms/frame")
    print("target: step_probability (the closed loop's step) <= 0.5 ms (noisy on a loaded machine; ratios compare)")
    ensemble_rows(args.frames, args.members)


def ensemble_rows(frames: int, members: int) -> None:
    """One model of the shipped pixel model's shape against an ensemble of ``members`` of it, streamed."""
    cfg = DualBranchConfig(**read_metadata(SHIPPED)["config"])
    text = torch.zeros(cfg.num_classes, cfg.text_dim)
    models = []
    for seed in range(members):
        torch.manual_seed(seed)
        models.append(DualBranchModel(cfg, text).eval())
    ensemble = DualBranchEnsemble(models).eval()
    g = torch.Generator().manual_seed(1)
    slots = torch.randn(cfg.window + frames, SLOTS_TIMED, cfg.object_dim, generator=g) * 0.3
    slots[..., 0] = 1.0
    timed = range(cfg.window, cfg.window + frames)

    def streamed(reset: Callable[[], object], step: Callable[[torch.Tensor], float]) -> tuple[float, list[float]]:
        reset()
        probs = [step(slots[t]) for t in range(cfg.window)]
        ms = per_frame_ms(lambda t: probs.append(step(slots[t])), timed)
        return ms, probs

    def looped(objects: torch.Tensor) -> float:
        return sum(m.step_probability(None, objects) for m in models) / members

    def reset_all() -> None:
        for m in models:
            m.reset()

    one_ms, _ = streamed(models[0].reset, lambda o: models[0].step_probability(None, o))
    fused_ms, fused = streamed(ensemble.reset, lambda o: ensemble.step_probability(None, o))
    loop_ms, loop = streamed(reset_all, looped)
    gap = max(abs(a - b) for a, b in zip(fused, loop))
    print(f"shipped pixel model's shape: {cfg.object_dim} per slot, {SLOTS_TIMED} filled slots, D {cfg.hidden_dim}, "
          f"W {cfg.window}, {cfg.num_heads} heads, 1 thread; median ms per frame")
    print(f"one model step_probability     {one_ms:8.3f} ms/frame")
    print(f"ensemble of {members}, one batched step {fused_ms:8.3f} ms/frame   ratio to one model {fused_ms / one_ms:5.2f}")
    print(f"ensemble of {members}, member by member {loop_ms:8.3f} ms/frame   ratio to one model {loop_ms / one_ms:5.2f}")
    print(f"largest |P batched - P member by member| over {len(fused)} frames: {gap:.2e}")


if __name__ == "__main__":
    main()
