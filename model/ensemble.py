"""A deep ensemble of Dual-Branch models: K temporal models of one shape, trained from K seeds on the same clips
and the same validation split, whose probabilities are averaged.

Why: one recipe drawn with three seeds gave operating points that avoid 35, 43 and 20 of the validation suite's 63
crashes (``bench/RESULTS-notes.md``, "Eighth round"); a single draw decides too much. Averaging the members'
probabilities is the standard remedy (Lakshminarayanan et al., 2017): what one member's draw gets wrong the others
rarely share, so spurious spikes and dips shrink while the cues all members learnt stay.

Every read-out is the mean of the members' probabilities: P(accident), each look-ahead head, and the learnt
threshold σ(τ). The logits of :class:`DualBranchOutput` are those of the averaged P (z₀ = 0, z₁ = logit P̄), so
anything that reads probabilities or logits sees one model. The similarities of the text branch are the members'
mean. Streaming keeps one stream per member.
"""

from __future__ import annotations

import math
from typing import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from model.dual_branch import READOUTS, DualBranchConfig, DualBranchModel, DualBranchOutput, check_inputs
from model.objects import kinematic_features

_EPS = 1e-7


def _logit(p: torch.Tensor) -> torch.Tensor:
    p = p.clamp(_EPS, 1.0 - _EPS)
    return torch.log(p) - torch.log1p(-p)


class DualBranchEnsemble(nn.Module):
    """K :class:`DualBranchModel` members of one configuration and one text bank, their probabilities averaged.

    :param members: the trained members (at least two), all with the same config and text embeddings
    :raises ValueError: fewer than two members, or members that differ in shape or text bank
    """

    def __init__(self, members: Sequence[DualBranchModel]) -> None:
        super().__init__()
        if len(members) < 2:
            raise ValueError(f"an ensemble needs at least two members (got {len(members)})")
        first = members[0]
        for i, m in enumerate(members[1:], start=1):
            if m.config != first.config:
                raise ValueError(f"member {i} has another configuration than member 0")
            if not torch.equal(m.text_embeddings, first.text_embeddings):
                raise ValueError(f"member {i} has another text bank than member 0")
        self.members = nn.ModuleList(members)
        self._fused: _FusedStream | None = None

    @property
    def models(self) -> list[DualBranchModel]:
        """The members, typed."""
        return [m for m in self.members if isinstance(m, DualBranchModel)]

    # ------------------------------------------------------------------ what callers read of one model
    @property
    def config(self) -> DualBranchConfig:
        """The members' shared shape."""
        return self.models[0].config

    @property
    def text_embeddings(self) -> torch.Tensor:
        """The members' shared report bank X (C×E)."""
        return self.models[0].text_embeddings

    @property
    def threshold_probability(self) -> float:
        """The mean of the members' learnt thresholds σ(τ)."""
        return float(sum(m.threshold_probability for m in self.models) / len(self.members))

    @property
    def tau(self) -> torch.Tensor:
        """τ of the averaged threshold: σ(τ) = :attr:`threshold_probability`."""
        p = self.threshold_probability
        return torch.tensor(math.log(p) - math.log1p(-p))

    def with_text_embeddings(self, text_embeddings: torch.Tensor) -> "DualBranchEnsemble":
        """Every member with another report bank (:meth:`DualBranchModel.with_text_embeddings`)."""
        return DualBranchEnsemble([m.with_text_embeddings(text_embeddings) for m in self.models]).train(self.training)

    # ------------------------------------------------------------------ batch
    def forward(self, features: torch.Tensor | None, objects: torch.Tensor | None = None) -> DualBranchOutput:
        """The members' batch forwards (:meth:`DualBranchModel.forward`), averaged as the module docstring says."""
        outs = [m(features, objects) for m in self.models]
        probs = torch.stack([o.probs for o in outs]).mean(0)
        logits = torch.stack((torch.zeros_like(probs), _logit(probs)), dim=-1)
        adjusted = torch.stack((logits[..., 0], logits[..., 1] - self.tau), dim=-1)
        sims = torch.stack([o.similarities for o in outs]).mean(0)
        aux = None
        if outs[0].aux is not None:
            aux = _logit(torch.stack([torch.sigmoid(o.aux) for o in outs if o.aux is not None]).mean(0))
        return DualBranchOutput(logits, adjusted, probs, sims, aux)

    # ------------------------------------------------------------------ streaming
    def reset(self) -> None:
        """Start a new stream: in eval mode one batched stream of the members' weights as they are now (stacked
        here, so a later change of the weights needs another reset), in train mode one stream per member."""
        self._fused = None
        if self.training:
            for m in self.models:
                m.reset()
        else:
            with torch.inference_mode():
                self._fused = _FusedStream(self.models)

    def _batched(self) -> "_FusedStream | None":
        """The batched stream to step (eval mode), or None: each member steps its own (train mode)."""
        return None if self.training else self._fused

    @torch.inference_mode()
    def step_probability(self, feature: torch.Tensor | None, objects: torch.Tensor | None = None) -> float:
        """The mean of the members' P(accident) on this frame (:meth:`DualBranchModel.step_probability`)."""
        if self._fused is None and not self.training:
            self.reset()
        fused = self._batched()
        if fused is not None:
            return fused.step(feature, objects)
        return sum(m.step_probability(feature, objects) for m in self.models) / len(self.members)

    @torch.inference_mode()
    def step(self, feature: torch.Tensor | None, objects: torch.Tensor | None = None) -> tuple[float, torch.Tensor]:
        """One frame → (mean P(accident), mean similarities)."""
        prob = self.step_probability(feature, objects)
        return prob, self.last_similarities()

    @torch.inference_mode()
    def last_similarities(self) -> torch.Tensor:
        """The members' mean similarities of the last streamed frame."""
        fused = self._batched()
        if fused is not None:
            return fused.similarities()
        return torch.stack([m.last_similarities() for m in self.models]).mean(0)

    def readout_probability(self, readout: str) -> float:
        """The mean of the members' :meth:`DualBranchModel.readout_probability` for the last step."""
        fused = self._batched()
        if fused is not None:
            return fused.readout(readout)
        return sum(m.readout_probability(readout) for m in self.models) / len(self.members)


