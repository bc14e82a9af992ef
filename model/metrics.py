"""Accident-anticipation metrics: AP, mTTA, TTA@R80 and P@R80 over per-frame accident probabilities, and the
fixed-false-alarm view (recall and TTA at a given false-alarm rate, :func:`tta_at_far`).

Three modes, all video-level (a video "alarms" at the first scored frame whose probability reaches the threshold):

* ``ustring`` — the published UString/DSTA semantics, without their defects: thresholds from the minimum scored
  probability in steps of 0.001 (below 1.0); recall groups take their maximum precision and their maximum relative
  time (possibly from different thresholds, as the original does), except the top recall group, which takes the point
  of its lowest threshold; trapezoid AP from a first rectangle; mTTA is the mean relative time ``1 - t0/toa`` over
  recall groups scaled by ``T/fps``; TTA@R80 at the recall closest to 0.8; P@R80 at the first recall >= 0.8. No
  fixed-size buffer, no real group is dropped, negatives are never true positives (the original's
  ``score*label >= 0`` trick counts them when a score is 0).
* ``paper`` — the Dual-Branch paper's evaluator: the grid reaches 1.0 inclusive and mTTA / TTA@R80 are scaled by the
  mean positive toa / fps; the same deterministic group rules as ``ustring`` (the original's top-group pick depends on
  an unstable sort).
* ``seconds`` — clean: every distinct scored probability is a threshold; TTA of a video is ``(toa - t0)/fps`` [s];
  each recall level is ONE operating point — the threshold of highest precision in the group, and among equal
  precisions the lowest threshold (earliest alarms), with precision and TTA both read at that threshold;
  step-interpolated AP; mTTA is the mean over recall levels of the mean true TTA; TTA@R80 and P@R80 are both taken at
  the first recall >= 0.8 (one operating point).

``T`` (the clip length in ``ustring``'s ``T/fps`` and ``paper``'s ``toa <= T``) is the nominal clip length, the
maximum of ``lengths`` — never the width of a padded array, so extra padding columns change nothing in any mode.

Only frames strictly before ``toa`` of a positive are scored (the accident itself must not count as anticipation);
negatives are scored on all their frames. ``toa`` is a 0-based frame index, ``T + 1`` for negatives by convention.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Sequence

import numpy as np

from envs.errors import InputError

Mode = Literal["ustring", "paper", "seconds"]
MODES: tuple[str, ...] = ("ustring", "paper", "seconds")
STEP = 0.001
FAR_RATE = 0.05
"""Default false-alarm rate of :func:`tta_at_far` (5 % of the negative clips alarm)."""


@dataclass(frozen=True)
class _Point:
    """One operating point: threshold, precision, recall and time measure (relative or seconds)."""

    threshold: float
    precision: float
    recall: float
    time: float


def _validate(scores, labels, toas, fps, lengths) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    scores = np.asarray(scores, dtype=np.float64)
    if scores.ndim != 2 or scores.shape[0] == 0 or scores.shape[1] == 0:
        raise InputError(f"must be a non-empty N×T array (got shape {scores.shape})", field="scores")
    n, t = scores.shape
    labels = np.asarray(labels)
    toas = np.asarray(toas, dtype=np.float64)
    if labels.shape != (n,):
        raise InputError(f"must have shape ({n},) to match scores (got {labels.shape})", field="labels")
    if toas.shape != (n,):
        raise InputError(f"must have shape ({n},) to match scores (got {toas.shape})", field="toas")
    if not np.isin(labels, (0, 1)).all():
        raise InputError("must be 0 or 1", field="labels")
    if not (isinstance(fps, (int, float)) and np.isfinite(fps) and fps > 0):
        raise InputError(f"must be a positive number of frames per second (got {fps!r})", field="fps")
    if lengths is None:
        lengths = np.full(n, t, dtype=np.int64)
    else:
        lengths = np.asarray(lengths, dtype=np.int64)
        if lengths.shape != (n,) or (lengths < 1).any() or (lengths > t).any():
            raise InputError(f"must be N integers in [1, {t}]", field="lengths")
    valid = np.arange(t)[None, :] < lengths[:, None]
    seen = scores[valid]
    if np.isnan(seen).any():
        raise InputError("contains NaN", field="scores")
    if (seen < 0).any() or (seen > 1).any():
        raise InputError(
            f"must be probabilities in [0, 1] (got min {seen.min():.6g}, max {seen.max():.6g}); pass softmax/sigmoid "
            "outputs, not logits",
            field="scores",
        )
    if not np.isfinite(toas).all():
        raise InputError("must be finite frame indices", field="toas")
    pos = labels == 1
    if (toas[pos] < 1).any():
        raise InputError("a positive video needs toa >= 1 (at least one frame before the accident)", field="toas")
    return scores, labels.astype(np.int64), toas, lengths


def _segments(scores, labels, toas, lengths) -> list[np.ndarray]:
    """The scored frames of each video: positives before int(toa), negatives all frames."""
    segs = []
    for i in range(scores.shape[0]):
        end = int(lengths[i])
        if labels[i] == 1:
            end = min(end, int(toas[i]))
        segs.append(scores[i, :end])
    return segs


def _first_alarms(segs: list[np.ndarray], thresholds: np.ndarray) -> np.ndarray:
    """N×K first frame at which each video's score reaches each threshold (its length when it never does).

    The first frame with ``score >= th`` is the first frame where the running maximum reaches ``th``, so one
    ``searchsorted`` on each video's non-decreasing running maximum answers all thresholds at once.
    """
    out = np.empty((len(segs), thresholds.size), dtype=np.int64)
    for i, seg in enumerate(segs):
        out[i] = np.searchsorted(np.maximum.accumulate(seg), thresholds, side="left")
    return out


def _points(segs, labels, toas, fps, thresholds, *, seconds: bool, keep_empty: bool, chunk: int = 2048) -> list[_Point]:
    """Operating points over ``thresholds``; ``time`` is 1 - mean(t0/toa), or mean (toa - t0)/fps when ``seconds``."""
    n_pos = int(labels.sum())
    lens = np.array([seg.size for seg in segs])
    pos = labels == 1
    pts = []
    for start in range(0, thresholds.size, chunk):
        ths = thresholds[start:start + chunk]
        t0 = _first_alarms(segs, ths)  # N×K
        alarmed = t0 < lens[:, None]
        n_alarm = alarmed.sum(axis=0)
        tp_mask = alarmed & pos[:, None]
        tp = tp_mask.sum(axis=0)
        if seconds:
            per_video = (toas[:, None] - t0) / fps
        else:
            per_video = 1.0 - t0 / toas[:, None]
        time_sum = np.where(tp_mask, per_video, 0.0).sum(axis=0)
        for k, th in enumerate(ths):
            if tp[k] == 0 or n_alarm[k] == 0:
                if keep_empty:
                    pts.append(_Point(float(th), 0.0, 0.0, 0.0))
                continue
            pts.append(_Point(float(th), tp[k] / n_alarm[k], tp[k] / n_pos, float(time_sum[k] / tp[k])))
    return pts


def _groups(points: list[_Point], one_point: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Collapse points of equal recall into one (recall, precision, time) per recall level.

    ``one_point=False`` (ustring, paper): max precision and max time of each group, which may come from different
    thresholds; the top group takes its lowest threshold. ``one_point=True`` (seconds): every group, the top one
    included, is the single point of highest precision, ties broken by the lowest threshold (within a recall group
    the alarmed positives are the same clips, so a lower threshold only alarms them earlier).
    """
    by_recall: dict[float, list[_Point]] = {}
    for p in points:
        by_recall.setdefault(p.recall, []).append(p)
    recalls = sorted(by_recall)
    rec, prec, time = [], [], []
    for k, r in enumerate(recalls):
        members = by_recall[r]
        if one_point:
            best = max(members, key=lambda p: (p.precision, -p.threshold))
            prec.append(best.precision)
            time.append(best.time)
        elif k == len(recalls) - 1:
            low = min(members, key=lambda p: p.threshold)
            prec.append(low.precision)
            time.append(low.time)
        else:
            prec.append(max(p.precision for p in members))
            time.append(max(p.time for p in members))
        rec.append(r)
    return np.array(rec), np.array(prec), np.array(time)


