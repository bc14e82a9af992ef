"""DAD (Chan et al. 2016): UString's per-video layout and the original ``batch_NNN.npz`` release.

* UString/DSTA: ``<root>/vgg16_features/{training,testing}/bNNN_XXXXXX.npz`` (every file of the folder, sorted),
  keys ``data`` (T,20,4096), ``labels`` one-hot (2,), ``det`` (T,19,6), ``ID`` str.
* Original: ``<root>/features/{training,testing}/batch_NNN.npz`` with ``data`` (10,T,20,4096), ``labels`` (10,2),
  ``det``, ``ID`` (10,) bytes. IDs repeat within the release, so items are named ``batch_NNN/k_ID``.

The per-frame input is the full-frame feature ``data[:, 0, :]``. With ``objects="dad"`` items also carry the 19
object slots as the object-level model reads them (:mod:`model.objects`): per slot the box geometry of ``det``
(x1 y1 x2 y2 prob cls, in pixels of DAD's 1280×720 videos) followed by the slot's own feature ``data[:, 1:, :]``;
DAD's boxes carry no tracker ids, so the box-motion columns are 0, and its class ids are not ours, so the class
columns are 0. Clips are 100 frames at 20 fps; every positive's accident is at frame 90 (toa = 90), negatives get
T+1.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from envs.errors import InputError
from model.datasets.base import ClipDataset, ClipRecord, npz_array, onehot_label, phase_dir
from model.objects import GEOMETRY_DIM, object_features

FPS = 20.0
TOA = 90
FRAME_SIZE = (1280, 720)
"""Width and height of DAD's videos [px]: the frame ``det`` boxes refer to."""
PHASES = {"train": "training", "training": "training", "test": "testing", "testing": "testing"}


def _find(root: Path, names: tuple[str, ...]) -> Path | None:
    for cand in (root, *(root / n for n in names)):
        if (cand / "training").is_dir() or (cand / "testing").is_dir():
            return cand
    return None


def object_slots(data: np.ndarray, det: np.ndarray, path: Path) -> np.ndarray:
    """T×19×(GEOMETRY_DIM + D) object slots from ``data`` T×20×D and ``det`` T×19×6 (see the module docstring)."""
    if det.ndim != 3 or det.shape[2] != 6 or det.shape[:2] != (data.shape[0], data.shape[1] - 1):
        raise InputError(f"'det' must be T×{data.shape[1] - 1}×6 for 'data' of shape {data.shape} "
                         f"(got {det.shape})", file=str(path))
    w, h = FRAME_SIZE
    out = []
    for frame_det, frame_data in zip(det.astype(np.float64), data[:, 1:, :]):
        geo = np.zeros((len(frame_det), GEOMETRY_DIM), dtype=np.float32)
        x1, y1, x2, y2, prob = frame_det[:, 0], frame_det[:, 1], frame_det[:, 2], frame_det[:, 3], frame_det[:, 4]
        present = (x2 > x1) & (y2 > y1)
        bh = np.maximum(y2 - y1, 1.0)
        geo[:, :6] = np.stack((present, (x1 + x2) / w - 1.0, y2 / h, (x2 - x1) / w, (y2 - y1) / h,
                               np.log(bh) / 5.0), axis=1)
        geo[:, 11] = prob  # column "score"; motion (6..9), age (10) and class columns stay 0
        geo[~present] = 0.0
        out.append(object_features(geo, frame_data.astype(np.float32)))
    return np.stack(out)


def load_dad(path: str | Path, split: str = "train", objects: str | None = None, **_: object) -> ClipDataset:
    """DAD split ``train``/``test`` from either layout (the per-video one when both are present).

    :param objects: ``"dad"`` to read the 19 object slots and their boxes as well (see the module docstring)
    """
    if objects not in (None, "dad"):
        raise InputError(f"DAD's object slots are 'dad' (got {objects!r})", field="objects")
    root = Path(path)
    per_video = _find(root, ("vgg16_features", "dad/vgg16_features"))
    batches = _find(root, ("features", "dataset/features"))
    if per_video is not None and any(phase_dir(per_video, split, PHASES).glob("*.npz")):
        folder = phase_dir(per_video, split, PHASES)
        if not any(folder.glob("b*_*.npz")) and any(folder.glob("batch_*.npz")):
            return _batches(root, folder, split, objects)
        return _per_video(root, folder, split, objects)
    if batches is not None:
        return _batches(root, phase_dir(batches, split, PHASES), split, objects)
    raise InputError("not a DAD folder: expected vgg16_features/{training,testing}/ or features/{training,testing}/",
                     file=str(root), field="dataset")


def _full_frame(arr: np.ndarray, path: Path) -> np.ndarray:
    if arr.ndim != 3 or arr.shape[1] < 1:
        raise InputError(f"'data' must be T×objects×D (got shape {arr.shape})", file=str(path))
    return arr[:, 0, :]


def _per_video(root: Path, folder: Path, split: str, objects: str | None = None) -> ClipDataset:
    records = []
    for f in sorted(folder.glob("*.npz")):
        label = onehot_label(npz_array(f, "labels", ndim=1), f)
        records.append(ClipRecord(id=f.stem, label=label, toa=TOA, source=f))

    def load(rec: ClipRecord) -> np.ndarray:
        return _full_frame(npz_array(rec.source, "data", ndim=3), rec.source)

    def load_objects(rec: ClipRecord) -> np.ndarray:
        return object_slots(npz_array(rec.source, "data", ndim=3), npz_array(rec.source, "det", ndim=3), rec.source)

    return ClipDataset("dad", root, split, records, load, FPS, "vgg16", load_objects if objects else None, objects)


def _batches(root: Path, folder: Path, split: str, objects: str | None = None) -> ClipDataset:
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

    def load_objects(rec: ClipRecord) -> np.ndarray:
        data, det = npz_array(rec.source, "data", ndim=4), npz_array(rec.source, "det", ndim=4)
        return object_slots(data[rec.key], det[rec.key], rec.source)

    return ClipDataset("dad", root, split, records, load, FPS, "vgg16", load_objects if objects else None, objects)


def _has(path: Path, key: str) -> bool:
    try:
        with np.load(path, allow_pickle=False) as data:
            return key in data.files
    except Exception as err:
        raise InputError(f"cannot read npz: {err}", file=str(path)) from None
