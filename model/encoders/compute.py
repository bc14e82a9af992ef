"""Where and in which precision a frame encoder runs: chosen once at load time from what the machine offers.

* CUDA when a GPU is visible (bf16 autocast where the GPU supports it, fp16 otherwise); on the CPU bf16 autocast
  only where the CPU computes bf16 natively (AVX-512 BF16 or AMX, detected at run time): elsewhere bf16 is emulated
  and several times slower than fp32, so fp32 is kept. Convolutions run channels-last (oneDNN's and cuDNN's fast
  layout for bf16/fp16) except in CPU fp32, where it measured no faster than plain NCHW on an AVX2 CPU (0.83x, 1.47x
  and 1.56x eager in three noisy runs of ``bench/vgg16.py``), so the fallback is eager fp32 itself.
* ``TESTBED_ENCODER_PRECISION`` (``auto`` | ``fp32`` | ``bf16`` | ``fp16``) and ``TESTBED_ENCODER_DEVICE``
  (``auto`` | ``cpu`` | ``cuda``) override the choice, e.g. ``fp32`` to get bytes that are the same on every machine.
"""

from __future__ import annotations

import contextlib
import os
from dataclasses import dataclass
from typing import ContextManager

import torch
from torch import nn

from envs.errors import InputError

PRECISIONS = ("auto", "fp32", "bf16", "fp16")
DEVICES = ("auto", "cpu", "cuda")
PRECISION_ENV = "TESTBED_ENCODER_PRECISION"
DEVICE_ENV = "TESTBED_ENCODER_DEVICE"
_DTYPES = {"bf16": torch.bfloat16, "fp16": torch.float16}


def cpu_has_native_bf16() -> bool:
    """Whether this CPU computes bf16 in hardware (AVX-512 BF16 or AMX tiles), as PyTorch detects it."""
    probes = ("_is_avx512_bf16_supported", "_is_amx_tile_supported")
    return any(bool(getattr(torch.cpu, name, lambda: False)()) for name in probes)


@dataclass(frozen=True)
class Compute:
    """How a network runs.

    :param device: ``cpu`` or ``cuda``
    :param precision: ``fp32`` (no autocast), ``bf16`` or ``fp16`` (autocast to that type; outputs back to fp32)
    :param channels_last: convolutions in NHWC memory layout
    """

    device: str = "cpu"
    precision: str = "fp32"
    channels_last: bool = True

    def autocast(self) -> ContextManager[object]:
        """The autocast context of this precision (a no-op for fp32)."""
        if self.precision == "fp32":
            return contextlib.nullcontext()
        return torch.autocast(self.device, dtype=_DTYPES[self.precision])

    def prepare(self, net: nn.Module) -> nn.Module:
        """``net`` moved to the device and, with :attr:`channels_last`, to NHWC (in place; returned)."""
        net = net.to(self.device)
        return net.to(memory_format=torch.channels_last) if self.channels_last else net

    def input(self, x: torch.Tensor) -> torch.Tensor:
        """A preprocessed N×3×H×W batch on the device in the network's layout."""
        x = x.to(self.device, non_blocking=True)
        return x.contiguous(memory_format=torch.channels_last) if self.channels_last else x

    @staticmethod
    def plain_state_dict(net: nn.Module) -> dict[str, torch.Tensor]:
        """``net``'s state dict in plain contiguous layout (a channels-last network's weights are not; safetensors
        and digests want the same bytes whatever the layout it runs in)."""
        return {k: v.contiguous() for k, v in net.state_dict().items()}

    def as_dict(self) -> dict[str, object]:
        """What ``results.json`` records: ``{device, precision, channels_last}``."""
        return {"device": self.device, "precision": self.precision, "channels_last": self.channels_last}


SMALL_CNN_COMPUTE = Compute("cpu", "fp32", channels_last=True)
"""Where the small CNNs (``simcnn``, the crop encoder) run: eager fp32, channels-last. Their convolutions are a few
MFLOPs, so the cost is per-call overhead, and NHWC spares oneDNN a layout reorder per layer: 0.66 → 0.44 ms per 112²
simcnn frame and 0.81 → 0.66 ms for three crops on one thread (outputs within 1e-6 of NCHW)."""


def choose_compute(precision: str | None = None, device: str | None = None) -> Compute:
    """The fastest accurate setting this machine offers, or the one asked for (arguments, else the environment).

    :param precision: ``auto`` | ``fp32`` | ``bf16`` | ``fp16`` (``auto``: see the module docstring)
    :param device: ``auto`` | ``cpu`` | ``cuda``
    """
    precision = (precision or os.environ.get(PRECISION_ENV) or "auto").lower()
    device = (device or os.environ.get(DEVICE_ENV) or "auto").lower()
    if precision not in PRECISIONS:
        raise InputError(f"unknown precision {precision!r} (use {', '.join(PRECISIONS)})", field=PRECISION_ENV)
    if device not in DEVICES:
        raise InputError(f"unknown device {device!r} (use {', '.join(DEVICES)})", field=DEVICE_ENV)
    if device == "auto":
        device = "cuda" if torch.cuda.is_available() else "cpu"
    elif device == "cuda" and not torch.cuda.is_available():
        raise InputError("cuda asked for but no GPU is visible", field=DEVICE_ENV)
    if precision == "auto":
        if device == "cuda":
            precision = "bf16" if torch.cuda.is_bf16_supported() else "fp16"
        else:
            precision = "bf16" if cpu_has_native_bf16() else "fp32"
    return Compute(device, precision, channels_last=device == "cuda" or precision != "fp32")
