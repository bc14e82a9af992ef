"""Pretraining of the ``simcnn`` frame encoder on ground truth the simulator gives for free, and feature extraction.

The paper trains its temporal model on frozen VGG-16 features; ImageNet weights cannot be had here, and random
convolutions see little of what matters in a dashcam frame. So the :class:`~model.encoders.frame.SimCNN` trunk is
trained, with linear heads on its 1024-d pooled output, to read per-frame facts off the image: is there an in-path
lead, how close (10 / (10 + gap)), are its brake lights lit, where is the nearest road user ahead (presence,
lateral offset, distance), is its indicator toward the ego lit, is something crossing. Those are what a human reads
before the kinematics change. Frame rate, TTC and speed need motion, so they are left to the temporal model.

After pretraining the trunk is frozen: :func:`extract_features` writes each clip's T×1024 features next to it
(``features/<tag>/``, see :mod:`model.datasets.sim`) for :func:`model.train.train`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from envs.camera.detector import FALSE_POSITIVE_ID0
from envs.errors import InputError
from model.checkpoint import file_sha256
from model.datasets.sim import ENCODER_FILE, FEATURES_DIR, SIGNALS, STATE_FILE, clip_files, read_clip, split_dir
from model.encoders.crop import CropEncoder
from model.encoders.frame import SimCNNEncoder
from model.encoders.state import STATE_SCALE, StateEnsemble, StateEstimator, StateNet
from model.objects import EGO_SCALE, SLOTS_FORMAT, clip_geometry, object_features

TARGETS: tuple[str, ...] = ("lead_present", "lead_inv_gap", "lead_brake_light", "near_present", "near_lateral",
                            "near_inv_gap", "near_indicator_in", "crossing_present")
"""Signals the encoder learns to read from one frame."""
BINARY = frozenset({"lead_present", "lead_brake_light", "near_present", "near_indicator_in", "crossing_present"})
MASK_BY = {"lead_inv_gap": "lead_present", "lead_brake_light": "lead_present", "near_lateral": "near_present",
           "near_inv_gap": "near_present", "near_indicator_in": "near_present"}
"""Targets only defined when another one is 1 (a brake light needs a lead)."""


@dataclass
class PretrainConfig:
    """A pretraining run.

    :param dataset: root of generated clips (``testbed dataset generate``)
    :param out: weights file to write (``.safetensors``, the SimCNN state dict)
    :param split: clip split to sample frames from
    :param frames_per_clip: frames drawn per clip (evenly spread over its distinct frames)
    :param epochs: passes over the drawn frames
    :param batch_size: frames per step
    :param lr: Adam learning rate
    :param weight_decay: Adam weight decay
    :param val_fraction: share of clips held out to report head accuracy
    :param seed: seed of the frame draw, the initialisation and the shuffling
    :param crops_per_clip: object crops drawn per clip for the crop encoder
    :param crop_epochs: passes of the crop encoder's pretraining
    :param state_epochs: passes of each state-estimator fit (:func:`pretrain_state`)
    :param state_folds: folds of the state estimator's out-of-fold estimates of the training clips
    :param state_members: state estimators averaged (:class:`~model.encoders.state.StateEnsemble`), member ``m``
        drawn from seed ``seed + m`` (its fold split, initialisation and shuffling); 1 is a single fit
    """

    dataset: Path
    out: Path
    split: str = "train"
    frames_per_clip: int = 8
    epochs: int = 4
    batch_size: int = 64
    lr: float = 2e-3
    weight_decay: float = 1e-4
    val_fraction: float = 0.1
    seed: int = 0
    crops_per_clip: int = 48
    crop_epochs: int = 6
    state_epochs: int = 30
    state_folds: int = 2
    state_members: int = 1
    progress: bool = True

    def __post_init__(self) -> None:
        checks = {"frames_per_clip": self.frames_per_clip >= 1, "epochs": self.epochs >= 1,
                  "crops_per_clip": self.crops_per_clip >= 1, "crop_epochs": self.crop_epochs >= 1,
                  "state_epochs": self.state_epochs >= 1, "state_folds": self.state_folds >= 2,
                  "state_members": self.state_members >= 1,
                  "batch_size": self.batch_size >= 1, "lr": self.lr > 0, "val_fraction": 0 < self.val_fraction < 1}
        for name, ok in checks.items():
            if not ok:
                raise InputError(f"out of range (got {getattr(self, name)!r})", field=f"pretrain.{name}")

    def to_dict(self) -> dict:
        return {k: (str(v) if isinstance(v, Path) else v) for k, v in asdict(self).items() if k != "progress"}


def _progress(enabled: bool):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                    TextColumn("{task.fields[info]}"), disable=not enabled)


def draw_frames(files: list[Path], frames_per_clip: int, seed: int,
                progress: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(frames N×S×S×3 uint8, targets N×len(TARGETS) float32, clip index N) from evenly spread distinct frames."""
    rng = np.random.default_rng(seed)
    cols = [SIGNALS.index(t) for t in TARGETS]
    frames, targets, owner = [], [], []
    with _progress(progress) as bar:
        task = bar.add_task("reading frames", total=len(files), info="")
        for i, f in enumerate(files):
            clip = read_clip(f, ("frames", "signals", "meta"))
            meta = clip["meta"]
            lo = int(meta.get("padded_start", 0))
            hi = clip["frames"].shape[0] - int(meta.get("padded_end", 0))  # distinct frames lo..hi-1
            k = min(frames_per_clip, hi - lo)
            edges = np.linspace(lo, hi, k + 1)
            picks = [int(rng.integers(int(a), max(int(a) + 1, int(b)))) for a, b in zip(edges[:-1], edges[1:])]
            frames.append(clip["frames"][picks])
            targets.append(clip["signals"][picks][:, cols])
            owner.extend([i] * len(picks))
            bar.advance(task)
    return np.concatenate(frames), np.concatenate(targets).astype(np.float32), np.array(owner)


