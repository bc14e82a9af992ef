"""The state estimator: what the object-list sensor reads, estimated per detected object from pixels alone.

The pixel model's object slots carry box geometry over time and a crop feature (:mod:`model.objects`); the
perception-free ``objects`` reference reads range, range rate, lateral offset, lateral speed and lamp flags off an
object-list sensor instead. Trained end to end on clip labels, the temporal model does not learn to read box
looming as an inverse time to contact (``bench/RESULTS-notes.md``, third round: 0.33 s of lead on box geometry and
crops alone). This encoder is that missing step, supervised per object and per frame: a small MLP maps a filled
pixel slot — its :data:`~model.objects.GEOMETRY_FIELDS`, its crop feature and the ego's own speed and acceleration
(a car's CAN bus; they tell a stationary target's range rate) — to the sensor layout of
:func:`model.objects.sensor_features`: range/50, lateral/5, range rate/10, lateral speed/3 and the probabilities of
a lit brake light and left and right indicator. :func:`model.pretrain.pretrain_state` fits it on the clips' exact
relative states (``object_truth``), which only training sees; online it reads boxes and crops, never depth, speed
or TTC. The weights ship inside each checkpoint that uses them (``encoder.state.*``).

One fit's estimates depend on its draw (fold split, initialisation, shuffling), and the closed loop amplifies the
difference: two draws of one recipe avoided 24/41 and 13/41 validation crashes (``bench/RESULTS-notes.md``). A
:class:`StateEnsemble` averages the raw outputs (scaled readings and lamp logits) of members fitted with different
seeds (``pretrain.state_members``); its state dict prefixes each member's tensors with ``members.<i>.``, and a
single :class:`StateNet`'s keeps its own names.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import cast

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from envs.camera.detector import CLASSES
from model.encoders.crop import CROP_DIM
from model.encoders.frame import load_into, load_state_dict_file
from model.objects import EGO_DIM, EGO_SCALE, GEOMETRY_DIM, GEOMETRY_FIELDS, SENSOR_DIM

STATE_IN = GEOMETRY_DIM + CROP_DIM + EGO_DIM
"""Inputs per filled slot: geometry, crop feature, ego speed and acceleration (scaled by :data:`EGO_SCALE`)."""
STATE_OUT = 7
"""Outputs: four scaled kinematic readings and three lamp logits."""
STATE_SCALE = np.array((50.0, 5.0, 10.0, 3.0), dtype=np.float32)
"""Scale of range, lateral offset, range rate and lateral speed, as in :func:`model.objects.sensor_features`."""
_CLASS0 = GEOMETRY_FIELDS.index(f"class_{CLASSES[0]}")


class StateNet(nn.Module):
    """Standardised slot row (:data:`STATE_IN`) → :data:`STATE_OUT` (kinematics scaled, lamps as logits)."""

    mean: torch.Tensor
    std: torch.Tensor

    def __init__(self, hidden: int = 256) -> None:
        super().__init__()
        self.hidden = hidden
        self.register_buffer("mean", torch.zeros(STATE_IN))
        self.register_buffer("std", torch.ones(STATE_IN))
        self.body = nn.Sequential(nn.Linear(STATE_IN, hidden), nn.GELU(), nn.Linear(hidden, hidden), nn.GELU(),
                                  nn.Linear(hidden, STATE_OUT))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body((x - self.mean) / self.std)


class StateEnsemble(nn.Module):
    """The mean of its members' raw :class:`StateNet` outputs (scaled readings and lamp logits)."""

    def __init__(self, members: list[StateNet]) -> None:
        super().__init__()
        self.members = nn.ModuleList(members)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.stack([m(x) for m in self.members]).mean(0)

    def frozen(self) -> Callable[[torch.Tensor], torch.Tensor]:
        """:meth:`forward` on a snapshot of the parameters, all members in one batched pass (three ``baddbmm``
        instead of a pass per member: the closed loop calls it every frame on a few rows, where each op's overhead
        is the cost); the module itself when the members' widths differ."""
        members = [cast(StateNet, m) for m in self.members]
        if len({m.hidden for m in members}) != 1:
            return self

        def stack(get: Callable[[StateNet], torch.Tensor]) -> torch.Tensor:
            return torch.stack([get(m).detach().clone() for m in members])

        mean, std = stack(lambda m: m.mean)[:, None], stack(lambda m: m.std)[:, None]
        weights = [stack(lambda m, i=i: m.body[i].weight.T) for i in (0, 2, 4)]  # type: ignore[misc]  # layer index bound per lambda
        biases = [stack(lambda m, i=i: m.body[i].bias)[:, None] for i in (0, 2, 4)]  # type: ignore[misc]

        def forward(x: torch.Tensor) -> torch.Tensor:
            h = F.gelu(torch.baddbmm(biases[0], (x[None] - mean) / std, weights[0]))
            h = F.gelu(torch.baddbmm(biases[1], h, weights[1]))
            return torch.baddbmm(biases[2], h, weights[2]).mean(0)

        return forward


