"""Frame encoders: uint8 RGB frames (N×H×W×3) → per-frame features (N×D float32).

* ``vgg16`` — torchvision VGG-16, output of fc7 (before its ReLU, as in the released DAD/CCD/A3D features) in eval mode
  (the paper's extractor leaves dropout on), Resize(256) → CenterCrop(224) → ImageNet normalisation. 4096-d. Weights:
  a given file, else torchvision's cache (``$TORCH_HOME/hub/checkpoints/vgg16-397923af.pth``). It runs where
  :func:`model.encoders.compute.choose_compute` says: on a GPU when one is visible, in bf16 autocast with channels-last
  on a CPU with native bf16 (about 33 ms per 224² frame on 2 threads of an AMX CPU), eager fp32 elsewhere;
  ``bench/vgg16.py`` measures it against eager fp32.
* ``simcnn`` — a small frozen CNN for simulator frames at 112×112: five strided 3×3 convolutions with ReLU and a 4×4
  spatial average pool, 1024-d, weights from a fixed seed (random convolutional features keep where things are in the
  image — which is what a rendered lead vehicle's growth looks like) or from a file.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from pathlib import Path

import cv2
import numpy as np
import torch
from torch import nn

from envs.errors import InputError
from model.encoders.compute import SMALL_CNN_COMPUTE, Compute, choose_compute

IMAGENET_MEAN = np.array([0.485, 0.456, 0.406], dtype=np.float32)
IMAGENET_STD = np.array([0.229, 0.224, 0.225], dtype=np.float32)
VGG16_FILE = "vgg16-397923af.pth"


def load_state_dict_file(path: str | Path) -> dict[str, torch.Tensor]:
    """A state dict from ``.safetensors`` or a ``torch.save`` file (``weights_only=True``); InputError on failure."""
    path = Path(path)
    if not path.is_file():
        raise InputError("weights file not found", file=str(path))
    try:
        if path.suffix == ".safetensors":
            from safetensors.torch import load_file

            state = load_file(str(path))
        else:
            state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:
        raise InputError(f"cannot read weights: {err}", file=str(path)) from None
    if isinstance(state, dict) and "state_dict" in state and isinstance(state["state_dict"], dict):
        state = state["state_dict"]
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise InputError("not a state dict of tensors", file=str(path))
    return state


def load_into(module: nn.Module, state: dict[str, torch.Tensor], path: str | Path, assign: bool = False) -> None:
    """``load_state_dict(strict=True)`` with mismatches reported as one InputError line.

    :param assign: take the given tensors as the parameters (for a module built on the meta device)
    """
    try:
        module.load_state_dict(state, strict=True, assign=assign)
    except RuntimeError as err:
        first = str(err).strip().splitlines()
        raise InputError(f"weights do not fit {type(module).__name__}: {' '.join(first[:3])[:300]}",
                         file=str(path)) from None


class FrameEncoder(ABC):
    """Frames → features, deterministic, in eval mode.

    :attr name: encoder name as stored in checkpoints
    :attr dim: feature size
    """

    name: str
    dim: int
    compute: Compute = Compute("cpu", "fp32", channels_last=False)  # plain eager fp32 unless an encoder chooses

    @abstractmethod
    def preprocess(self, frames: np.ndarray) -> torch.Tensor:
        """N×H×W×3 uint8 → N×3×h×w float tensor."""

    @abstractmethod
    def network(self) -> nn.Module:
        """The torch module applied to :meth:`preprocess` output."""

    @torch.inference_mode()
    def encode(self, frames: np.ndarray) -> np.ndarray:
        """N×H×W×3 uint8 RGB (or one H×W×3 frame) → N×dim float32."""
        frames = np.asarray(frames)
        if frames.ndim == 3:
            frames = frames[None]
        if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != np.uint8:
            raise InputError(f"frames must be uint8 N×H×W×3 RGB (got {frames.dtype} {frames.shape})", field="frames")
        x = self.compute.input(self.preprocess(frames))
        with self.compute.autocast():
            out = self.network()(x)
        return out.float().cpu().numpy()

    def info(self) -> dict[str, object]:
        """What ``results.json`` records of the encoder: ``{encoder, device, precision, channels_last}``."""
        return {"encoder": self.name, **self.compute.as_dict()}


class Vgg16Fc7(FrameEncoder):
    """VGG-16 fc7 features (4096-d).

    :param weights: torchvision's ``vgg16-397923af.pth`` or a safetensors copy (None: torchvision's cache)
    :param compute: device, precision and layout (None: :func:`~model.encoders.compute.choose_compute`)
    """

    name = "vgg16"
    dim = 4096

    def __init__(self, weights: str | Path | None = None, compute: Compute | None = None) -> None:
        from torchvision.models import vgg16

        path = Path(weights) if weights else Path(torch.hub.get_dir()) / "checkpoints" / VGG16_FILE
        if not path.is_file():
            raise InputError(
                "VGG-16 weights not found; pass a file (torchvision's vgg16-397923af.pth, or a safetensors copy) or "
                "place it in torchvision's cache", file=str(path), field="vgg16 weights")
        with torch.device("meta"):  # no point initialising 138 M parameters that the file replaces
            net = vgg16(weights=None)
        load_into(net, {k: v.float() for k, v in load_state_dict_file(path).items()}, path, assign=True)
        # features → avgpool → flatten → fc6, ReLU, Dropout, fc7 (pre-ReLU)
        net.classifier = net.classifier[:4]
        self.compute = compute or choose_compute()
        self._net = self.compute.prepare(net.eval())
        self.weights_path = path

    def network(self) -> nn.Module:
        return self._net

    def preprocess(self, frames: np.ndarray) -> torch.Tensor:
        out = []
        for frame in frames:
            h, w = frame.shape[:2]
            scale = 256.0 / min(h, w)
            nh, nw = max(224, round(h * scale)), max(224, round(w * scale))
            img = cv2.resize(frame, (nw, nh), interpolation=cv2.INTER_LINEAR)
            top, left = (nh - 224) // 2, (nw - 224) // 2
            img = img[top:top + 224, left:left + 224].astype(np.float32) / 255.0
            out.append((img - IMAGENET_MEAN) / IMAGENET_STD)
        return torch.from_numpy(np.stack(out)).permute(0, 3, 1, 2).contiguous()


class SimCNN(nn.Module):
    """Small CNN for 112×112 simulator frames → 1024-d (64 channels × 4×4 pooled cells)."""

    def __init__(self) -> None:
        super().__init__()
        chans = (3, 8, 16, 32, 48, 64)
        layers: list[nn.Module] = []
        for cin, cout in zip(chans[:-1], chans[1:]):
            layers += [nn.Conv2d(cin, cout, 3, stride=2, padding=1), nn.ReLU()]
        self.body = nn.Sequential(*layers)
        self.pool = nn.AdaptiveAvgPool2d(4)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.pool(self.body(x)).flatten(1)


class SimCNNEncoder(FrameEncoder):
    """Frozen :class:`SimCNN`: seeded He initialisation, or weights from a file / a checkpoint's state dict."""

    name = "simcnn"
    dim = 1024
    size = 112
    compute = SMALL_CNN_COMPUTE

    def __init__(self, weights: str | Path | None = None, seed: int = 0,
                 state_dict: dict[str, torch.Tensor] | None = None) -> None:
        net = SimCNN()
        if state_dict is not None:
            load_into(net, state_dict, "checkpoint")
        elif weights:
            load_into(net, load_state_dict_file(weights), weights)
        else:
            gen = torch.Generator().manual_seed(seed)
            with torch.no_grad():
                for mod in net.modules():
                    if isinstance(mod, nn.Conv2d):
                        fan_in = mod.in_channels * mod.kernel_size[0] * mod.kernel_size[1]
                        mod.weight.copy_(torch.randn(mod.weight.shape, generator=gen) * (2.0 / fan_in) ** 0.5)
                        mod.bias.zero_()  # type: ignore[union-attr]  # every conv here has a bias
        self._net = self.compute.prepare(net.eval())

    def network(self) -> nn.Module:
        return self._net

    def state_dict(self) -> dict[str, torch.Tensor]:
        return self.compute.plain_state_dict(self._net)

    def preprocess(self, frames: np.ndarray) -> torch.Tensor:
        imgs = [cv2.resize(f, (self.size, self.size), interpolation=cv2.INTER_AREA) for f in frames]
        x = np.stack(imgs).astype(np.float32) / 127.5 - 1.0
        return torch.from_numpy(x).permute(0, 3, 1, 2).contiguous()


def get_frame_encoder(name: str, weights: str | Path | None = None, **kw: object) -> FrameEncoder:
    """``vgg16`` or ``simcnn`` (``weights``: optional file; ``TESTBED_VGG16_WEIGHTS`` is the vgg16 fallback)."""
    if name == "vgg16":
        return Vgg16Fc7(weights or os.environ.get("TESTBED_VGG16_WEIGHTS") or None)
    if name == "simcnn":
        return SimCNNEncoder(weights, **kw)  # type: ignore[arg-type]
    raise InputError(f"unknown frame encoder {name!r} (use vgg16 or simcnn)", field="encoder")