class SignalHeads(nn.Module):
    """Linear read-outs of :data:`TARGETS` from the pooled SimCNN features (logits for binary targets)."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.linear = nn.Linear(dim, len(TARGETS))

    def forward(self, feats: torch.Tensor) -> torch.Tensor:
        return self.linear(feats)


def positive_weights(targets: torch.Tensor, cap: float = 20.0) -> torch.Tensor:
    """Per target, negatives / positives among the frames where it is defined (capped; 1 for continuous targets):
    a lit indicator is in 2 % of the frames, and without the weight the head learns "never"."""
    weights = torch.ones(len(TARGETS))
    for j, name in enumerate(TARGETS):
        if name in BINARY:
            col = targets[:, j] if name not in MASK_BY else targets[targets[:, TARGETS.index(MASK_BY[name])] > 0.5, j]
            pos = float((col > 0.5).sum())
            weights[j] = min(cap, max(1.0, (col.numel() - pos) / max(pos, 1.0)))
    return weights


def signal_loss(pred: torch.Tensor, target: torch.Tensor,
                pos_weight: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
    """(mean loss, per-target loss): BCE on binary targets (positives weighted by ``pos_weight``), smooth L1 ×10 on
    the others, masked where undefined."""
    losses = []
    for j, name in enumerate(TARGETS):
        mask = torch.ones_like(target[:, j]) if name not in MASK_BY else target[:, TARGETS.index(MASK_BY[name])]
        if name in BINARY:
            w = None if pos_weight is None else pos_weight[j:j + 1]
            per = F.binary_cross_entropy_with_logits(pred[:, j], target[:, j], reduction="none", pos_weight=w)
        else:
            per = 10.0 * F.smooth_l1_loss(pred[:, j], target[:, j], beta=0.1, reduction="none")
        losses.append((per * mask).sum() / mask.sum().clamp(min=1.0))
    parts = torch.stack(losses)
    return parts.mean(), parts


def balanced_accuracy(logits: torch.Tensor, target: torch.Tensor) -> float:
    """Mean of the hit rates (at logit 0) on the positives and on the negatives that are present; a constant
    guess scores 0.5."""
    hit = (logits > 0) == (target > 0.5)
    pos = target > 0.5
    rates = [float(hit[sel].float().mean()) for sel in (pos, ~pos) if sel.any()]
    return sum(rates) / len(rates)


@torch.no_grad()
def head_metrics(pred: torch.Tensor, target: torch.Tensor) -> dict[str, float]:
    """Balanced accuracy (mean of the hit rates on positives and on negatives, at logit 0; a constant scores 0.5)
    of binary targets, mean absolute error of the others, where defined."""
    out = {}
    for j, name in enumerate(TARGETS):
        mask = torch.ones_like(target[:, j], dtype=torch.bool) if name not in MASK_BY else \
            target[:, TARGETS.index(MASK_BY[name])] > 0.5
        if not mask.any():
            out[name] = math.nan
        elif name in BINARY:
            out[name] = balanced_accuracy(pred[mask, j], target[mask, j])
        else:
            out[name] = float((pred[mask, j] - target[mask, j]).abs().mean())
    return out


def _batched_forward(encoder: SimCNNEncoder, heads: SignalHeads, frames: np.ndarray, batch: int = 256) -> torch.Tensor:
    net = encoder.network()
    net.eval()
    outs = []
    with torch.no_grad():
        for s in range(0, len(frames), batch):
            outs.append(heads(net(encoder.preprocess(frames[s:s + batch]))))
    return torch.cat(outs)


def _pretrain_files(config: PretrainConfig) -> list[Path]:
    """The clip files of the pretraining split (at least two)."""
    folder = split_dir(config.dataset, config.split)
    files = clip_files(folder) if folder.is_dir() else []
    if len(files) < 2:
        raise InputError(f"needs at least 2 clips (found {len(files)})", file=str(folder), field="pretrain.dataset")
    return files


def _held_out(owner: np.ndarray, clips: int, fraction: float, rng: np.random.Generator) -> np.ndarray:
    """Mask of the samples whose clip is among a seeded ``fraction`` of the clips (at least one) held out."""
    val_clips = rng.permutation(clips)[: max(1, int(round(fraction * clips)))]
    return np.isin(owner, val_clips)


def pretrain_simcnn(config: PretrainConfig) -> dict:
    """Train the SimCNN trunk on :data:`TARGETS`; write its weights to ``config.out``; return the validation metrics
    (``{"val": {target: balanced accuracy or MAE}, "chance": {... of the best constant}, "frames": N, ...}``)."""
    from safetensors.torch import save_file

    files = _pretrain_files(config)
    torch.manual_seed(config.seed)
    frames, targets, owner = draw_frames(files, config.frames_per_clip, config.seed, config.progress)
    rng = np.random.default_rng(config.seed)
    is_val = _held_out(owner, len(files), config.val_fraction, rng)
    train_idx, val_idx = np.flatnonzero(~is_val), np.flatnonzero(is_val)

    encoder = SimCNNEncoder(seed=config.seed)
    net = encoder.network()
    heads = SignalHeads(encoder.dim)
    params = [*net.parameters(), *heads.parameters()]
    optim = torch.optim.AdamW(params, lr=config.lr, weight_decay=config.weight_decay)
    steps = config.epochs * math.ceil(train_idx.size / config.batch_size)
    sched = torch.optim.lr_scheduler.OneCycleLR(optim, max_lr=config.lr, total_steps=steps, pct_start=0.15)
    y = torch.from_numpy(targets)
    pos_weight = positive_weights(y[torch.as_tensor(train_idx)])
    with _progress(config.progress) as bar:
        task = bar.add_task("pretraining simcnn", total=steps, info="")
        for epoch in range(config.epochs):
            net.train()
            order = train_idx[rng.permutation(train_idx.size)]
            running = 0.0
            for b in range(0, order.size, config.batch_size):
                idx = order[b:b + config.batch_size]
                loss, _ = signal_loss(heads(net(encoder.preprocess(frames[idx]))), y[idx], pos_weight)
                optim.zero_grad()
                loss.backward()
                optim.step()
                sched.step()
                running = 0.9 * running + 0.1 * float(loss.detach()) if b else float(loss.detach())
                bar.update(task, advance=1, info=f"epoch {epoch + 1} loss {running:.3f}")
    net.eval()
    val_pred = _batched_forward(encoder, heads, frames[val_idx])
    val_y = y[val_idx]
    chance = {}
    for j, name in enumerate(TARGETS):  # the best constant guess, to read the accuracies against
        col = val_y[:, j]
        if name in MASK_BY:
            col = col[val_y[:, TARGETS.index(MASK_BY[name])] > 0.5]
        if col.numel() == 0:
            chance[name] = math.nan
        elif name in BINARY:
            chance[name] = 0.5 if 0 < int((col > 0.5).sum()) < col.numel() else 1.0
        else:
            chance[name] = float((col - col.median()).abs().mean())
    out = Path(config.out)
    if out.suffix != ".safetensors":
        raise InputError("must end in .safetensors", file=str(out), field="pretrain.out")
    out.parent.mkdir(parents=True, exist_ok=True)
    state = {k: v.detach().contiguous().clone() for k, v in net.state_dict().items()}
    save_file(state, str(out), metadata={"testbed": json.dumps({"pretrain": config.to_dict(),
                                                                 "targets": list(TARGETS)}, sort_keys=True)})
    return {"val": head_metrics(val_pred, val_y), "chance": chance, "frames": int(len(frames)),
            "val_frames": int(val_idx.size), "weights": str(out), "weights_sha256": file_sha256(out)}


def extract_features(dataset: str | Path, split: str, weights: str | Path | None, tag: str = "simcnn",
                     progress: bool = True, crop_weights: str | Path | None = None, frames: bool = True) -> Path:
    """Encode every clip of a split with the frozen SimCNN (``weights``; None = seeded random) into
    ``features/<tag>/<clip>.npy`` (T×1024 float32) and, with ``crop_weights`` (the crop encoder), its pixel object
    slots into ``<clip>.objects.npy`` (:func:`clip_object_slots`); clips already encoded with the same weights are
    kept. ``frames=False`` (a model that reads no frame features) encodes no frame: ``<clip>.npy`` is T×0 and the
    folder's encoder is None."""
    folder = split_dir(dataset, split)
    files = clip_files(folder) if folder.is_dir() else []
    if not files:
        raise InputError(f"no clips in split {split!r}", file=str(folder), field="dataset")
    if not frames and crop_weights is None:
        raise InputError("frames=False leaves only the object slots: needs crop_weights", field="features")
    encoder = SimCNNEncoder(weights) if frames else None
    crop_encoder = None
    if crop_weights is not None:
        crop_encoder = CropEncoder(crop_weights)
    digest = (file_sha256(weights) if weights else "seed0") if frames else "no-frames"
    slots_digest = None
    if crop_weights is not None:
        slots_digest = f"{file_sha256(crop_weights)}+{SLOTS_FORMAT}"
    target = folder / FEATURES_DIR / tag
    target.mkdir(parents=True, exist_ok=True)
    info_file = target / ENCODER_FILE
    info = {"encoder": None if encoder is None else encoder.name, "dim": 0 if encoder is None else encoder.dim,
            "weights_sha256": digest,
            "weights": None if weights is None else str(weights), "objects_sha256": slots_digest,
            "crop_weights": None if crop_weights is None else str(crop_weights)}
    old = json.loads(info_file.read_text()) if info_file.is_file() else {}
    if old and old.get("weights_sha256") != digest:
        for stale in target.glob("*.npy"):  # frame features and object slots alike
            stale.unlink()
    elif old and old.get("objects_sha256") != slots_digest:  # other crop weights or another slot layout
        for stale in target.glob("*.objects.npy"):
            stale.unlink()
    info_file.unlink(missing_ok=True)  # written last: a feature set without it is incomplete
    with _progress(progress) as bar:
        task = bar.add_task(f"encoding {split}", total=len(files), info="")
        for f in files:
            dest = target / f"{f.stem}.npy"
            if crop_encoder is not None and not dest.with_suffix(".objects.npy").is_file():
                clip = read_clip(f, ("det", "tracks", "crops", "frame_size", "fps"))
                tmp = target / f".{f.stem}.objects.tmp.npy"
                np.save(tmp, clip_object_slots(clip, crop_encoder).astype(np.float32))
                tmp.replace(dest.with_suffix(".objects.npy"))
            if not dest.is_file():
                tmp = target / f".{f.stem}.tmp.npy"
                if encoder is None:
                    np.save(tmp, np.zeros((read_clip(f, ("tracks",))["tracks"].shape[0], 0), dtype=np.float32))
                else:
                    np.save(tmp, encoder.encode(read_clip(f, ("frames",))["frames"]).astype(np.float32))
                tmp.replace(dest)
            bar.advance(task)
    info_file.write_text(json.dumps(info, indent=1, sort_keys=True))
    return target