def _stack(modules: Sequence[nn.Module | None]) -> tuple[torch.Tensor, torch.Tensor]:
    """K linears → (K×in×out weights, K×1×out biases) for ``torch.baddbmm(bias, x, weight)`` over K×1×in rows."""
    linears = [m for m in modules if isinstance(m, nn.Linear)]
    if len(linears) != len(modules):
        raise TypeError("every member needs a linear layer with a bias here")
    return (torch.stack([lin.weight.t() for lin in linears]).contiguous(),
            torch.stack([lin.bias for lin in linears])[:, None, :].contiguous())


def _linear(x: torch.Tensor, wb: tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
    """K×R×in → K×R×out, each member's own linear."""
    return torch.baddbmm(wb[1], x, wb[0])


class _FusedStream:
    """The streams of K members as one: the same computation as :meth:`DualBranchModel.step_probability`, every
    member's weights stacked along a leading K axis, the key/value rings K×2×H×W×d."""

    def __init__(self, members: list[DualBranchModel]) -> None:
        first = members[0]
        cfg = first.config
        self.members, self.k, self.d = members, len(members), cfg.hidden_dim
        self.heads, self.head_dim, self.window = cfg.num_heads, cfg.hidden_dim // cfg.num_heads, cfg.window
        self.projection = _stack([m.projection for m in members]) if first.projection is not None else None
        self.pool = None
        if first.objects is not None:
            pools = [m.objects for m in members if m.objects is not None]
            self.kinematics = first.objects.kinematics
            self.pool = (_stack([p.embed[0] for p in pools]), _stack([p.embed[2] for p in pools]),
                         _stack([p.score for p in pools]), _stack([p.out for p in pools]))
        self.norm_in = (torch.stack([m.norm_in.weight for m in members]), torch.stack([m.norm_in.bias for m in members]))
        self.norm_out = (torch.stack([m.norm_out.weight for m in members]),
                         torch.stack([m.norm_out.bias for m in members]))
        self.eps_in, self.eps_out = first.norm_in.eps, first.norm_out.eps
        self.qkv = _stack([m.attention.qkv for m in members])
        self.attn_out = _stack([m.attention.out for m in members])
        self.head = _stack([m.head for m in members])
        self.aux_head = _stack([m.aux_head for m in members]) if first.aux_head is not None else None
        filling, full = first.attention.step_biases()  # the slopes depend on the head count alone
        self._filling = [b.expand(self.k, *b.shape).reshape(-1, 1, self.window) for b in filling]
        self._full = [b.expand(self.k, *b.shape).reshape(-1, 1, self.window) for b in full]
        self.kv = torch.zeros(2, self.k, self.heads, self.window, self.head_dim)  # keys, then values
        self.keys_t = self.kv[0].view(-1, self.window, self.head_dim).transpose(1, 2)  # (K·H)×d×W view
        self.values = self.kv[1].view(-1, self.window, self.head_dim)  # (K·H)×W×d view
        self.count = 0
        self.class_sums = torch.zeros(self.k, 2, self.d)
        self.v: torch.Tensor | None = None
        self.aux: torch.Tensor | None = None

    def _pool(self, objects: torch.Tensor) -> torch.Tensor:
        """:class:`model.dual_branch.ObjectPool` of every member: S×F slots → K×D."""
        assert self.pool is not None  # called only for object models
        embed0, embed2, score_wb, out = self.pool
        present = objects[..., 0] > 0.5  # S
        rows = torch.cat((objects, kinematic_features(objects)), dim=-1) if self.kinematics else objects
        e = _linear(F.gelu(_linear(rows.expand(self.k, *rows.shape), embed0)), embed2)  # K×S×D
        if not bool(present.any()):
            return _linear(torch.zeros(self.k, 1, 2 * self.d), out)[:, 0]
        score = _linear(e, score_wb)[..., 0].masked_fill(~present, float("-inf"))  # K×S
        w = torch.softmax(score, dim=-1) * present
        attn = (w[..., None] * e).sum(1)
        peak = e.masked_fill(~present[None, :, None], float("-inf")).amax(dim=1)
        return _linear(torch.cat((attn, peak), dim=-1)[:, None, :], out)[:, 0]

    def step(self, feature: torch.Tensor | None, objects: torch.Tensor | None) -> float:
        """One frame: the members' mean P(accident), computed in double precision from each member's logits."""
        check_inputs(self.members[0].config, feature, objects)
        v = None
        if self.projection is not None:
            x = feature.float().reshape(1, 1, -1).expand(self.k, 1, -1)  # type: ignore[union-attr]  # checked above
            v = _linear(x, self.projection)[:, 0]
        if self.pool is not None:
            pooled = self._pool(objects.float())  # type: ignore[union-attr]  # checked above
            v = pooled if v is None else v + pooled
        assert v is not None
        d = self.d
        ln = F.layer_norm(v, (d,), eps=self.eps_in) * self.norm_in[0] + self.norm_in[1]
        qkv = _linear(ln[:, None, :], self.qkv).view(self.k, 3, self.heads, self.head_dim)
        count, slot = self.count, self.count % self.window
        self.kv[:, :, :, slot] = qkv[:, 1:].transpose(0, 1)
        self.count = count + 1
        bias = self._filling[count] if count < self.window else self._full[slot]
        q = qkv[:, 0].reshape(-1, 1, self.head_dim)  # (K·H)×1×d
        scores = torch.baddbmm(bias, q, self.keys_t, alpha=1.0 / math.sqrt(self.head_dim))
        out = torch.bmm(torch.softmax(scores, dim=-1), self.values).reshape(self.k, 1, d)
        attended = _linear(out, self.attn_out)[:, 0]
        h = F.layer_norm(v + attended, (d,), eps=self.eps_out) * self.norm_out[0] + self.norm_out[1]
        logits = _linear(h[:, None, :], self.head)[:, 0]  # K×2
        self.class_sums.add_(torch.softmax(logits, dim=-1)[:, :, None] * v[:, None, :])
        self.v = v
        if self.aux_head is not None:
            self.aux = torch.sigmoid(_linear(h[:, None, :], self.aux_head)[:, 0])
        margin = (logits[:, 1] - logits[:, 0]).double()
        return float(torch.sigmoid(margin).mean())

    def readout(self, readout: str) -> float:
        """The members' mean look-ahead probability ``readout`` of the last step."""
        if readout == READOUTS[0] or readout not in READOUTS or self.aux is None:
            raise ValueError(f"read-out {readout!r} needs a model with auxiliary heads after a step")
        return float(self.aux[:, READOUTS.index(readout) - 1].mean())

    def similarities(self) -> torch.Tensor:
        """The members' mean similarities of the last step."""
        if self.v is None:
            raise ValueError("no frame streamed since reset()")
        sims = [m._similarities(self.v[i], self.class_sums[i][m.class_source]) for i, m in enumerate(self.members)]
        return torch.stack(sims).mean(0)


AnyDualBranch = DualBranchModel | DualBranchEnsemble
"""What a checkpoint holds: one model, or an ensemble that reads like one."""
