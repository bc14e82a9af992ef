"""The Domain-Enhanced Dual-Branch anticipation model (Guan et al.), made causal and streaming.

Visual branch: per-frame features (T×D_in) → learned projection V (T×D) → LayerNorm → multi-head self-attention that
is **causal** over a window of ``W`` frames (frame t sees frames t-W+1..t) with an ALiBi positional bias (a head-specific
penalty linear in the frame distance; the paper's attention has no positional information and sees the future) →
residual, LayerNorm → linear head: logits O (T×2). The learnable threshold τ shifts the accident logit, z₁ ← z₁ − τ.

Text branch: class embeddings X (C×E) from a report bank (row 0 = non-accident, row 1 = accident, further accident
classes after) projected to D; the visual prompt ``V_attn(t) = norm(Σ_{s≤t} w_s V_s)`` accumulated causally over the
prefix, with class weights ``w_s`` the softmax of O_s (row 0 takes the non-accident probability, every accident row the
accident probability; non-negative weights keep the running sum a stable cone of frames where the paper's raw logits
can flip its sign); ``I = FFN(V_attn + X) + X``; similarities ``S_t = norm(V_t) · norm(I + MLP(I))ᵀ / 0.07``.

Streaming (:meth:`DualBranchModel.reset` / :meth:`DualBranchModel.step`) keeps a key/value ring buffer of the last W
frames and the running prompt sum, so a step costs O(W·D) attention plus the per-frame projections, and equals the
batch forward on the same prefix.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace

import torch
import torch.nn.functional as F
from torch import nn

from model.objects import KINEMATIC_DIM, kinematic_features

AUX_HORIZONS_S = (1.0, 2.0, 3.0)
"""Horizons of the auxiliary look-ahead read-outs: "contact within h seconds" (trained by :mod:`model.train`)."""
READOUTS = ("accident", *(f"within_{h:g}s" for h in AUX_HORIZONS_S))
"""What a checkpoint's warnings may read: the paper's P(accident), or one of the look-ahead heads."""


@dataclass(frozen=True)
class DualBranchConfig:
    """Shape of the model.

    :param input_dim: per-frame feature size of the frame encoder (4096 for VGG-16 fc7)
    :param hidden_dim: D, the model width (512 in the paper)
    :param num_heads: attention heads (D must divide by it)
    :param window: W, frames of history each frame attends to (itself included)
    :param text_dim: E, size of the text-bank embeddings
    :param num_classes: C, rows of the text bank (>= 2)
    :param dropout: dropout on the attention output during training
    :param temperature: similarity temperature (0.07 in the paper)
    :param object_dim: size of one object slot's feature (0 = frame-only, the paper's variant); slot channel 0 is
        1 for a detected object and 0 for an empty slot
    :param aux_dim: auxiliary per-frame read-outs of the hidden state trained on look-ahead targets (0 = none)
    :param kinematics: the object slots are in the sensor layout (:func:`model.objects.sensor_features`, read or
        estimated), and each slot's embedding also sees :func:`model.objects.kinematic_features` of it (inverse time
        to contact, lateral offset at contact, required deceleration); False feeds the slots as they are
    """

    input_dim: int = 4096
    hidden_dim: int = 512
    num_heads: int = 8
    window: int = 50
    text_dim: int = 384
    num_classes: int = 2
    dropout: float = 0.1
    temperature: float = 0.07
    object_dim: int = 0
    aux_dim: int = 0
    kinematics: bool = False

    def __post_init__(self) -> None:
        if self.input_dim < 0 or self.object_dim < 0 or self.aux_dim < 0 or self.input_dim + self.object_dim == 0:
            raise ValueError("input_dim and object_dim must be >= 0, and one of them > 0")
        if self.hidden_dim % self.num_heads:
            raise ValueError(f"hidden_dim {self.hidden_dim} must divide by num_heads {self.num_heads}")
        if self.window < 1 or self.num_classes < 2:
            raise ValueError("window must be >= 1 and num_classes >= 2")
        if self.kinematics and self.object_dim < 5:
            raise ValueError(f"kinematics needs sensor-layout object slots (object_dim >= 5, got {self.object_dim})")

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class DualBranchOutput:
    """Batch forward results, all B×T×…: raw logits O, threshold-adjusted logits, P(accident), similarities S,
    and the auxiliary read-outs (B×T×aux_dim; None without them)."""

    logits: torch.Tensor
    adjusted_logits: torch.Tensor
    probs: torch.Tensor
    similarities: torch.Tensor
    aux: torch.Tensor | None = None

    def readout(self, name: str) -> torch.Tensor:
        """B×T probabilities of read-out ``name`` (:data:`READOUTS`), as
        :meth:`DualBranchModel.readout_probability` gives them frame by frame: P(accident), or the look-ahead head
        "contact within h seconds" (its logits through a sigmoid)."""
        if name == READOUTS[0]:
            return self.probs
        if self.aux is None or name not in READOUTS:
            raise ValueError(f"read-out {name!r} needs a model with auxiliary heads")
        return torch.sigmoid(self.aux[..., READOUTS.index(name) - 1])


class ObjectPool(nn.Module):
    """Object slots (…×K×F, channel 0 = present) → one …×D vector: a per-slot MLP, then attention pooling (a
    learnt score per slot, softmax over the present ones) and max pooling, concatenated and projected. A frame
    without objects gives the projection of zeros. With ``kinematics`` the per-slot MLP also sees
    :func:`model.objects.kinematic_features` of each slot."""

    def __init__(self, object_dim: int, dim: int, kinematics: bool = False) -> None:
        super().__init__()
        self.kinematics = kinematics
        width = object_dim + (KINEMATIC_DIM if kinematics else 0)
        self.embed = nn.Sequential(nn.Linear(width, dim), nn.GELU(), nn.Linear(dim, dim))
        self.score = nn.Linear(dim, 1)
        self.out = nn.Linear(2 * dim, dim)

    def forward(self, objects: torch.Tensor) -> torch.Tensor:
        present = objects[..., 0] > 0.5  # …×K
        rows = torch.cat((objects, kinematic_features(objects)), dim=-1) if self.kinematics else objects
        e = self.embed(rows)  # …×K×D
        score = self.score(e)[..., 0].masked_fill(~present, float("-inf"))
        any_present = present.any(dim=-1, keepdim=True)
        w = torch.softmax(torch.where(any_present, score, torch.zeros_like(score)), dim=-1) * present
        attn = (w[..., None] * e).sum(-2)
        peak = e.masked_fill(~present[..., None], float("-inf")).amax(dim=-2)
        peak = torch.where(any_present, peak, torch.zeros_like(peak))
        return self.out(torch.cat((attn, peak), dim=-1))


def check_inputs(config: DualBranchConfig, features: torch.Tensor | None, objects: torch.Tensor | None) -> None:
    """Raise ValueError when a model of ``config`` is not given the inputs it reads (frame features, object slots)."""
    if config.input_dim and features is None or config.object_dim and objects is None:
        raise ValueError(f"the model takes {'frame features' if config.input_dim else ''}"
                         f"{' and ' if config.input_dim and config.object_dim else ''}"
                         f"{'object slots' if config.object_dim else ''}")


def alibi_slopes(num_heads: int) -> torch.Tensor:
    """Per-head ALiBi slopes 2^(-8(h+1)/H): head h penalises a key s frames back by ``slope_h * s``."""
    return torch.tensor([2.0 ** (-8.0 * (h + 1) / num_heads) for h in range(num_heads)])


class CausalWindowAttention(nn.Module):
    """Multi-head self-attention where frame t attends to frames max(0, t-W+1)..t with an ALiBi distance bias."""

    slopes: torch.Tensor  # buffer

    def __init__(self, dim: int, num_heads: int, window: int) -> None:
        super().__init__()
        self.num_heads = num_heads
        self.head_dim = dim // num_heads
        self.window = window
        self.qkv = nn.Linear(dim, 3 * dim)
        self.out = nn.Linear(dim, dim)
        self.register_buffer("slopes", alibi_slopes(num_heads), persistent=False)

    def _split(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(…, D) → three (…, H, d) tensors."""
        q, k, v = self.qkv(x).chunk(3, dim=-1)
        shape = x.shape[:-1] + (self.num_heads, self.head_dim)
        return q.reshape(shape), k.reshape(shape), v.reshape(shape)

    def bias(self, length: int, device: torch.device | None = None) -> torch.Tensor:
        """H×T×T additive bias: -slope·(t-s) inside the causal window, -inf elsewhere."""
        t = torch.arange(length, device=device)
        dist = (t[:, None] - t[None, :]).float()
        allowed = (dist >= 0) & (dist < self.window)
        bias = -self.slopes.to(device)[:, None, None] * dist
        return bias.masked_fill(~allowed, float("-inf"))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x: B×T×D → B×T×D."""
        b, t, d = x.shape
        q, k, v = (z.transpose(1, 2) for z in self._split(x))  # B×H×T×d
        scores = q @ k.transpose(-1, -2) / math.sqrt(self.head_dim) + self.bias(t, x.device)
        out = torch.softmax(scores, dim=-1) @ v  # B×H×T×d
        return self.out(out.transpose(1, 2).reshape(b, t, d))

    def step(self, x: torch.Tensor, cache: "KVCache") -> torch.Tensor:
        """One frame x: (D,) → (D,), appending its key/value to ``cache``.

        Only the new frame is projected (its q, k, v in one matrix-vector product); the window's keys and values
        come from the ring buffer, and every slot of it takes part (empty slots have an infinitely distant frame,
        so a zero weight), so the step is a fixed sequence of a few kernels whatever the fill: the ALiBi bias of
        each ring position is precomputed (:meth:`step_biases`), and the key and value go in with one copy."""
        qkv = F.linear(x, self.qkv.weight, self.qkv.bias).view(3, self.num_heads, 1, self.head_dim)
        bias = cache.append(qkv[1:, :, 0])  # H×1×W
        scores = torch.baddbmm(bias, qkv[0], cache.keys_t, alpha=1.0 / math.sqrt(self.head_dim))  # H×1×W
        out = torch.bmm(torch.softmax(scores, dim=-1), cache.values)  # H×1×d
        return F.linear(out.view(-1), self.out.weight, self.out.bias)

    def step_biases(self) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        """The H×1×W ALiBi bias ``-slope·distance`` over the ring's slots once a frame is appended: ``(filling,
        full)``, where ``filling[c]`` is the bias after the (c+1)-th frame of a stream (slots not yet written are
        infinitely far: −inf) and ``full[s]`` the bias once the window has filled and the newest frame is in slot
        ``s``. Distances are exact small integers, so each equals the bias computed from the distances directly."""
        w = self.window
        j = torch.arange(w, dtype=torch.float32)
        newest = torch.arange(w, dtype=torch.float32)[:, None]  # c (filling) or s (full), one row each
        filling = torch.where(j[None, :] <= newest, newest - j[None, :], torch.tensor(math.inf))
        full = torch.remainder(newest - j[None, :], w)
        slopes = self.slopes[None, :, None, None]
        return (list((slopes * -filling[:, None, None, :]).unbind(0)),
                list((slopes * -full[:, None, None, :]).unbind(0)))


class KVCache:
    """Ring buffer of the last ``window`` keys and values (2×H×W×d: keys, then values), and the ALiBi bias of each
    slot for the newest frame (taken from :meth:`CausalWindowAttention.step_biases`)."""

    def __init__(self, attention: CausalWindowAttention, dtype: torch.dtype = torch.float32) -> None:
        self.window = attention.window
        self.kv = torch.zeros(2, attention.num_heads, attention.window, attention.head_dim, dtype=dtype)
        self.keys, self.values = self.kv.unbind(0)  # H×W×d views
        self.keys_t = self.keys.transpose(1, 2)  # H×d×W, what the scores multiply by
        self._filling, self._full = attention.step_biases()
        self.count = 0

    def append(self, kv: torch.Tensor) -> torch.Tensor:
        """Store the newest frame's key and value (2×H×d); returns the H×1×W ALiBi bias of every slot (−inf for
        empty ones)."""
        count = self.count
        slot = count % self.window
        self.kv[:, :, slot] = kv
        self.count = count + 1
        return self._filling[count] if count < self.window else self._full[slot]


def _sigmoid(z0: float, z1: float) -> float:
    """P(accident) = σ(z₁ − z₀) from the two logits, in double precision without overflow."""
    margin = z1 - z0
    if margin >= 0.0:
        return 1.0 / (1.0 + math.exp(-margin))
    e = math.exp(margin)
    return e / (1.0 + e)


class _StreamState:
    """Everything :meth:`DualBranchModel.step` remembers between frames (and the last frame's auxiliary read-outs)."""

    def __init__(self, model: "DualBranchModel") -> None:
        cfg = model.config
        attn = model.attention
        self.cache = KVCache(attn)
        self.class_sums = torch.zeros(2, cfg.hidden_dim)  # Σ_t softmax(logits_t)_k · V_t for k = 0, 1
        self.class_source = model.class_source
        self.aux: torch.Tensor | None = None
        self.v: torch.Tensor | None = None  # the last frame's V, for its similarities on demand
        self.text: tuple[tuple[int, ...], torch.Tensor] | None = None  # (weights' versions, projected text bank)

    @property
    def prompt_sum(self) -> torch.Tensor:
        """C×D running prompt sums: row c is the sum over the frames of its class source's probability × V (every
        row of the same source is the same sum, so two are kept)."""
        return self.class_sums[self.class_source]


class DualBranchModel(nn.Module):
    """Causal Dual-Branch accident anticipator over pre-extracted per-frame features.

    :param config: model shape
    :param text_embeddings: C×E class embeddings of the report bank (kept as a buffer, saved with the model)
    """

    text_embeddings: torch.Tensor  # buffers
    class_source: torch.Tensor

    def __init__(self, config: DualBranchConfig, text_embeddings: torch.Tensor) -> None:
        super().__init__()
        if tuple(text_embeddings.shape) != (config.num_classes, config.text_dim):
            raise ValueError(
                f"text_embeddings must be {config.num_classes}×{config.text_dim} (got {tuple(text_embeddings.shape)})"
            )
        self.config = config
        d = config.hidden_dim
        self.projection = nn.Linear(config.input_dim, d) if config.input_dim else None
        self.objects = ObjectPool(config.object_dim, d, config.kinematics) if config.object_dim else None
        self.aux_head = nn.Linear(d, config.aux_dim) if config.aux_dim else None
        self.norm_in = nn.LayerNorm(d)
        self.attention = CausalWindowAttention(d, config.num_heads, config.window)
        self.dropout = nn.Dropout(config.dropout)
        self.norm_out = nn.LayerNorm(d)
        self.head = nn.Linear(d, 2)
        self.tau = nn.Parameter(torch.zeros(()))
        self.register_buffer("text_embeddings", text_embeddings.detach().float().clone())
        self.text_projection = nn.Linear(config.text_dim, d)
        self.ffn = nn.Sequential(nn.Linear(d, d), nn.GELU(), nn.Linear(d, d))
        self.mlp = nn.Sequential(nn.Linear(d, d), nn.GELU(), nn.Linear(d, d))
        # Row c of the prompt takes the non-accident (0) or the accident (1) probability of each frame.
        self.register_buffer("class_source", torch.tensor([0] + [1] * (config.num_classes - 1)), persistent=False)
        self._stream: _StreamState | None = None

    # ------------------------------------------------------------------ shared pieces
    def _embed(self, features: torch.Tensor | None, objects: torch.Tensor | None) -> torch.Tensor:
        """V: the frame projection plus the pooled objects (either may be absent, per the config)."""
        check_inputs(self.config, features, objects)
        proj = self.projection
        v = F.linear(features.float(), proj.weight, proj.bias) if proj is not None else None  # type: ignore[union-attr]  # checked above
        if self.objects is not None:
            pooled = self.objects(objects.float())  # type: ignore[union-attr]  # checked above
            v = pooled if v is None else v + pooled
        assert v is not None  # a config takes frame features, object slots or both
        return v

    def _adjust(self, logits: torch.Tensor) -> torch.Tensor:
        """z₁ ← z₁ − τ."""
        return torch.stack([logits[..., 0], logits[..., 1] - self.tau], dim=-1)

    def _similarities(self, v: torch.Tensor, prompt_sum: torch.Tensor, x: torch.Tensor | None = None) -> torch.Tensor:
        """v: …×D frame features, prompt_sum: …×C×D running sums → …×C similarities (``x``: the projected text
        bank, C×D, when the caller has it)."""
        v_attn = F.normalize(prompt_sum, dim=-1)
        x = self.text_projection(self.text_embeddings) if x is None else x  # C×D
        inst = self.ffn(v_attn + x) + x
        inst = F.normalize(inst + self.mlp(inst), dim=-1)
        return (F.normalize(v, dim=-1)[..., None, :] * inst).sum(-1) / self.config.temperature

    def with_text_embeddings(self, text_embeddings: torch.Tensor) -> "DualBranchModel":
        """A copy of this model with another report bank X (C'×E): every learnt weight kept, only X replaced.

        Why it works: no parameter depends on C — the text projection, FFN and MLP act row-wise on X, and the prompt
        weights of the rows come from the two-class head — so a bank grown by new rows (e.g. one per collision type)
        can be swapped in and training continued (the self-improving loop). The embedding size E must stay the same,
        since the text projection is E→D.

        :raises ValueError: when ``text_embeddings`` is not C'×E with C' >= 2 and E = ``config.text_dim``
        """
        shape = tuple(text_embeddings.shape)
        if len(shape) != 2 or shape[1] != self.config.text_dim or shape[0] < 2:
            raise ValueError(f"text embeddings must be C×{self.config.text_dim} with C >= 2 (got {shape})")
        model = DualBranchModel(replace(self.config, num_classes=shape[0]), text_embeddings)
        state = self.state_dict()
        state["text_embeddings"] = model.text_embeddings
        model.load_state_dict(state, strict=True)
        return model.train(self.training)

    @property
    def threshold_probability(self) -> float:
        """The learned τ as a probability threshold: P(accident) >= σ(τ) ⇔ z₁ − τ >= z₀."""
        return float(torch.sigmoid(self.tau.detach()))

    # ------------------------------------------------------------------ batch
    def forward(self, features: torch.Tensor | None, objects: torch.Tensor | None = None) -> DualBranchOutput:
        """features: B×T×D_in (None for an objects-only model), objects: B×T×K×F slots (with ``object_dim``) →
        :class:`DualBranchOutput`; output at t depends on frames 0..t only."""
        v = self._embed(features, objects)
        h = self.norm_out(v + self.dropout(self.attention(self.norm_in(v))))
        logits = self.head(h)
        weights = torch.softmax(logits, dim=-1)[..., self.class_source]  # B×T×C
        prompt_sum = torch.cumsum(weights[..., :, None] * v[..., None, :], dim=1)  # B×T×C×D
        sims = self._similarities(v, prompt_sum)
        probs = torch.sigmoid(logits[..., 1] - logits[..., 0])
        aux = self.aux_head(h) if self.aux_head is not None else None
        return DualBranchOutput(logits, self._adjust(logits), probs, sims, aux)

    # ------------------------------------------------------------------ streaming
    def reset(self) -> None:
        """Start a new stream (forget cached keys/values and the prompt sum)."""
        self._stream = _StreamState(self)

    @torch.inference_mode()
    def step(self, feature: torch.Tensor | None, objects: torch.Tensor | None = None) -> tuple[float, torch.Tensor]:
        """Consume one frame feature (D_in,) and/or its object slots (K×F) → (P(accident), C similarities); needs
        eval mode for exactness."""
        prob = self.step_probability(feature, objects)
        return prob, self.last_similarities()

    @torch.inference_mode()
    def step_probability(self, feature: torch.Tensor | None, objects: torch.Tensor | None = None) -> float:
        """:meth:`step` without the text branch's similarities (nothing in P(accident) depends on them): what the
        closed loop needs each frame. :meth:`last_similarities` gives them afterwards, equal to :meth:`step`'s."""
        if self._stream is None:
            self.reset()
        state = self._stream
        assert state is not None  # reset() starts the stream
        v = self._embed(feature, objects)
        d = self.config.hidden_dim
        n_in, n_out = self.norm_in, self.norm_out
        attended = self.attention.step(F.layer_norm(v, (d,), n_in.weight, n_in.bias, n_in.eps), state.cache)
        h = F.layer_norm(v + F.dropout(attended, self.dropout.p, self.training), (d,), n_out.weight, n_out.bias,
                         n_out.eps)
        logits = F.linear(h, self.head.weight, self.head.bias)
        state.class_sums.addr_(torch.softmax(logits, dim=-1), v)
        state.v = v
        if self.aux_head is not None:
            state.aux = torch.sigmoid(self.aux_head(h))
        return _sigmoid(*logits.tolist())

    @torch.inference_mode()
    def last_similarities(self) -> torch.Tensor:
        """The C similarities S of the last streamed frame (:meth:`step`'s second value)."""
        if self._stream is None or self._stream.v is None:
            raise ValueError("no frame streamed since reset()")
        state = self._stream
        # the projected bank is the same every frame: kept while the projection and the bank are unchanged
        versions = tuple(t._version for t in (self.text_projection.weight, self.text_projection.bias,
                                               self.text_embeddings))
        if state.text is None or state.text[0] != versions:
            state.text = (versions, self.text_projection(self.text_embeddings))
        assert state.v is not None  # checked above
        return self._similarities(state.v, state.prompt_sum, state.text[1])

    def readout_probability(self, readout: str) -> float:
        """The last :meth:`step`'s probability of read-out ``readout`` (:data:`READOUTS`): ``accident`` is the
        paper's P(accident); ``within_<h>s`` the auxiliary look-ahead head "contact within h seconds"."""
        if readout == READOUTS[0] or self._stream is None or self._stream.aux is None:
            raise ValueError(f"read-out {readout!r} needs a model with auxiliary heads after a step")
        return float(self._stream.aux[READOUTS.index(readout) - 1])