# ------------------------------------------------------------------------------------------------ object crops

CROP_TARGETS: tuple[str, ...] = ("brake_light", "indicator_left", "indicator_right", "road_user")
"""What the crop encoder learns to read from one crop: lamps as lit in this frame (from the clip's exact relative
states) and whether the box frames a road user at all (0 for the detector's false positives)."""


def draw_crops(files: list[Path], per_clip: int, seed: int,
               progress: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(crops N×32×32×3, targets N×len(CROP_TARGETS), clip index N): up to ``per_clip`` filled slots per clip,
    drawn at random (seeded) over its distinct frames."""
    rng = np.random.default_rng(seed)
    crops, targets, owner = [], [], []
    with _progress(progress) as bar:
        task = bar.add_task("reading crops", total=len(files), info="")
        for i, f in enumerate(files):
            clip = read_clip(f, ("crops", "det", "tracks", "object_truth", "meta"))
            meta = clip["meta"]
            lo = int(meta.get("padded_start", 0))
            hi = clip["det"].shape[0] - int(meta.get("padded_end", 0))
            t_idx, k_idx = np.nonzero(clip["det"][lo:hi, :, 5] > 0)
            if t_idx.size:
                pick = rng.permutation(t_idx.size)[:per_clip]
                t_sel, k_sel = t_idx[pick] + lo, k_idx[pick]
                truth = clip["object_truth"][t_sel, k_sel]
                real = (clip["tracks"][t_sel, k_sel] < FALSE_POSITIVE_ID0).astype(np.float32)
                crops.append(clip["crops"][t_sel, k_sel])
                targets.append(np.concatenate((truth[:, 4:7], real[:, None]), axis=1))
                owner.extend([i] * len(pick))
            bar.advance(task)
    if not crops:
        raise InputError("the clips hold no detected objects", field="pretrain.dataset")
    return np.concatenate(crops), np.concatenate(targets).astype(np.float32), np.array(owner)


def pretrain_crops(config: PretrainConfig, out: str | Path) -> dict:
    """Train the crop encoder (:class:`model.encoders.crop.CropCNN`) with linear heads on :data:`CROP_TARGETS`
    (positive-weighted BCE); write its weights to ``out``; return the validation balanced accuracies beside
    chance (0.5) as ``{"val": {...}, "crops": N, "val_crops": M, "weights", "weights_sha256"}``."""
    from safetensors.torch import save_file

    files = _pretrain_files(config)
    torch.manual_seed(config.seed)
    crops, targets, owner = draw_crops(files, config.crops_per_clip, config.seed, config.progress)
    rng = np.random.default_rng(config.seed + 1)
    is_val = _held_out(owner, len(files), config.val_fraction, rng)
    train_idx, val_idx = np.flatnonzero(~is_val), np.flatnonzero(is_val)
    encoder = CropEncoder(seed=config.seed)
    net, heads = encoder.net, nn.Linear(encoder.dim, len(CROP_TARGETS))
    y = torch.from_numpy(targets)
    pos = y[torch.as_tensor(train_idx)].sum(0)
    pos_weight = ((len(train_idx) - pos) / pos.clamp(min=1.0)).clamp(1.0, 20.0)
    params = [*net.parameters(), *heads.parameters()]
    optim = torch.optim.AdamW(params, lr=config.lr, weight_decay=config.weight_decay)
    steps = config.crop_epochs * math.ceil(train_idx.size / config.batch_size)
    sched = torch.optim.lr_scheduler.OneCycleLR(optim, max_lr=config.lr, total_steps=steps, pct_start=0.15)
    with _progress(config.progress) as bar:
        task = bar.add_task("pretraining the crop encoder", total=steps, info="")
        for epoch in range(config.crop_epochs):
            net.train()
            order = train_idx[rng.permutation(train_idx.size)]
            for b in range(0, order.size, config.batch_size):
                idx = order[b:b + config.batch_size]
                logits = heads(net(encoder.preprocess(crops[idx])))
                loss = F.binary_cross_entropy_with_logits(logits, y[idx], pos_weight=pos_weight)
                optim.zero_grad()
                loss.backward()
                optim.step()
                sched.step()
                bar.update(task, advance=1, info=f"epoch {epoch + 1} loss {float(loss.detach()):.3f}")
    net.eval()
    with torch.no_grad():
        pred = torch.cat([heads(net(encoder.preprocess(crops[val_idx[s:s + 512]])))
                          for s in range(0, val_idx.size, 512)])
    val_y = y[torch.as_tensor(val_idx)]
    val = {}
    for j, name in enumerate(CROP_TARGETS):
        val[name] = balanced_accuracy(pred[:, j], val_y[:, j]) if len(val_y) else math.nan
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_file({k: v.detach().contiguous().clone() for k, v in net.state_dict().items()}, str(out),
              metadata={"testbed": json.dumps({"pretrain": config.to_dict(), "targets": list(CROP_TARGETS)},
                                              sort_keys=True)})
    return {"val": val, "crops": int(len(crops)), "val_crops": int(val_idx.size), "weights": str(out),
            "weights_sha256": file_sha256(out)}


def clip_object_slots(clip: dict, crop_encoder) -> np.ndarray:
    """T×19×(GEOMETRY_DIM + CROP_DIM) pixel object slots of one clip (keys det, tracks, crops, frame_size, fps):
    box geometry over time from the boxes and tracker ids, crop features of the filled slots."""
    width, height = (int(v) for v in clip["frame_size"])
    geometry = clip_geometry(clip["det"], clip["tracks"], width, height, float(clip["fps"]))
    filled = clip["det"][..., 5] > 0
    appearance = np.zeros((*filled.shape, crop_encoder.dim), dtype=np.float32)
    appearance[filled] = crop_encoder.encode(clip["crops"][filled])
    return np.stack([object_features(g, a) for g, a in zip(geometry, appearance)])


# ------------------------------------------------------------------------------------------ per-object states

def _state_rows(folder: Path, tag: str, files: list[Path], with_truth: bool) -> tuple[list[np.ndarray], ...]:
    """Per clip: pixel slots T×19×D, ego T×2 and (``with_truth``) exact states T×19×7 and the real-object mask T×19
    (filled, not a false positive)."""
    slots, egos, truths, real = [], [], [], []
    for f in files:
        path = folder / FEATURES_DIR / tag / f"{f.stem}.objects.npy"
        if not path.is_file():
            raise InputError("pixel object slots not extracted for this clip (extract the features first)",
                             file=str(path), field="pretrain.dataset")
        slots.append(np.load(path, allow_pickle=False))
        clip = read_clip(f, ("ego", "object_truth", "tracks") if with_truth else ("ego",))
        egos.append(clip["ego"].astype(np.float32))
        if with_truth:
            truths.append(clip["object_truth"].astype(np.float32))
            real.append((slots[-1][..., 0] > 0) & (clip["tracks"] < FALSE_POSITIVE_ID0))
    return slots, egos, truths, real


def _fit_state(x: torch.Tensor, y: torch.Tensor, config: PretrainConfig, seed: int, label: str,
               progress) -> StateNet:
    """One :class:`~model.encoders.state.StateNet` fitted on rows ``x`` (STATE_IN) → ``y`` (4 scaled readings,
    3 lamp states): smooth L1 on the readings, BCE ×0.3 on the lamps, AdamW at half the pretraining ``lr`` on
    batches of 8 × ``batch_size`` rows (one row is one object in one frame: cheap). The fit starts from ``seed``
    (initialisation, then one torch permutation of the rows per epoch)."""
    torch.manual_seed(seed)
    net = StateNet()
    net.mean.copy_(x.mean(0))
    net.std.copy_(x.std(0) + 1e-3)
    optim = torch.optim.AdamW(net.body.parameters(), lr=config.lr / 2, weight_decay=config.weight_decay)
    batch = 8 * config.batch_size
    task = progress.add_task(f"state estimator ({label})", total=config.state_epochs, info="")
    for epoch in range(config.state_epochs):
        net.train()
        order = torch.randperm(len(x))
        for b in range(0, len(x), batch):
            idx = order[b:b + batch]
            out = net(x[idx])
            loss = F.smooth_l1_loss(out[:, :4], y[idx, :4], beta=0.05) + \
                0.3 * F.binary_cross_entropy_with_logits(out[:, 4:], y[idx, 4:])
            optim.zero_grad()
            loss.backward()
            optim.step()
        progress.update(task, advance=1, info=f"epoch {epoch + 1} loss {float(loss.detach()):.3f}")
    return net.eval()


def _estimator(nets: list[StateNet]) -> StateEstimator:
    """One fit as itself, several as their :class:`~model.encoders.state.StateEnsemble`."""
    return StateEstimator(net=nets[0] if len(nets) == 1 else StateEnsemble(nets))


def _state_xy(slots: list[np.ndarray], egos: list[np.ndarray], truths: list[np.ndarray],
              real: list[np.ndarray], clips: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
    """Training rows of the given clips: real objects only (a false positive has no state to learn)."""
    xs, ys = [], []
    for i in clips:
        t, k = np.nonzero(real[i])
        ego = egos[i][t] / EGO_SCALE
        xs.append(np.concatenate((slots[i][t, k], ego), axis=1))
        truth = truths[i][t, k]
        ys.append(np.concatenate((truth[:, :4] / STATE_SCALE, truth[:, 4:7]), axis=1))
    return torch.from_numpy(np.concatenate(xs)).float(), torch.from_numpy(np.concatenate(ys)).float()


def state_errors(estimates: list[np.ndarray], truths: list[np.ndarray], real: list[np.ndarray]) -> dict:
    """RMSE of range, lateral offset, range rate and lateral speed (SI units) and lamp accuracy at 0.5, per range
    band, of sensor-layout estimates against exact states."""
    est = np.concatenate([e[r] for e, r in zip(estimates, real)])
    tru = np.concatenate([t[r] for t, r in zip(truths, real)])
    out: dict[str, dict] = {}
    names = ("range_m", "lateral_m", "range_rate_ms", "lateral_speed_ms")
    for lo, hi in ((0, 15), (15, 30), (30, 50), (50, 1000)):
        sel = (tru[:, 0] >= lo) & (tru[:, 0] < hi)
        if not sel.any():
            continue
        err = est[sel][:, 1:5] * STATE_SCALE - tru[sel][:, :4]
        band = {f"rmse_{n}": float(np.sqrt((err[:, j] ** 2).mean())) for j, n in enumerate(names)}
        band["rows"] = int(sel.sum())
        out[f"{lo}-{hi}m" if hi < 1000 else f">{lo}m"] = band
    lit = est[:, 5:8] > 0.5
    out["lamps_accuracy"] = {n: float((lit[:, j] == (tru[:, 4 + j] > 0.5)).mean())
                             for j, n in enumerate(("brake_light", "indicator_left", "indicator_right"))}
    return out


def pretrain_state(config: PretrainConfig, out: str | Path, splits: Sequence[str] = ("test",),
                   tag: str = "simcnn") -> dict:
    """Fit the state estimator (:mod:`model.encoders.state`) on ``config.split``'s pixel slots and exact states,
    write its weights to ``out`` and each clip's estimates to ``features/<tag>/<clip>.state.npy``.

    The training split's clips get **out-of-fold** estimates: ``config.state_folds`` estimators, each fitted on the
    other folds' clips, so the temporal model trains on estimates as noisy as those it meets on unseen clips (an
    estimator's errors on its own training rows are a third smaller). The other ``splits`` and the closed loop use
    the estimator fitted on all training clips. With ``config.state_members`` = M > 1 this is done M times, member
    ``m`` from seed ``config.seed + m`` (its own fold split too): a training clip's estimate averages the M fold
    fits that did not see it, the saved estimator is the ensemble of the M fits on all clips. Returns
    ``{"val": out-of-fold errors (:func:`state_errors`), "rows", "weights", "weights_sha256"}``."""
    from safetensors.torch import save_file

    files = _pretrain_files(config)
    folder = split_dir(config.dataset, config.split)
    _objects_digest(folder / FEATURES_DIR / tag)  # before any fit: the slots must be there
    slots, egos, truths, real = _state_rows(folder, tag, files, with_truth=True)
    x, y = _state_xy(slots, egos, truths, real, np.arange(len(files)))
    folds: list[np.ndarray] = []  # per member: each clip's fold
    fits: list[list[StateNet]] = []  # per member: the fit of each fold, on the other folds' clips
    finals: list[StateNet] = []
    with _progress(config.progress) as bar:
        for m in range(config.state_members):
            seed = config.seed + m
            member = f"member {m + 1} of {config.state_members}, " if config.state_members > 1 else ""
            # a seeded uniform draw per clip puts it in one fold; fold k's clips are estimated by the fit on the others
            folds.append((np.random.default_rng(seed).random(len(files)) * config.state_folds).astype(int))
            fits.append([_fit_state(*_state_xy(slots, egos, truths, real, np.flatnonzero(folds[m] != k)), config, seed,
                                    f"{member}fold {k + 1} of {config.state_folds}", bar)
                         for k in range(config.state_folds)])
            finals.append(_fit_state(x, y, config, seed, f"{member}all clips", bar))
    # a clip's estimator: each member's fit that did not see it (one per distinct combination of folds)
    held_out: dict[tuple[int, ...], StateEstimator] = {}
    estimates = []
    for i, (s_i, e_i) in enumerate(zip(slots, egos)):
        key = tuple(int(f[i]) for f in folds)
        if key not in held_out:
            held_out[key] = _estimator([fits[m][k] for m, k in enumerate(key)])
        estimates.append(held_out[key].slots(s_i, e_i))
    final = _estimator(finals)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_file({k: v.detach().contiguous().clone() for k, v in final.state_dict().items()}, str(out),
              metadata={"testbed": json.dumps({"pretrain": config.to_dict(), "folds": config.state_folds,
                                               "members": config.state_members}, sort_keys=True)})
    digest = file_sha256(out)
    _write_states(folder / FEATURES_DIR / tag, files, estimates, digest, "out-of-fold")
    for split in splits:
        other = split_dir(config.dataset, split)
        other_files = clip_files(other)
        o_slots, o_egos, _, _ = _state_rows(other, tag, other_files, with_truth=False)
        _write_states(other / FEATURES_DIR / tag, other_files, [final.slots(s, e) for s, e in zip(o_slots, o_egos)],
                      digest, "final")
    return {"val": state_errors(estimates, truths, real), "rows": int(len(x)), "weights": str(out),
            "weights_sha256": digest}


def _objects_digest(target: Path) -> str:
    """The digest of the pixel object slots in a feature folder (its encoder stamp's ``objects_sha256``), or one
    InputError naming the folder when none were extracted."""
    info = json.loads((target / ENCODER_FILE).read_text()) if (target / ENCODER_FILE).is_file() else {}
    if not info.get("objects_sha256"):
        raise InputError("no pixel object slots extracted (extract the features with the crop encoder first)",
                         file=str(target), field="pretrain.dataset")
    return str(info["objects_sha256"])


def _write_states(target: Path, files: list[Path], estimates: list[np.ndarray], digest: str, estimator: str) -> None:
    """Each clip's ``<clip>.state.npy`` (atomically), then the folder's :data:`STATE_FILE` stamp, last: the
    estimator's digest and that of the object slots the estimates came from."""
    objects_sha256 = _objects_digest(target)
    (target / STATE_FILE).unlink(missing_ok=True)
    for f, est in zip(files, estimates):
        tmp = target / f".{f.stem}.state.tmp.npy"
        np.save(tmp, est.astype(np.float32))
        tmp.replace(target / f"{f.stem}.state.npy")
    (target / STATE_FILE).write_text(json.dumps({"weights_sha256": digest, "objects_sha256": objects_sha256,
                                                 "estimator": estimator, "clips": len(files)}, indent=1,
                                                sort_keys=True))


def states_current(dataset: str | Path, splits: Sequence[str], weights: str | Path, tag: str = "simcnn") -> bool:
    """Whether every split's state estimates were written by the estimator ``weights`` from its current object
    slots (a recipe reuses them only then)."""
    weights = Path(weights)
    if not weights.is_file():
        return False
    digest = file_sha256(weights)
    for split in splits:
        target = split_dir(dataset, split) / FEATURES_DIR / tag
        if not (target / STATE_FILE).is_file() or not (target / ENCODER_FILE).is_file():
            return False
        done = json.loads((target / STATE_FILE).read_text())
        if done.get("weights_sha256") != digest or done.get("objects_sha256") != _objects_digest(target):
            return False
    return True