def _trapezoid_ap(rec: np.ndarray, prec: np.ndarray) -> float:
    ap = prec[0] * rec[0]
    for g in range(1, len(rec)):
        ap += (prec[g - 1] + prec[g]) / 2.0 * (rec[g] - rec[g - 1])
    return float(ap)


def _nan_result(mode: str, n: int, n_pos: int) -> dict:
    return {"ap": float("nan"), "mtta": float("nan"), "tta_r80": float("nan"), "p_r80": float("nan"),
            "mode": mode, "n_videos": n, "n_pos": n_pos}


def check_rate(rate, field: str = "far") -> float:
    """``rate`` as a float false-alarm rate in [0, 1]; :class:`InputError` on ``field`` otherwise (NaN, bool, text)."""
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not (0.0 <= rate <= 1.0):
        raise InputError(f"must be a false-alarm rate in [0, 1] (got {rate!r})", field=field)
    return float(rate)


def _far_point(segs: list[np.ndarray], labels: np.ndarray, toas: np.ndarray, fps: float, rate: float) -> dict:
    """:func:`tta_at_far` on validated segments (see there)."""
    pos = labels == 1
    n_pos, n_neg = int(pos.sum()), int((~pos).sum())
    nan = float("nan")
    if n_neg == 0:
        return {"rate": rate, "threshold": nan, "far": nan, "recall": nan, "tta_s": nan, "tta_alarmed_s": nan,
                "n_alarmed": 0, "n_pos": n_pos, "n_neg": 0}
    neg_max = np.sort([seg.max() for seg, p in zip(segs, pos) if not p])
    allowed = int(np.floor(rate * n_neg + 1e-9))  # most negatives that may alarm; 1e-9 absorbs 0.29*100 = 28.99…
    candidates = np.unique(np.concatenate(segs))
    n_neg_alarm = n_neg - np.searchsorted(neg_max, candidates, side="left")  # negatives with max >= candidate
    ok = np.flatnonzero(n_neg_alarm <= allowed)  # non-increasing count: ok is a tail of the candidates
    threshold = float(candidates[ok[0]]) if ok.size else float("inf")
    t0 = _first_alarms(segs, np.array([threshold]))[:, 0]
    alarmed = t0 < np.array([seg.size for seg in segs])
    warned = alarmed & pos
    tta = np.where(warned, (toas - t0) / fps, 0.0)[pos]
    n_warned = int(warned.sum())
    return {"rate": rate, "threshold": threshold, "far": float(alarmed[~pos].mean()),
            "recall": n_warned / n_pos if n_pos else nan,
            "tta_s": float(tta.mean()) if n_pos else nan,
            "tta_alarmed_s": float(tta[warned[pos]].mean()) if n_warned else nan,
            "n_alarmed": n_warned, "n_pos": n_pos, "n_neg": n_neg}


