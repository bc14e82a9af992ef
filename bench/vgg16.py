"""VGG-16 fc7 per 224² frame: the encoder as it runs here against plain eager fp32 torchvision, in this process.

    .venv/bin/python bench/vgg16.py [--threads 2] [--frames 6] [--compile] [--all]

Weights are torchvision's own seeded initialisation in its real layout (the released weights are not needed to time
or to compare precisions). Every variant encodes the same frames; each line prints ms per frame (median over the
frames, after one warm-up), its ratio to eager fp32 and the fc7 cosine similarity to eager fp32 (worst frame).
``--all`` also times the variants this machine would not choose (bf16 without native bf16 is emulated and slow);
``--compile`` adds ``torch.compile`` of the chosen variant (its compile time is printed separately).
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from model.encoders.compute import Compute, choose_compute, cpu_has_native_bf16
from model.encoders.frame import Vgg16Fc7


def synthetic_weights(folder: Path) -> Path:
    """torchvision's seeded VGG-16 initialisation saved in its real key layout."""
    from torchvision.models import vgg16

    torch.manual_seed(0)
    path = folder / "vgg16-397923af.pth"
    torch.save(vgg16(weights=None).state_dict(), path)
    return path


def time_encode(enc: Vgg16Fc7, frames: np.ndarray) -> tuple[float, np.ndarray]:
    """(median ms per frame, fc7 of every frame); one warm-up frame first."""
    enc.encode(frames[0])
    times, feats = [], []
    for frame in frames:
        start = time.perf_counter()
        feats.append(enc.encode(frame)[0])
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times), np.stack(feats)


def cosine(a: np.ndarray, b: np.ndarray) -> float:
    """Worst per-row cosine similarity."""
    num = (a * b).sum(1)
    return float((num / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))).min())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--frames", type=int, default=6)
    parser.add_argument("--compile", action="store_true", help="also time torch.compile of the chosen variant")
    parser.add_argument("--all", action="store_true", help="also time variants this machine would not choose")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    frames = np.random.default_rng(0).integers(0, 256, (args.frames, 224, 224, 3), dtype=np.uint8)
    chosen = choose_compute()
    print(f"torch {torch.__version__}, {args.threads} threads, cuda {torch.cuda.is_available()}, "
          f"native CPU bf16 {cpu_has_native_bf16()}, chosen {chosen.as_dict()}")
    with tempfile.TemporaryDirectory() as tmp:
        path = synthetic_weights(Path(tmp))
        variants = {"eager fp32 (reference)": Compute("cpu", "fp32", channels_last=False),
                    "chosen": chosen}
        if args.all:
            variants["cpu fp32 channels-last"] = Compute("cpu", "fp32", channels_last=True)
            variants["cpu bf16 channels-last"] = Compute("cpu", "bf16", channels_last=True)
        encoders = {name: Vgg16Fc7(path, compute) for name, compute in variants.items()}
        ref_ms, ref = time_encode(encoders["eager fp32 (reference)"], frames)
        for name, enc in encoders.items():
            ms, feats = (ref_ms, ref) if name.startswith("eager") else time_encode(enc, frames)
            print(f"{name:28s} {ms:9.1f} ms/frame   ratio to eager fp32 {ms / ref_ms:5.2f}   "
                  f"fc7 cosine {cosine(feats, ref):.6f}")
        if args.compile:
            enc = encoders["chosen"]
            start = time.perf_counter()
            enc._net = torch.compile(enc._net)  # type: ignore[assignment]  # a compiled module behaves as one
            enc.encode(frames[0])
            compile_s = time.perf_counter() - start
            ms, feats = time_encode(enc, frames)
            print(f"{'chosen + torch.compile':28s} {ms:9.1f} ms/frame   ratio to eager fp32 {ms / ref_ms:5.2f}   "
                  f"fc7 cosine {cosine(feats, ref):.6f}   (compile {compile_s:.0f} s)")
    print(f"target: <= 40 ms per frame on 2 threads ({os.cpu_count()} CPUs here; timings are noisy on a loaded "
          "machine, the ratios are what compare)")


if __name__ == "__main__":
    main()
