"""Training and evaluation of the Dual-Branch model on any registered dataset kind of per-frame features.

Defaults are the paper's setup: Adam lr 1e-3 (threshold τ 0.1), weight decay 1e-4 (L2, not on τ or the loss weights),
ReduceLROnPlateau factor 0.5 / patience 3, batch 10, 30 epochs, loss weights learnt from 1:1:1. The checkpoint is the
epoch with the best validation AP — the validation split is drawn (stratified, seeded) from the training split; the
test split is never looked at. Seeded and deterministic on the CPU: the same config and thread count give the same
checkpoint bytes.

Resuming (``TrainConfig.resume_from``, the paper's self-improving loop): the parent checkpoint's model weights, τ and
learned loss weights are loaded (safetensors, no pickles); the optimiser and the LR schedule are not stored, so they
start afresh at ``lr``. With ``text_bank`` the new bank's class embeddings X replace the parent's (same encoder and
embedding size; the number of rows may change, e.g. a bank grown by ``textbank build --from-archive --per-type``),
otherwise the parent's X is kept. The model shape comes from the parent. The new checkpoint's ``resume`` metadata
records the parent's sha256 and both bank hashes.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F

from envs.errors import InputError
from model.checkpoint import Checkpoint, file_sha256, load_checkpoint, save_checkpoint
from model.datasets import ClipDataset, get_dataset, parse_dataset_spec
from model.dual_branch import AUX_HORIZONS_S, DualBranchConfig, DualBranchModel
from model.encoders.crop import CropEncoder
from model.encoders.frame import FrameEncoder, SimCNNEncoder
from model.encoders.state import StateEstimator
from model.ensemble import AnyDualBranch, DualBranchEnsemble
from model.learned import LearnedAnticipator
from model.losses import LearnedLossWeights, frame_time_loss, mil_loss, video_ce_loss
from model.metrics import FAR_RATE, MODES, evaluate
from model.objects import EGO_DIM, GEOMETRY_DIM, mirror_slots
from model.textbank import DEFAULT_REPORTS, TextBank, build_text_bank

LOSS_NAMES = ("ce", "time", "mil")
# AUX_HORIZONS_S (from model.dual_branch): a frame of a positive clip is 1 for horizon h when its contact is at most
# h seconds ahead (negatives: 0 everywhere).
SELECT_BY = ("ap", "tta_at_far")


NEUTRAL_FIELDS: dict[str, object] = {"modality_dropout": 0.0, "state_weights": None, "mirror": False,
                                     "kinematics": False, "members": 1}
""":class:`TrainConfig` fields added after checkpoints were built, and the value at which they change nothing."""


@dataclass
class TrainConfig:
    """Everything a training run depends on (stored in the checkpoint).

    :param dataset: ``KIND:PATH`` of a registered dataset kind
    :param out: checkpoint file to write (``.safetensors``)
    :param split: training split of the dataset
    :param dataset_kwargs: extra keyword arguments for the dataset factory (e.g. ``fps`` for ``paper``)
    :param text_bank: saved :class:`TextBank` (``.npz``); None builds one from the built-in reports with
        ``text_encoder`` (or, when resuming, keeps the parent's bank)
    :param text_encoder: encoder for the built-in reports
    :param cache_dir: text-bank cache folder
    :param encoder_weights: weights file of the frame encoder the features came from (simcnn), shipped in the checkpoint
    :param crop_weights: weights file of the crop encoder the pixel object slots came from, shipped in the checkpoint
    :param state_weights: weights file of the state estimator the ``estimated`` object slots came from, shipped in
        the checkpoint (:mod:`model.encoders.state`)
    :param limit: use only the first N clips of the split (quick runs)
    :param text_loss: train with the text branch's MIL loss; False is the paper's "text branch removed" ablation
        (the similarities then get no training signal and the classifier learns from L_ce and L_t alone)
    :param resume_from: parent checkpoint to continue training from (its model shape overrides ``hidden_dim``,
        ``num_heads``, ``window``, ``dropout`` and ``kinematics``); ``text_bank`` then swaps in a new bank, None keeps
        the parent's
    :param aux_weight: weight of the auxiliary look-ahead loss (per frame, "contact within h seconds" for each h in
        :data:`AUX_HORIZONS_S`, from the clip's toa; 0 = off, the paper's three losses alone)
    :param frame_features: feed the frame encoder's features to the model; False with object slots trains on the
        slots alone (the frame features of the dataset are not read into the model)
    :param modality_dropout: probability, drawn per training clip and per input, that the clip's frame features
        are zeroed and, independently, that its object slots' crop-appearance columns are zeroed (box geometry, class
        and the ego's state stay): the model cannot lean on one modality alone, so box motion (looming, drift) keeps a
        say when the frame or crop features of a scene it never saw mislead it. 0 = off. Inference always sees every
        input.
    :param mirror: train on each clip or, with probability 1/2 drawn per clip and per batch, on its mirror image about
        the ego's longitudinal axis (:func:`model.objects.mirror_slots`: lateral offsets and speeds negated, left and
        right indicators swapped). A scene and its mirror image are equally dangerous, and a model trained without it
        answered them differently (frame probabilities 0.08 apart on average over the held-out clips, 0.25 at the 90th
        percentile; ``bench/RESULTS-notes.md``). Needs object slots in the sensor layout (``estimated`` or
        ``sensor``) and ``frame_features`` False: a frame feature has no mirror image short of re-encoding the frame.
    :param kinematics: give each object slot's embedding :func:`model.objects.kinematic_features` of it too (the
        closing rate over the range, the lateral offset at contact, the required deceleration), which a small MLP over
        the scaled readings would only approximate (:attr:`DualBranchConfig.kinematics`). Needs object slots in the
        sensor layout (``estimated`` or ``sensor``).
    :param select_by: validation metric that picks the kept epoch: ``ap`` (the paper's), or ``tta_at_far`` (mean
        time-to-accident of positives at a 5 % false-alarm rate on the validation clips, AP breaking ties)
    :param members: train this many models and ship them as one ensemble whose probabilities are averaged
        (:mod:`model.ensemble`). Member m draws its weights, shuffling and augmentation from ``seed + m``; every
        member trains on the same clips and keeps its epoch by the same validation clips (the split is drawn from
        ``seed``), so member 0 is the model ``members: 1`` trains. 1 = one model.
    """

    dataset: str
    out: Path
    split: str = "train"
    dataset_kwargs: dict = field(default_factory=dict)
    text_bank: Path | None = None
    text_encoder: str = "minilm"
    cache_dir: Path | None = None
    encoder_weights: Path | None = None
    crop_weights: Path | None = None
    state_weights: Path | None = None
    epochs: int = 30
    batch_size: int = 10
    lr: float = 1e-3
    threshold_lr: float = 0.1
    weight_decay: float = 1e-4
    plateau_factor: float = 0.5
    plateau_patience: int = 3
    val_fraction: float = 0.1
    seed: int = 0
    hidden_dim: int = 512
    num_heads: int = 8
    window: int = 50
    dropout: float = 0.1
    mil_k: int = 20
    text_loss: bool = True
    aux_weight: float = 0.0
    select_by: str = "ap"
    frame_features: bool = True
    modality_dropout: float = 0.0
    mirror: bool = False
    kinematics: bool = False
    members: int = 1
    limit: int | None = None
    resume_from: Path | None = None
    progress: bool = True

    def __post_init__(self) -> None:
        checks = {"epochs": self.epochs >= 1, "batch_size": self.batch_size >= 1, "lr": self.lr > 0,
                  "threshold_lr": self.threshold_lr >= 0, "weight_decay": self.weight_decay >= 0,
                  "val_fraction": 0 < self.val_fraction < 1, "window": self.window >= 1, "mil_k": self.mil_k >= 1,
                  "aux_weight": self.aux_weight >= 0, "members": self.members >= 1,
                  "modality_dropout": 0 <= self.modality_dropout < 1, "select_by": self.select_by in SELECT_BY}
        for name, ok in checks.items():
            if not ok:
                raise InputError(f"out of range (got {getattr(self, name)!r})", field=name)

    def to_dict(self) -> dict:
        """The fields (paths as strings); fields added later are left out at the value that trains as before
        (:data:`NEUTRAL_FIELDS`), so a recipe's stage stamps from before they existed still match."""
        d = asdict(self)
        return {k: (str(v) if isinstance(v, Path) else v) for k, v in d.items()
                if k != "progress" and not (k in NEUTRAL_FIELDS and v == NEUTRAL_FIELDS[k])}