def tta_at_far(
    scores: np.ndarray,
    labels: Sequence[int],
    toas: Sequence[float],
    fps: float,
    rate: float = FAR_RATE,
    lengths: Sequence[int] | None = None,
) -> dict:
    """Recall and mean TTA of the positives at a fixed false-alarm rate of the negatives (one operating point).

    AP and mTTA average over every threshold, including ones no deployed system would use; this view fixes the
    operating point instead: the threshold at which the share of negative clips that alarm (any frame, up to the
    clip's end, with probability >= threshold) is ``rate``.

    * Thresholds are the distinct scored probabilities (the operating point of any threshold between two of them is
      that of the upper one). The false-alarm rate falls in steps, and ties between negatives can skip ``rate``: the
      threshold is the LOWEST one whose false-alarm rate is <= ``rate`` (the achieved rate is reported as ``far``).
      When even the highest scored probability makes too many negatives alarm, nothing may alarm: ``threshold`` is
      ``inf``, ``far`` and ``recall`` are 0.
    * A positive alarms at its first frame >= threshold before ``toa``; its TTA is ``(toa - t0)/fps`` [s].
    * ``tta_s`` is the mean over ALL positives, an unwarned one counting 0 s (it rewards recall and earliness at
      once); ``tta_alarmed_s`` is the mean over the warned ones only (NaN when none is).

    :param rate: false-alarm rate in [0, 1] (default 0.05)
    :return: ``{"rate", "threshold", "far", "recall", "tta_s", "tta_alarmed_s", "n_alarmed", "n_pos", "n_neg"}``;
        every value is NaN without negatives (no rate is defined), recall and the TTAs are NaN without positives
    :raises InputError: as :func:`evaluate`, and ``far`` outside [0, 1]
    """
    rate = check_rate(rate)
    s, y, t, n = _validate(scores, labels, toas, fps, lengths)
    return _far_point(_segments(s, y, t, n), y, t, fps, rate)


