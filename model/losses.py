"""The three losses of the Dual-Branch model and their learnable, non-collapsing combination.

All take per-video ``labels`` (B, 1 = accident), ``toas`` (B, 0-based frame of the accident; T+1 for negatives) and
``lengths`` (B, valid frames of each padded video), so every term is computed per video — the released code
broadcasts the frame-loss weights to B×B, which replaces each positive's weights by the batch average.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


def _valid(lengths: torch.Tensor, t: int) -> torch.Tensor:
    """B×T mask of real (non-padding) frames."""
    return torch.arange(t, device=lengths.device)[None, :] < lengths[:, None]


def video_ce_loss(adjusted_logits: torch.Tensor, labels: torch.Tensor, toas: torch.Tensor,
                  lengths: torch.Tensor) -> torch.Tensor:
    """L_ce: cross-entropy of each video's most alarming frame before the accident, averaged over the batch.

    The video-level prediction is the frame with the largest accident margin ``z̃₁ − z₀`` among frames
    ``t < min(toa, length)`` (at least frame 0); its two-class cross-entropy equals a logistic loss on that margin.

    :param adjusted_logits: B×T×2 logits after the threshold shift
    """
    b, t, _ = adjusted_logits.shape
    margin = adjusted_logits[..., 1] - adjusted_logits[..., 0]
    end = torch.minimum(toas.long(), lengths.long()).clamp(min=1)
    before = torch.arange(t, device=margin.device)[None, :] < end[:, None]
    video_margin = margin.masked_fill(~before, float("-inf")).amax(dim=1)
    return F.binary_cross_entropy_with_logits(video_margin, labels.float())


def frame_time_loss(adjusted_logits: torch.Tensor, labels: torch.Tensor, toas: torch.Tensor, lengths: torch.Tensor,
                    fps: float | torch.Tensor) -> torch.Tensor:
    """L_t: frame-level cross-entropy, positives weighted by ``exp(-max(0, (toa - t - 1)/fps))``.

    A positive frame long before its accident is only weakly pushed toward "accident"; frames at and after the accident
    count fully (they show the accident, which a causal model cannot use for earlier frames). Negatives are weighted 1.
    The sum over real frames is divided by the number of real frames in the batch.

    :param fps: frame rate [Hz], one number or one per video
    """
    b, t, _ = adjusted_logits.shape
    valid = _valid(lengths, t)
    frames = torch.arange(t, device=adjusted_logits.device, dtype=torch.float32)[None, :]
    fps = torch.as_tensor(fps, dtype=torch.float32, device=adjusted_logits.device).reshape(-1, 1)
    weight = torch.exp(-torch.clamp((toas.float()[:, None] - frames - 1.0) / fps, min=0.0))
    pos = labels.bool()[:, None]
    weight = torch.where(pos, weight, torch.ones_like(weight))
    target = labels.long()[:, None].expand(b, t)
    ce = F.cross_entropy(adjusted_logits.reshape(-1, 2), target.reshape(-1), reduction="none").reshape(b, t)
    return (ce * weight * valid).sum() / valid.sum()


def mil_loss(similarities: torch.Tensor, labels: torch.Tensor, lengths: torch.Tensor, k: int = 20) -> torch.Tensor:
    """L_mil: per class, the mean of the top-k frame similarities (k = min(k, length)), then softmax cross-entropy.

    Class targets with C > 2 rows (a ``--per-type`` bank: row 0 ``non_accident``, row 1 ``accident``, rows 2..
    ``accident:<collision type>``): video labels are binary in every dataset kind, so a negative's target is row 0
    and a positive's target is the *set* of accident rows 1..C-1, scored by its total probability,
    ``-log Σ_{c>=1} softmax(I)_c`` — the likelihood of "accident" under the C-way softmax. This is exactly the usual
    cross-entropy for C = 2, never forces a positive toward a collision type it was not labelled with, and leaves the
    accident rows free to compete among themselves (the most similar type is what the alerts report). With many rows
    the accident set starts with more prior mass ((C-1)/C at equal similarities), a bias the learnt similarities
    offset during training.

    :param similarities: B×T×C
    """
    b, t, c = similarities.shape
    valid = _valid(lengths, t)
    kk = min(k, t)
    masked = similarities.masked_fill(~valid[..., None], float("-inf"))
    top = masked.topk(kk, dim=1).values  # B×kk×C
    counts = torch.clamp(lengths.long(), max=kk)  # videos shorter than k average fewer frames
    take = torch.arange(kk, device=top.device)[None, :, None] < counts[:, None, None]
    inst = torch.where(take, top, torch.zeros_like(top)).sum(1) / counts[:, None].float()  # B×C
    logp = torch.log_softmax(inst, dim=-1)
    pos_logp = torch.logsumexp(logp[:, 1:], dim=-1)
    return -torch.where(labels.bool(), pos_logp, logp[:, 0]).mean()


class LearnedLossWeights(nn.Module):
    """Homoscedastic-uncertainty weighting (Kendall, Gal & Cipolla 2018): ``Σ_k exp(-s_k) L_k + s_k``.

    ``s_k`` starts at 0, so the weights start 1:1:1 as in the paper. A plain learnable weight vector ``Σ w_k L_k``
    collapses: the optimiser lowers the total fastest by driving every ``w_k`` to 0 (or negative). Here the ``+ s_k``
    term charges for shrinking a weight, and the optimum ``s_k = log L_k`` gives each loss the weight ``1/L_k`` —
    positive for every finite loss. ``s_k`` is clamped to [-4, 4] so a vanishing loss cannot take a weight past e⁴.
    """

    def __init__(self, names: tuple[str, ...] = ("ce", "time", "mil"), bound: float = 4.0) -> None:
        super().__init__()
        self.names = names
        self.bound = bound
        self.log_vars = nn.Parameter(torch.zeros(len(names)))

    def weights(self) -> torch.Tensor:
        return torch.exp(-self.log_vars.clamp(-self.bound, self.bound))

    def forward(self, losses: torch.Tensor) -> torch.Tensor:
        """losses: (K,) → scalar total."""
        s = self.log_vars.clamp(-self.bound, self.bound)
        return (torch.exp(-s) * losses + s).sum()