@dataclass
class FeatureSet:
    """A dataset split in memory: N×T×D features (zero padded), lengths, labels, toas, and optionally N×T×K×F object
    slots (K = the most slots any frame fills)."""

    features: torch.Tensor
    lengths: torch.Tensor
    labels: torch.Tensor
    toas: torch.Tensor
    fps: float
    ids: list[str]
    objects: torch.Tensor | None = None

    def __len__(self) -> int:
        return int(self.labels.numel())

    def batch(self, idx: np.ndarray) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
        sel = torch.as_tensor(idx, dtype=torch.long)
        t = int(self.lengths[sel].max())
        return self.features[sel, :t].float(), self.lengths[sel], self.labels[sel], self.toas[sel]

    def objects_for(self, idx: np.ndarray) -> torch.Tensor | None:
        """The object slots of the clips ``idx``, cut to the same frames as :meth:`batch` (None without slots)."""
        if self.objects is None:
            return None
        sel = torch.as_tensor(idx, dtype=torch.long)
        return self.objects[sel, : int(self.lengths[sel].max())].float()


def _progress(enabled: bool):
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    return Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeRemainingColumn(),
                    TextColumn("{task.fields[info]}"), disable=not enabled, transient=False)


def load_features(dataset: ClipDataset, limit: int | None = None, progress: bool = False,
                  encoder: "FrameEncoder | None" = None) -> FeatureSet:
    """Read every clip of ``dataset`` into one padded tensor (float16 when above 512 MB, to halve memory).

    :param encoder: encodes clips that hold frames instead of features (64 frames at a time); without one such clips
        are an error
    """
    n = len(dataset) if limit is None else min(limit, len(dataset))
    items = []
    with _progress(progress) as bar:
        task = bar.add_task(f"reading {dataset.kind}:{dataset.split}", total=n, info="")
        for i in range(n):
            item = dataset[i]
            if item.features is None:
                if encoder is None:
                    raise InputError("training needs per-frame features; this dataset holds frames (extract "
                                     "features first)", file=str(dataset.root), field="dataset")
                chunks = range(0, item.num_frames, 64)
                frames = np.concatenate([encoder.encode(item.frames[c:c + 64]) for c in chunks])  # type: ignore[index]  # no features: frames
                item = replace(item, features=frames, frames=None)
            items.append(item)
            bar.advance(task)
    t = max(it.num_frames for it in items)
    d = items[0].features.shape[1]  # type: ignore[union-attr]  # every item has features now
    dtype = torch.float16 if n * t * d * 4 > 512 * 2**20 else torch.float32
    feats = torch.zeros(n, t, d, dtype=dtype)
    for i, it in enumerate(items):
        feats[i, : it.num_frames] = torch.from_numpy(it.features).to(dtype)
    objects = None
    if items[0].objects is not None:
        k = max(1, max(int(np.flatnonzero((it.objects[..., 0] > 0.5).any(axis=0)).max(initial=-1)) + 1  # type: ignore[index]
                       for it in items))
        f = items[0].objects.shape[2]
        odtype = torch.float16 if n * t * k * f * 4 > 512 * 2**20 else torch.float32
        objects = torch.zeros(n, t, k, f, dtype=odtype)
        for i, it in enumerate(items):
            objects[i, : it.num_frames] = torch.from_numpy(it.objects[:, :k]).to(odtype)  # type: ignore[index]  # all have slots
    return FeatureSet(feats, torch.tensor([it.num_frames for it in items]), torch.tensor([it.label for it in items]),
                      torch.tensor([it.toa for it in items]), dataset.fps, [it.id for it in items], objects)