def evaluate(
    scores: np.ndarray,
    labels: Sequence[int] | np.ndarray,
    toas: Sequence[float] | np.ndarray,
    fps: float,
    mode: Mode = "ustring",
    lengths: Sequence[int] | np.ndarray | None = None,
    far: float = FAR_RATE,
) -> dict:
    """AP, mTTA [s], TTA@R80 [s] and P@R80 of per-frame accident probabilities, and the fixed-false-alarm view.

    :param scores: N×T probabilities in [0, 1] (frame t of video i; frames at or beyond ``lengths[i]`` are ignored)
    :param labels: N video labels, 1 = accident
    :param toas: N times of accident, 0-based frame index (T+1 for negatives; ignored for them)
    :param fps: frame rate of the scores [Hz]
    :param mode: ``ustring``, ``paper`` or ``seconds`` (module docstring)
    :param lengths: optional N valid lengths [frames] for padded inputs; their maximum is the nominal clip length T
    :param far: false-alarm rate of the ``far`` entry (:func:`tta_at_far`)
    :return: ``{"ap", "mtta", "tta_r80", "p_r80", "mode", "n_videos", "n_pos", "far"}``; the four metrics are NaN when
        there is no positive video (AP is undefined); ``far`` is :func:`tta_at_far`'s dict, the same in every mode
    :raises InputError: shapes disagree, NaN or out-of-range scores, bad labels, toa, fps or far
    """
    if mode not in MODES:
        raise InputError(f"must be one of {', '.join(MODES)} (got {mode!r})", field="mode")
    rate = check_rate(far)
    s, y, t, n = _validate(scores, labels, toas, fps, lengths)
    segs = _segments(s, y, t, n)
    return {**_ranking_metrics(segs, y, t, fps, mode, int(n.max())), "far": _far_point(segs, y, t, fps, rate)}


def _ranking_metrics(segs, labels, toas, fps, mode: str, t: int) -> dict:
    """AP, mTTA, TTA@R80, P@R80 of ``mode`` (module docstring); ``t`` is the nominal clip length [frames]."""
    n = len(segs)
    n_pos = int(labels.sum())
    if n_pos == 0:
        return _nan_result(mode, n, n_pos)
    min_p = max(float(min(seg.min() for seg in segs)), 0.0)

    if mode == "seconds":
        thresholds = np.unique(np.concatenate(segs))[::-1]
        pts = _points(segs, labels, toas, fps, thresholds, seconds=True, keep_empty=False)
        rec, prec, time = _groups(pts, one_point=True)
        # Step-interpolated AP: precision of each recall level times the recall it adds.
        ap = float(np.sum(np.diff(np.concatenate([[0.0], rec])) * prec))
        mtta = float(np.mean(time))
        g80 = int(np.flatnonzero(rec >= 0.8 - 1e-12)[0])
        return {"ap": ap, "mtta": mtta, "tta_r80": float(time[g80]), "p_r80": float(prec[g80]),
                "mode": mode, "n_videos": n, "n_pos": n_pos}

    if mode == "ustring":
        thresholds = np.arange(min_p, 1.0, STEP)
        scale = t / fps
        pts = _points(segs, labels, toas, fps, thresholds, seconds=False, keep_empty=False)
    else:
        thresholds = np.arange(min_p, 1.0 + STEP, STEP)
        pos_toas = toas[(labels == 1) & (toas <= t)]
        scale = float(np.mean(pos_toas)) / fps if pos_toas.size else t / fps
        pts = [p for p in _points(segs, labels, toas, fps, thresholds, seconds=False, keep_empty=True)
               if p.recall > 0]
    if not pts:  # empty grid: every scored probability is 1.0 (ustring stops below 1.0)
        return _nan_result(mode, n, n_pos)
    rec, prec, time = _groups(pts)
    ap = _trapezoid_ap(rec, prec)
    mtta = float(np.mean(time)) * scale
    g_tta = int(np.argmin(np.abs(rec - 0.8)))
    above = np.flatnonzero(rec >= 0.8)
    p_r80 = float(prec[above[0]]) if above.size else float("nan")
    return {"ap": ap, "mtta": mtta, "tta_r80": float(time[g_tta]) * scale, "p_r80": p_r80,
            "mode": mode, "n_videos": n, "n_pos": n_pos}
