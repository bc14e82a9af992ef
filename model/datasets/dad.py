"""DAD (Chan et al. 2016): UString's per-video layout and the original ``batch_NNN.npz`` release.

* UString/DSTA: ``<root>/vgg16_features/{training,testing}/bNNN_XXXXXX.npz`` (every file of the folder, sorted),
  keys ``data`` (T,20,4096), ``labels`` one-hot (2,), ``det`` (T,19,6), ``ID`` str.
* Original: ``<root>/features/{training,testing}/batch_NNN.npz`` with ``data`` (10,T,20,4096), ``labels`` (10,2),
  ``det``, ``ID`` (10,) bytes. IDs repeat within the release, so items are named ``batch_NNN/k_ID``.

The per-frame input is the full-frame feature ``data[:, 0, :]`` (slots 1..19 are object boxes). Clips are 100 frames at
20 fps; every positive's accident is at frame 90 (toa = 90), negatives get T+1.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from envs.errors import InputError
from model.datasets.base import ClipDataset, ClipRecord, npz_array, onehot_label, phase_dir

FPS = 20.0
TOA = 90
PHASES = {"train": "training", "training": "training", "test": "testing", "testing": "testing"}


def _find(root: Path, names: tuple[str, ...]) -> Path | None:
    for cand in (root, *(root / n for n in names)):
        if (cand / "training").is_dir() or (cand / "testing").is_dir():
            return cand
    return None


def load_dad(path: str | Path, split: str = "train", **_: object) -> ClipDataset:
    """DAD split ``train``/``test`` from either layout (the per-video one when both are present)."""
    root = Path(path)
    per_video = _find(root, ("vgg16_features", "dad/vgg16_features"))
    batches = _find(root, ("features", "dataset/features"))
    if per_video is not None and any(phase_dir(per_video, split, PHASES).glob("*.npz")):
        folder = phase_dir(per_video, split, PHASES)
        if not any(folder.glob("b*_*.npz")) and any(folder.glob("batch_*.npz")):
            return _batches(root, folder, split)
        return _per_video(root, folder, split)
    if batches is not None:
        return _batches(root, phase_dir(batches, split, PHASES), split)
    raise InputError("not a DAD folder: expected vgg16_features/{training,testing}/ or features/{training,testing}/",
                     file=str(root), field="dataset")


def _full_frame(arr: np.ndarray, path: Path) -> np.ndarray:
    if arr.ndim != 3 or arr.shape[1] < 1:
        raise InputError(f"'data' must be T×objects×D (got shape {arr.shape})", file=str(path))
    return arr[:, 0, :]


def _per_video(root: Path, folder: Path, split: str) -> ClipDataset:
    records = []
    for f in sorted(folder.glob("*.npz")):
        label = onehot_label(npz_array(f, "labels", ndim=1), f)
        records.append(ClipRecord(id=f.stem, label=label, toa=TOA, source=f))

    def load(rec: ClipRecord) -> np.ndarray:
        return _full_frame(npz_array(rec.source, "data", ndim=3), rec.source)

    return ClipDataset("dad", root, split, records, load, FPS, "vgg16")


def _batches(root: Path, folder: Path, split: str) -> ClipDataset:
    records = []
    for f in sorted(folder.glob("batch_*.npz")):
        labels = npz_array(f, "labels", ndim=2)
        ids = npz_array(f, "ID", ndim=1) if _has(f, "ID") else np.arange(labels.shape[0])
        if labels.shape[1] != 2 or ids.shape[0] != labels.shape[0]:
            raise InputError(f"'labels' must be (N,2) with N IDs (got {labels.shape}, {ids.shape[0]} IDs)", file=str(f))
        for k in range(labels.shape[0]):
            raw = ids[k]
            vid = raw.decode("utf-8") if isinstance(raw, bytes) else str(raw)
            records.append(ClipRecord(id=f"{f.stem}/{k}_{vid}", label=int(labels[k, 1] > 0), toa=TOA, source=f, key=k))
    cache: dict[Path, np.ndarray] = {}

    def load(rec: ClipRecord) -> np.ndarray:
        if rec.source not in cache:  # one batch file holds 10 clips: keep the last one decoded
            cache.clear()
            data = npz_array(rec.source, "data", ndim=4)
            cache[rec.source] = data[:, :, 0, :]
        return cache[rec.source][rec.key]

    return ClipDataset("dad", root, split, records, load, FPS, "vgg16")


def _has(path: Path, key: str) -> bool:
    try:
        with np.load(path, allow_pickle=False) as data:
            return key in data.files
    except Exception as err:
        raise InputError(f"cannot read npz: {err}", file=str(path)) from None