def stratified_split(labels: np.ndarray, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(train, val) indices: ``fraction`` of each class (at least one when it has two or more) goes to val."""
    rng = np.random.default_rng(seed)
    train: list[np.ndarray] = []
    val: list[np.ndarray] = []
    for cls in (0, 1):
        idx = np.flatnonzero(labels == cls)
        idx = idx[rng.permutation(idx.size)]
        k = int(round(fraction * idx.size))
        k = max(k, 1) if idx.size >= 2 else 0
        val.extend(idx[:k])
        train.extend(idx[k:])
    return np.sort(np.array(train, dtype=np.int64)), np.sort(np.array(val, dtype=np.int64))


def aux_targets(labels: torch.Tensor, toas: torch.Tensor, t: int, fps: float) -> torch.Tensor:
    """B×T×len(AUX_HORIZONS_S) look-ahead targets: 1 where a positive's contact is 0..h seconds ahead."""
    ahead = (toas.float()[:, None] - torch.arange(t, dtype=torch.float32)[None, :]) / fps  # B×T [s]
    horizons = torch.tensor(AUX_HORIZONS_S)
    within = (ahead[..., None] >= 0) & (ahead[..., None] <= horizons)
    return (within & labels.bool()[:, None, None]).float()


def drop_modalities(feats: torch.Tensor, objects: torch.Tensor | None, p: float, rng: np.random.Generator,
                    appearance: slice | None) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Modality dropout of one training batch (B×T×D frame features, B×T×K×F slots): each clip's frame features are
    zeroed with probability ``p``, and independently its slots' ``appearance`` columns (None: no such columns).
    The inputs are not modified; the draws come from ``rng`` (the run's seeded generator), two per clip."""
    if p <= 0:
        return feats, objects
    draws = torch.from_numpy(rng.random((feats.shape[0], 2)) < p)
    feats = feats * (~draws[:, 0]).to(feats.dtype)[:, None, None]
    if objects is not None and appearance is not None:
        objects = objects.clone()
        cols = objects[..., appearance]
        objects[..., appearance] = cols * (~draws[:, 1]).to(cols.dtype)[:, None, None, None]
    return feats, objects


MIRROR_KINDS = ("estimated", "sensor")
"""Object-slot kinds in the sensor layout, the ones :func:`model.objects.mirror_slots` can mirror and
:func:`model.objects.kinematic_features` can read."""


def _reads_frame_features(config: TrainConfig, dataset: ClipDataset, resumed: Resumed | None) -> bool:
    """Whether the trained model will read frame features: the parent's when resuming, else ``frame_features`` on a
    dataset whose clips carry some (frames to encode, or T×D features with D > 0; an objects-only ``sensor``
    dataset's clips hold T×0). Reads one clip."""
    if resumed is not None:
        return bool(resumed.model.config.input_dim)
    if not config.frame_features or len(dataset) == 0:
        return False
    first = dataset[0]
    return first.features is None or first.features.shape[1] > 0


def _check_sensor_layout(config: TrainConfig, dataset: ClipDataset, frame_features: bool, path: str) -> None:
    """``mirror`` and ``kinematics`` need sensor-layout object slots, and ``mirror`` a model that reads no frame
    features (``frame_features``: :func:`_reads_frame_features`). One InputError line naming the field, before the
    data is loaded."""
    for name in ("kinematics", "mirror"):
        if getattr(config, name) and dataset.objects not in MIRROR_KINDS:
            raise InputError(f"{name} needs object slots of kind {' or '.join(MIRROR_KINDS)} "
                             f"(got {dataset.objects!r})", file=path, field=name)
    if config.mirror and frame_features:
        raise InputError("mirror needs frame_features: false (a frame feature has no mirror image)", file=path,
                         field="mirror")


def mirror_batch(objects: torch.Tensor, rng: np.random.Generator) -> torch.Tensor:
    """Each clip of a B×T×K×F slot batch replaced by its mirror image (:func:`model.objects.mirror_slots`) with
    probability 1/2, one draw per clip from ``rng`` (the run's seeded generator). The input is not modified."""
    flip = torch.from_numpy(rng.random(objects.shape[0]) < 0.5)
    return torch.where(flip[:, None, None, None], mirror_slots(objects), objects)


def compute_losses(model: DualBranchModel, weights: LearnedLossWeights, feats, lengths, labels, toas, fps: float,
                   mil_k: int, text_loss: bool = True, objects: torch.Tensor | None = None,
                   aux_weight: float = 0.0) -> tuple[torch.Tensor, torch.Tensor]:
    """(total, the three raw losses) of one batch, one batched forward.

    With ``text_loss`` False the MIL loss is held at 0, so neither it nor its learned weight moves the model. With
    ``aux_weight`` > 0 (and a model with auxiliary heads) the total adds ``aux_weight`` × the mean BCE of the
    look-ahead read-outs on real frames (:func:`aux_targets`).
    """
    out = model(feats if model.config.input_dim else None, objects)
    mil = mil_loss(out.similarities, labels, lengths, mil_k)
    parts = torch.stack([
        video_ce_loss(out.adjusted_logits, labels, toas, lengths),
        frame_time_loss(out.adjusted_logits, labels, toas, lengths, fps),
        mil if text_loss else mil * 0.0,
    ])
    total = weights(parts)
    if aux_weight > 0 and out.aux is not None:
        t = out.aux.shape[1]
        valid = (torch.arange(t)[None, :] < lengths[:, None]).float()[..., None]
        bce = F.binary_cross_entropy_with_logits(out.aux, aux_targets(labels, toas, t, fps), reduction="none")
        total = total + aux_weight * (bce * valid).sum() / (valid.sum() * out.aux.shape[2])
    return total, parts


@torch.no_grad()
def predict(model: AnyDualBranch, data: FeatureSet, idx: np.ndarray | None = None,
            batch_size: int = 32) -> tuple[np.ndarray, np.ndarray]:
    """(N×T P(accident), lengths) of the clips ``idx`` (all by default), model in eval mode."""
    model.eval()
    idx = np.arange(len(data)) if idx is None else idx
    t = int(data.lengths[torch.as_tensor(idx)].max()) if len(idx) else 0
    scores = np.zeros((len(idx), t), dtype=np.float64)
    for s in range(0, len(idx), batch_size):
        feats, lengths, _, _ = data.batch(idx[s:s + batch_size])
        out = model(feats if model.config.input_dim else None, data.objects_for(idx[s:s + batch_size]))
        scores[s:s + len(lengths), : feats.shape[1]] = out.probs.double().numpy()
    return scores, data.lengths[torch.as_tensor(idx)].numpy()


def score(model: AnyDualBranch, data: FeatureSet, idx: np.ndarray | None = None,
          modes: tuple[str, ...] = ("ustring",), far: float = FAR_RATE) -> dict[str, dict]:
    """Metrics of the model on ``data`` in each mode (each with the view at false-alarm rate ``far``)."""
    idx = np.arange(len(data)) if idx is None else idx
    scores, lengths = predict(model, data, idx)
    labels = data.labels[torch.as_tensor(idx)].numpy()
    toas = data.toas[torch.as_tensor(idx)].numpy()
    return {m: evaluate(scores, labels, toas, data.fps, mode=m, lengths=lengths, far=far)  # type: ignore[arg-type]  # modes are MODES
            for m in modes}


def _text_bank(config: TrainConfig) -> TextBank:
    if config.text_bank is not None:
        return TextBank.load(config.text_bank)
    return build_text_bank(DEFAULT_REPORTS, encoder=config.text_encoder, cache_dir=config.cache_dir)


def _encoder_state(encoder: str | None, weights: Path | None,
                   crop_weights: Path | None = None, state_weights: Path | None = None) -> dict[str, torch.Tensor]:
    """Tensors of the encoders to ship in the checkpoint: the frame encoder's (simcnn only; vgg16 comes from
    torchvision's file), the crop encoder's under ``crop.`` (pixel and estimated object slots) and the state
    estimator's under ``state.`` (estimated object slots)."""
    state: dict[str, torch.Tensor] = {}
    if encoder == "simcnn":
        state.update(SimCNNEncoder(weights).state_dict())
    if crop_weights is not None:
        state.update({f"crop.{k}": v for k, v in CropEncoder(crop_weights).state_dict().items()})
    if state_weights is not None:
        state.update({f"state.{k}": v for k, v in StateEstimator(state_weights).state_dict().items()})
    return state


@dataclass
class Resumed:
    """Starting point of a resumed training.

    :param model: the parent's weights with the (possibly swapped) bank, in train mode
    :param loss_weights: the parent's learned loss weights (1:1:1 when the parent stored none)
    :param bank: the bank now in the model (the new one, or the parent's rebuilt from its checkpoint)
    :param parent: the loaded parent checkpoint
    :param lineage: what goes into the new checkpoint's ``resume`` metadata
    """

    model: DualBranchModel
    loss_weights: LearnedLossWeights
    bank: TextBank
    parent: Checkpoint
    lineage: dict


def _parent_bank(ckpt: Checkpoint) -> TextBank:
    """The parent's bank as a :class:`TextBank`, from its X tensor and its ``text_bank`` metadata."""
    info = ckpt.meta.get("text_bank") or {}
    x = ckpt.model.text_embeddings.numpy().copy()
    names = info.get("classes") or ["non_accident", "accident"] + [f"class{i}" for i in range(2, x.shape[0])]
    try:
        return TextBank(x, tuple(names), str(info.get("encoder") or "unknown"), str(info.get("hash") or ""))
    except InputError as err:
        raise InputError(f"text_bank metadata does not match its tensor: {err.reason}", file=str(ckpt.path),
                         field="text_bank") from None


def resume_model(checkpoint: str | Path, text_bank: str | Path | TextBank | None = None) -> Resumed:
    """Load ``checkpoint`` for further training, swapping in ``text_bank``'s class embeddings when given.

    The text projection is E→D, so the new bank must have the parent's embedding size E and come from the parent's
    text encoder (another encoder's space means nothing to the learnt projection even at the same E); the number of
    rows may differ (:meth:`DualBranchModel.with_text_embeddings`).

    :raises InputError: a missing or corrupt checkpoint (naming it), or a bank of another size or encoder (naming the
        bank file and both sides)
    """
    parent = load_checkpoint(checkpoint)
    if isinstance(parent.model, DualBranchEnsemble):
        raise InputError(f"an ensemble of {len(parent.model.members)} models cannot be resumed: resuming trains "
                         "one model", file=str(checkpoint), field="checkpoint")
    old = _parent_bank(parent)
    model = parent.model
    bank = old
    if text_bank is not None:
        bank = text_bank if isinstance(text_bank, TextBank) else TextBank.load(text_bank)
        where = None if isinstance(text_bank, TextBank) else str(text_bank)
        theirs = f"{old.dim}-d {old.encoder} embeddings" if old.encoder != "unknown" else f"{old.dim}-d embeddings"
        if bank.dim != model.config.text_dim:
            raise InputError(f"the bank holds {bank.dim}-d {bank.encoder} embeddings but the text projection of "
                             f"{parent.path} takes {theirs}: rebuild the bank with the checkpoint's text encoder",
                             file=where, field="text_bank")
        if old.encoder != "unknown" and bank.encoder != old.encoder:
            raise InputError(f"the bank was encoded with {bank.encoder} but {parent.path} was trained on {theirs}: "
                             f"rebuild the bank with --encoder {old.encoder}", file=where, field="text_bank")
        model = model.with_text_embeddings(torch.from_numpy(bank.embeddings))
    loss_weights = LearnedLossWeights(LOSS_NAMES)
    if parent.loss_state:
        try:
            loss_weights.load_state_dict(parent.loss_state, strict=True)
        except RuntimeError as err:
            raise InputError(f"loss weights do not match: {str(err).splitlines()[0][:200]}", file=str(parent.path),
                             field="checkpoint") from None
    lineage = {"parent": str(checkpoint), "parent_sha256": file_sha256(parent.path),
               "parent_best_epoch": (parent.meta.get("metrics") or {}).get("best_epoch"),
               "parent_text_bank_hash": old.content_hash, "text_bank_hash": bank.content_hash,
               "parent_text_bank": {"hash": old.content_hash, "encoder": old.encoder, "classes": list(old.class_names)},
               "text_bank_swapped": text_bank is not None and bank.content_hash != old.content_hash}
    return Resumed(model.train(), loss_weights, bank, parent, lineage)


def _check_resume_data(parent: Checkpoint, dataset: ClipDataset, data: FeatureSet, path: str) -> None:
    """The resumed data must look like the parent's: same frame encoder, feature size and fps."""
    want = parent.model.config.input_dim
    if parent.encoder is not None and dataset.encoder is not None and parent.encoder != dataset.encoder:
        raise InputError(f"features come from {dataset.encoder} but {parent.path} was trained on {parent.encoder}",
                         file=path, field="dataset")
    if int(data.features.shape[2]) != want:
        raise InputError(f"features are {int(data.features.shape[2])}-d but {parent.path} expects {want}-d",
                         file=path, field="dataset")
    if data.fps != parent.fps:
        raise InputError(f"clips are at {data.fps:g} fps but {parent.path} was trained at {parent.fps:g} fps",
                         file=path, field="dataset")


@dataclass
class _Fitted:
    """One trained model: the kept epoch's weights and loss weights, that epoch (1-based) and every epoch's record."""

    model: DualBranchModel
    loss_weights: LearnedLossWeights
    best_epoch: int
    history: list[dict]


def _fit(config: TrainConfig, model: DualBranchModel, loss_weights: LearnedLossWeights, data: FeatureSet,
         train_idx: np.ndarray, val_idx: np.ndarray, appearance: slice | None, seed: int, label: str) -> _Fitted:
    """Train ``model`` for ``config.epochs`` (shuffling, modality dropout and mirroring drawn from ``seed``) and keep
    the epoch that ``config.select_by`` rates best on the validation clips ``val_idx``."""
    main = [p for n, p in model.named_parameters() if n != "tau"]
    optim = torch.optim.Adam([
        {"params": main, "lr": config.lr, "weight_decay": config.weight_decay},
        {"params": [model.tau], "lr": config.threshold_lr, "weight_decay": 0.0},
        {"params": loss_weights.parameters(), "lr": config.lr, "weight_decay": 0.0},
    ])
    sched = torch.optim.lr_scheduler.ReduceLROnPlateau(optim, mode="max", factor=config.plateau_factor,
                                                       patience=config.plateau_patience)
    rng = np.random.default_rng(seed)
    best: tuple[float, float] | None = None
    best_state = None
    history = []
    n_batches = math.ceil(train_idx.size / config.batch_size)
    with _progress(config.progress) as bar:
        task = bar.add_task(label, total=config.epochs * n_batches, info="")
        for epoch in range(config.epochs):
            model.train()
            order = train_idx[rng.permutation(train_idx.size)]
            total, parts_sum = 0.0, torch.zeros(3)
            for b in range(n_batches):
                sel = order[b * config.batch_size:(b + 1) * config.batch_size]
                feats, lengths, labels, toas = data.batch(sel)
                feats, objects = drop_modalities(feats, data.objects_for(sel), config.modality_dropout, rng, appearance)
                if config.mirror:
                    objects = mirror_batch(objects, rng)  # type: ignore[arg-type]  # _check_sensor_layout: slots exist
                loss, parts = compute_losses(model, loss_weights, feats, lengths, labels, toas, data.fps, config.mil_k,
                                             config.text_loss, objects, config.aux_weight)
                optim.zero_grad()
                loss.backward()
                optim.step()
                total += float(loss.detach()) / n_batches
                parts_sum += parts.detach() / n_batches
                bar.advance(task)
            model.eval()
            with torch.no_grad():
                feats, lengths, labels, toas = data.batch(val_idx)
                val_loss = float(compute_losses(model, loss_weights, feats, lengths, labels, toas, data.fps,
                                                config.mil_k, config.text_loss, data.objects_for(val_idx))[1].sum())
            val = score(model, data, val_idx)["ustring"]
            ap = val["ap"] if not math.isnan(val["ap"]) else -1.0
            far_tta = val["far"]["tta_s"] if not math.isnan(val["far"]["tta_s"]) else -1.0
            history.append({"epoch": epoch + 1, "train_loss": total, "train_losses": dict(zip(LOSS_NAMES, parts_sum.tolist())),
                            "val_loss": val_loss, "val_ap": val["ap"], "val_mtta": val["mtta"],
                            "val_tta_at_far": val["far"]["tta_s"],
                            "tau": float(model.tau.detach()), "lr": optim.param_groups[0]["lr"],
                            "loss_weights": loss_weights.weights().tolist()})
            bar.update(task, info=f"epoch {epoch + 1} loss {total:.3f} val AP {val['ap']:.3f}")
            sched.step(ap)
            key = (ap, -val_loss) if config.select_by == "ap" else (round(far_tta, 2), ap)
            if best is None or key > best:
                best = key
                best_state = ({k: v.clone() for k, v in model.state_dict().items()},
                              {k: v.clone() for k, v in loss_weights.state_dict().items()}, epoch + 1)
    assert best_state is not None  # at least one epoch ran
    model.load_state_dict(best_state[0])
    loss_weights.load_state_dict(best_state[1])
    return _Fitted(model, loss_weights, best_state[2], history)


def train(config: TrainConfig) -> Path:
    """Train on ``config.dataset``, keep the epoch with the best validation AP, write and return the checkpoint.

    With ``config.resume_from`` training continues from that checkpoint (see the module docstring); the parent and the
    bank are checked before any data is read.
    """
    torch.manual_seed(config.seed)
    resumed = None
    if config.resume_from is not None and config.members > 1:
        raise InputError("resuming trains one model: members must be 1", field="members")
    if config.resume_from is not None:
        resumed = resume_model(config.resume_from, config.text_bank)
        pc = resumed.model.config
        config = replace(config, hidden_dim=pc.hidden_dim, num_heads=pc.num_heads, window=pc.window,
                         dropout=pc.dropout, kinematics=pc.kinematics)
    kind, path = parse_dataset_spec(config.dataset)
    dataset = get_dataset(kind, path, config.split, **config.dataset_kwargs)
    _check_sensor_layout(config, dataset, _reads_frame_features(config, dataset, resumed), str(path))
    data = load_features(dataset, config.limit, config.progress)
    train_idx, val_idx = stratified_split(data.labels.numpy(), config.val_fraction, config.seed)
    if train_idx.size == 0 or val_idx.size == 0:
        raise InputError(f"{len(data)} clips are too few for a validation split", file=str(path), field="dataset")

    if resumed is not None:
        _check_resume_data(resumed.parent, dataset, data, str(path))
        model, loss_weights, bank = resumed.model, resumed.loss_weights, resumed.bank
        mcfg = model.config
        torch.manual_seed(config.seed)  # dropout and shuffling independent of how the parent was rebuilt
        model.eval()
        with torch.no_grad():  # the parent's state on this run's validation batch, before any step
            start = compute_losses(model, loss_weights, *data.batch(val_idx), data.fps, config.mil_k,
                                   config.text_loss, data.objects_for(val_idx))[1]
        resumed.lineage.update(start_val_loss=float(start.sum()),
                               start_val_losses=dict(zip(LOSS_NAMES, start.tolist())))
    else:
        bank = _text_bank(config)
        if not config.frame_features and data.objects is None:
            raise InputError("frame_features=False needs object slots (dataset option objects=...)", field="dataset")
        mcfg = DualBranchConfig(input_dim=int(data.features.shape[2]) if config.frame_features else 0,
                                hidden_dim=config.hidden_dim,
                                num_heads=config.num_heads, window=config.window, text_dim=bank.dim,
                                num_classes=len(bank.class_names), dropout=config.dropout,
                                object_dim=0 if data.objects is None else int(data.objects.shape[3]),
                                aux_dim=len(AUX_HORIZONS_S) if config.aux_weight > 0 else 0,
                                kinematics=config.kinematics)
        model = DualBranchModel(mcfg, torch.from_numpy(bank.embeddings))
        loss_weights = LearnedLossWeights(LOSS_NAMES)
    appearance = _appearance_columns(dataset, mcfg)
    fitted = [_fit(config, model, loss_weights, data, train_idx, val_idx, appearance, config.seed,
                   "training" if config.members == 1 else f"training member 1/{config.members}")]
    for m in range(1, config.members):  # the same clips and validation split, another draw of everything else
        torch.manual_seed(config.seed + m)
        fitted.append(_fit(config, DualBranchModel(mcfg, torch.from_numpy(bank.embeddings)),
                           LearnedLossWeights(LOSS_NAMES), data, train_idx, val_idx, appearance, config.seed + m,
                           f"training member {m + 1}/{config.members}"))
    model, loss_weights, history = fitted[0].model, fitted[0].loss_weights, fitted[0].history
    final: AnyDualBranch = model if config.members == 1 else DualBranchEnsemble([f.model for f in fitted])
    val_metrics = score(final, data, val_idx, MODES)
    meta: dict[str, Any] = {
        "encoder": {"name": dataset.encoder if mcfg.input_dim else None, "dim": mcfg.input_dim},
        "objects": None if data.objects is None else {"kind": dataset.objects, "ego": dataset.ego,
                                                      "dim": mcfg.object_dim, "slots": int(data.objects.shape[2])},
        "fps": data.fps,
        "text_bank": {"hash": bank.content_hash, "encoder": bank.encoder, "classes": list(bank.class_names)},
        "data": {**dataset.summary(), "used": len(data), "train_videos": int(train_idx.size),
                 "val_videos": int(val_idx.size), "max_frames": int(data.features.shape[1])},
        "metrics": {"val": val_metrics, "best_epoch": fitted[0].best_epoch},
        "history": history,
        "train": config.to_dict(),
    }
    if config.members > 1:
        meta["metrics"]["members"] = [_member_record(f, config.seed + m) for m, f in enumerate(fitted)]
        meta["member_histories"] = [f.history for f in fitted[1:]]
    if resumed is not None:
        meta["resume"] = resumed.lineage
    encoder_state = _encoder_state(dataset.encoder if mcfg.input_dim else None, config.encoder_weights,
                                   config.crop_weights, config.state_weights)
    if resumed is not None and resumed.parent.encoder_state and config.encoder_weights is None:
        encoder_state = resumed.parent.encoder_state  # the frame encoder the parent's features came from
    return save_checkpoint(config.out, final, meta, loss_weights.state_dict(), encoder_state)


def _member_record(fitted: _Fitted, seed: int) -> dict:
    """What an ensemble's metadata says of one member: its seed, kept epoch and that epoch's validation metrics
    alone (scored when the epoch ended, on the weights it kept)."""
    kept = fitted.history[fitted.best_epoch - 1]
    return {"seed": seed, "best_epoch": fitted.best_epoch, "val_ap": kept["val_ap"],
            "val_tta_at_far": kept["val_tta_at_far"]}


def _appearance_columns(dataset: ClipDataset, config: DualBranchConfig) -> slice | None:
    """Where the crop encoder's features sit in a ``pixel`` slot (``[geometry | appearance | ego]``), else None."""
    if dataset.objects != "pixel" or not config.object_dim:
        return None
    return slice(GEOMETRY_DIM, config.object_dim - (EGO_DIM if dataset.ego else 0))


def check_object_features(meta: dict, folder: Path, objects: str) -> None:
    """Refuse object slots extracted by another crop encoder, or estimates from another state estimator, than the
    ones a recipe-built checkpoint records (``recipe.pretrain.{crops,state}.weights_sha256``): scored on them, the
    checkpoint's metrics would be another pipeline's. A side that records nothing is not checked."""
    from model.datasets.sim import ENCODER_FILE, STATE_FILE

    pre = (meta.get("recipe") or {}).get("pretrain") or {}
    stamps = [("crops", ENCODER_FILE, "objects_sha256", "crop encoder")]
    if objects == "estimated":
        stamps.append(("state", STATE_FILE, "weights_sha256", "state estimator"))
    for stage, name, key, what in stamps:
        want = (pre.get(stage) or {}).get("weights_sha256")
        stamp = folder / name
        if not want or not stamp.is_file():
            continue
        got = str(json.loads(stamp.read_text()).get(key) or "").split("+")[0]
        if got and got != want:
            raise InputError(f"extracted by another {what} (sha256 {got[:12]}) than this checkpoint's ({want[:12]}): "
                             "rebuild the features with its recipe (testbed build-model)", file=str(stamp),
                             field="dataset")


def evaluate_checkpoint(checkpoint: str | Path, dataset: str, split: str = "test", modes: tuple[str, ...] = MODES,
                        dataset_kwargs: dict | None = None, progress: bool = False, vgg16_weights: str = "",
                        far: float = FAR_RATE) -> dict:
    """Metrics of a checkpoint on a dataset split: ``{"modes": {mode: metrics}, "data", "checkpoint", "threshold"}``.

    Clips that hold frames are encoded with the checkpoint's frame encoder (as the closed loop does).
    """
    ckpt = load_checkpoint(checkpoint)
    kind, path = parse_dataset_spec(dataset)
    ds = get_dataset(kind, path, split, **(dataset_kwargs or {}))
    key = ds.records[0].key if ds.records else None
    if kind == "sim" and ds.objects in ("pixel", "estimated") and key is not None:
        check_object_features(ckpt.meta, key.parent, ds.objects)
    if ds.encoder is not None and ckpt.encoder is not None and ds.encoder != ckpt.encoder:
        raise InputError(f"features come from {ds.encoder} but the checkpoint was trained on {ckpt.encoder}",
                         file=str(path), field="dataset")
    encoder = None
    if ds[0].features is None:
        encoder = LearnedAnticipator.from_checkpoint(checkpoint, vgg16_weights=vgg16_weights).encoder
    data = load_features(ds, progress=progress, encoder=encoder)
    dim = int(data.features.shape[2])
    if ckpt.model.config.input_dim and dim != ckpt.model.config.input_dim:
        raise InputError(f"features are {dim}-d but the checkpoint expects {ckpt.model.config.input_dim}-d",
                         file=str(path), field="dataset")
    if data.fps != ckpt.fps:
        raise InputError(f"clips are at {data.fps:g} fps but the checkpoint was trained at {ckpt.fps:g} fps",
                         file=str(path), field="dataset")
    return {"modes": score(ckpt.model, data, None, modes, far), "data": ds.summary(), "checkpoint": str(checkpoint),
            "threshold": ckpt.meta["threshold"]}
