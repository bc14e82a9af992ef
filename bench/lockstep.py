"""Lockstep batching (``testbed run --batch-episodes B``): throughput against one episode at a time, in this process.

    .venv/bin/python bench/lockstep.py [--batches 1 4 8] [--episodes 8] [--frames 4] [--threads 1] [--skip-vgg16]

Two measurements, each against B = 1 in the same process (the machine's load cancels in the ratio):

* **pixel, end to end** — the shipped pixel checkpoint with
  ``warning-aeb`` on the first ``--episodes`` episodes of ``scenarios/ccr.yaml``, through ``run_suites`` on one
  worker; baselines are cached by a first pass, so the times are the intervention runs (simulation, dashcam,
  encoders, model, policy). Prints episodes per minute per B, the ratio to B = 1, and checks that every B wrote the
  same results. The shipped third design reads no frame feature: what is batched is the crop encoder, over the
  detected objects of every episode in the batch.
* **vgg16, the anticipator step** — a frame-only Dual-Branch model (4096 → 128) on the VGG-16 fc7 encoder with
  torchvision's seeded weights in the real layout (the released ones are not needed to time), on random 224²
  frames: B forks stepped one by one against one :meth:`~model.anticipator.Anticipator.step_batch` call. A whole
  VGG-16 episode takes minutes on a CPU without native bf16, so only the step is timed; the probabilities of the two
  ways are compared (largest difference printed).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
import torch  # noqa: E402

from envs.suite import load_suites  # noqa: E402
from model.dual_branch import DualBranchConfig, DualBranchModel  # noqa: E402
from model.encoders.frame import Vgg16Fc7  # noqa: E402
from model.learned import LearnedAnticipator  # noqa: E402
from testbed.runner import RunConfig, plan_run, run_plan  # noqa: E402

PIXEL = "model:model/checkpoints/default/model.safetensors"


def pixel_end_to_end(batches: list[int], episodes: int) -> None:
    suites = load_suites(["scenarios/ccr.yaml"])
    with tempfile.TemporaryDirectory(prefix="bench-lockstep-") as tmp:
        config = RunConfig(policy="warning-aeb", anticipator=PIXEL, cache_dir=Path(tmp) / "baselines")
        plan = plan_run(suites, config)
        plan = replace(plan, jobs=plan.jobs[:episodes])
        run_plan(plan, Path(tmp) / "warm")  # baselines cached, the model loaded: not timed
        rates, docs = {}, {}
        for b in batches:
            start = time.perf_counter()
            doc = run_plan(plan, Path(tmp) / f"b{b}", batch_episodes=b)
            wall = time.perf_counter() - start
            rates[b] = len(plan.jobs) / wall * 60.0
            docs[b] = json.dumps(doc["episodes"], sort_keys=True)
            print(f"pixel   B={b:<2d} {len(plan.jobs)} episodes in {wall:6.1f} s: {rates[b]:6.1f} episodes/min   "
                  f"ratio to B=1 {rates[b] / rates[batches[0]]:.2f}")
        same = all(d == docs[batches[0]] for d in docs.values())
        print(f"pixel   results identical for every B: {same}")


def vgg16_step(batches: list[int], frames_per_b: int) -> None:
    from bench.vgg16 import synthetic_weights  # torchvision's seeded initialisation in the real layout

    torch.manual_seed(0)
    model = DualBranchModel(DualBranchConfig(input_dim=4096, hidden_dim=128, num_heads=4),
                            torch.randn(2, 384)).eval()
    with tempfile.TemporaryDirectory(prefix="bench-lockstep-") as tmp:
        encoder = Vgg16Fc7(synthetic_weights(Path(tmp)))
        base = LearnedAnticipator(model, encoder, 20, "vgg16-bench")
        rng = np.random.default_rng(0)
        per_frame = {}
        for b in batches:
            frames = rng.integers(0, 256, (frames_per_b, b, 224, 224, 3), dtype=np.uint8)
            singles, batched = [base.fork() for _ in range(b)], [base.fork() for _ in range(b)]
            for a in singles + batched:
                a.model.reset()
            one, many, diff = [], [], 0.0
            for t in range(frames_per_b):
                start = time.perf_counter()
                p1 = [a.step(frames[t, i], None) for i, a in enumerate(singles)]  # type: ignore[arg-type]
                one.append((time.perf_counter() - start) / b)
                start = time.perf_counter()
                p2 = base.step_batch(batched, list(frames[t]), [None] * b)  # type: ignore[list-item]
                many.append((time.perf_counter() - start) / b)
                diff = max(diff, float(np.max(np.abs(np.array(p1) - np.array(p2)))))
            per_frame[b] = (statistics.median(one) * 1e3, statistics.median(many) * 1e3)
            print(f"vgg16   B={b:<2d} one by one {per_frame[b][0]:8.1f} ms/frame   batched {per_frame[b][1]:8.1f} "
                  f"ms/frame   throughput ratio {per_frame[b][0] / per_frame[b][1]:.2f}   largest |dP| {diff:.1e}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", type=int, nargs="+", default=[1, 4, 8])
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--frames", type=int, default=4, help="vgg16: timed steps per B")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--skip-vgg16", action="store_true")
    parser.add_argument("--skip-pixel", action="store_true")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    batches = sorted(set(args.batches) | {1})
    print(f"torch {torch.__version__}, {args.threads} thread(s)")
    if not args.skip_pixel:
        pixel_end_to_end(batches, args.episodes)
    if not args.skip_vgg16:
        vgg16_step(batches, args.frames)


if __name__ == "__main__":
    main()