def _net_for(state: dict[str, torch.Tensor] | None) -> StateNet | StateEnsemble:
    """An untrained net of the stored shape: one :class:`StateNet`, or a :class:`StateEnsemble` of as many members
    as ``members.<i>.`` prefixes, each as wide as its stored first layer."""
    state = state or {}

    def width(prefix: str) -> int:
        first = state.get(f"{prefix}body.0.weight")
        return int(first.shape[0]) if first is not None and first.ndim == 2 else 256

    members = sorted({int(k.split(".")[1]) for k in state if k.startswith("members.") and k.split(".")[1].isdigit()})
    if not members:
        return StateNet(width(""))
    return StateEnsemble([StateNet(width(f"members.{i}.")) for i in range(members[-1] + 1)])


class StateEstimator:
    """Frozen :class:`StateNet` or :class:`StateEnsemble` (a weights file or a checkpoint's state dict).

    :attr name: ``"state"``
    """

    name = "state"

    def __init__(self, weights: str | Path | None = None, state_dict: dict[str, torch.Tensor] | None = None,
                 net: StateNet | StateEnsemble | None = None) -> None:
        state = state_dict if state_dict is not None else load_state_dict_file(weights) if weights else None
        if net is None:  # the stored shape: members and hidden widths
            net = _net_for(state)
        if state is not None:
            load_into(net, state, "checkpoint" if state_dict is not None else str(weights))
        self.net = net.eval()
        self._forward = net.frozen() if isinstance(net, StateEnsemble) else net

    @property
    def members(self) -> int:
        """How many fits the estimates average (1 for a single :class:`StateNet`)."""
        return len(self.net.members) if isinstance(self.net, StateEnsemble) else 1

    def state_dict(self) -> dict[str, torch.Tensor]:
        return self.net.state_dict()

    def slots(self, pixel: np.ndarray, ego: np.ndarray) -> np.ndarray:
        """Sensor-layout slots ``…×K×SENSOR_DIM`` from pixel slots ``…×K×(GEOMETRY_DIM + CROP_DIM)`` and the ego's
        speed and acceleration ``…×2`` (m/s, m/s², one row per frame); empty slots (channel 0 = 0) stay zero."""
        pixel = np.asarray(pixel, dtype=np.float32)
        ego = np.broadcast_to(np.asarray(ego, dtype=np.float32) / EGO_SCALE, (*pixel.shape[:-2], EGO_DIM))
        out = np.zeros((*pixel.shape[:-1], SENSOR_DIM), dtype=np.float32)
        filled = pixel[..., 0] > 0
        if not filled.any():
            return out
        rows = pixel[filled]
        ego_rows = np.broadcast_to(ego[..., None, :], (*pixel.shape[:-1], EGO_DIM))[filled]
        with torch.inference_mode():
            est = self._forward(torch.from_numpy(np.concatenate((rows, ego_rows), axis=1))).numpy()
        block = np.zeros((len(rows), SENSOR_DIM), dtype=np.float32)
        block[:, 0] = 1.0
        block[:, 1:5] = est[:, :4]
        block[:, 5:8] = 1.0 / (1.0 + np.exp(-np.clip(est[:, 4:], -30.0, 30.0)))
        block[:, 8:] = rows[:, _CLASS0:_CLASS0 + len(CLASSES)]
        out[filled] = block
        return out
