"""Cost of a Dual-Branch model: parameters, FLOPs per frame (torch.utils.flop_counter) and streaming time per step."""

from __future__ import annotations

import time

import torch
from torch.utils.flop_counter import FlopCounterMode

from model.dual_branch import DualBranchConfig, DualBranchModel
from model.ensemble import AnyDualBranch

PAPER_PARAMS_M = 2.10
PAPER_MFLOPS = 42.9


def count_parameters(model: AnyDualBranch) -> int:
    """Trainable parameters (the text-bank buffer is not counted)."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


def flops_per_frame(model: AnyDualBranch, frames: int | None = None) -> float:
    """FLOPs of one batch forward over ``frames`` frames (default: the window), divided by the frames.

    The flop counter counts matrix products (2 FLOPs per multiply-add), not elementwise work.
    """
    t = frames or model.config.window
    x = torch.zeros(1, t, model.config.input_dim) if model.config.input_dim else None
    counter = FlopCounterMode(display=False)
    model.eval()
    with torch.no_grad(), counter:
        model(x, _slots(model, (1, t)))
    return counter.get_total_flops() / t


SLOTS_TIMED = 3
"""Filled object slots per frame when an object model is counted or timed (a typical scene: a lead and two
neighbours)."""


def _slots(model: AnyDualBranch, lead: tuple[int, ...], generator: torch.Generator | None = None) -> torch.Tensor | None:
    """``lead``×:data:`SLOTS_TIMED`×object_dim slots, every one filled (channel 0 = 1), or None for a frame-only
    model."""
    dim = model.config.object_dim
    if not dim:
        return None
    slots = torch.randn(*lead, SLOTS_TIMED, dim, generator=generator) if generator is not None else \
        torch.zeros(*lead, SLOTS_TIMED, dim)
    slots[..., 0] = 1.0
    return slots


def streaming_ms_per_step(model: AnyDualBranch, steps: int = 200, seed: int = 0, threads: int = 1) -> float:
    """Mean wall time of :meth:`DualBranchModel.step` [ms] with a full window of history, on ``threads`` threads.

    One thread by default: a step is a handful of small matrix-vector products, which extra threads only slow down
    on a shared CPU.
    """
    previous = torch.get_num_threads()
    torch.set_num_threads(threads)
    try:
        return _time_steps(model, steps, seed)
    finally:
        torch.set_num_threads(previous)


def _time_steps(model: AnyDualBranch, steps: int, seed: int) -> float:
    gen = torch.Generator().manual_seed(seed)
    n = model.config.window + steps
    feats = torch.randn(n, model.config.input_dim, generator=gen) if model.config.input_dim else [None] * n
    slots = _slots(model, (n,), gen)
    objects = [None] * n if slots is None else list(slots)
    model.eval()
    model.reset()
    for f, o in zip(feats[: model.config.window], objects[: model.config.window]):
        model.step(f, o)
    start = time.perf_counter()
    for f, o in zip(feats[model.config.window:], objects[model.config.window:]):
        model.step(f, o)
    return (time.perf_counter() - start) / steps * 1e3


def default_model(config: DualBranchConfig | None = None) -> DualBranchModel:
    """A freshly initialised model (seed 0) with a zero text bank of the config's shape, for cost measurements."""
    config = config or DualBranchConfig()
    torch.manual_seed(0)
    return DualBranchModel(config, torch.zeros(config.num_classes, config.text_dim))


def model_info(model: AnyDualBranch, steps: int = 200) -> dict:
    """``{"params", "mflops_per_frame", "stream_ms_per_step", "paper_params_m", "paper_mflops"}``."""
    return {"params": count_parameters(model), "mflops_per_frame": flops_per_frame(model) / 1e6,
            "stream_ms_per_step": streaming_ms_per_step(model, steps), "paper_params_m": PAPER_PARAMS_M,
            "paper_mflops": PAPER_MFLOPS}
