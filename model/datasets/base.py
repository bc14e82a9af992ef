"""The one item type of every dataset kind, and the lazily loading dataset around it."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

import numpy as np

from envs.errors import InputError


@dataclass(frozen=True)
class ClipItem:
    """One video clip.

    :param id: video id, unique within its dataset split (e.g. ``"positive/000123"`` for CCD)
    :param label: 1 = accident, 0 = normal
    :param toa: time of accident, 0-based frame index; ``num_frames + 1`` for negatives
    :param fps: frame rate [Hz]
    :param features: T×D float32 per-frame features, or None for frame clips
    :param frames: T×H×W×3 uint8 RGB frames, or None for feature clips
    :param metadata: anything else the source knows (weather, source file, ...)
    :param objects: T×K×F float32 object slots (channel 0 = present; see :mod:`model.objects`), or None
    """

    id: str
    label: int
    toa: int
    fps: float
    features: np.ndarray | None = None
    frames: np.ndarray | None = None
    metadata: dict = field(default_factory=dict)
    objects: np.ndarray | None = None

    @property
    def num_frames(self) -> int:
        data = self.features if self.features is not None else self.frames
        assert data is not None  # an item holds its features or its frames
        return int(data.shape[0])


@dataclass(frozen=True)
class ClipRecord:
    """What is known about a clip before its features are read: enough to split and summarise a dataset."""

    id: str
    label: int
    toa: int
    source: Path
    key: Any = None
    metadata: dict = field(default_factory=dict)


class ClipDataset(Sequence[ClipItem]):
    """A split of a dataset: records listed up front, features read from disk on access.

    :param kind: dataset kind (``dad``, ``ccd``, ...)
    :param root: dataset root folder
    :param split: split name as given
    :param records: the clips, in a fixed order
    :param load: reads one record's per-frame array (features T×D or frames T×H×W×3); raises InputError naming its file
    :param fps: frame rate [Hz]
    :param encoder: frame encoder that produced the features (``vgg16``, ``simcnn``) or None when unknown
    :param load_objects: reads one record's T×K×F object slots (None: the dataset has no object slots)
    :param objects: what the object slots hold (e.g. ``"pixel"``, ``"sensor"``, ``"dad"``), None without them
    :param ego: the slots end with the ego's own speed and acceleration (:func:`model.objects.with_ego`)
    """

    def __init__(self, kind: str, root: Path, split: str, records: list[ClipRecord],
                 load: Callable[[ClipRecord], np.ndarray], fps: float, encoder: str | None,
                 load_objects: Callable[[ClipRecord], np.ndarray] | None = None, objects: str | None = None,
                 ego: bool = False) -> None:
        if not records:
            raise InputError(f"no clips found for split {split!r}", file=str(root), field="dataset")
        self.kind = kind
        self.root = Path(root)
        self.split = split
        self.records = records
        self._load = load
        self.fps = float(fps)
        self.encoder = encoder
        self._load_objects = load_objects
        self.objects = objects if load_objects is not None else None
        self.ego = bool(ego) and self.objects is not None
        self._dim: int | None = None

    def __len__(self) -> int:
        return len(self.records)

    def __getitem__(self, index: int) -> ClipItem:  # type: ignore[override]
        rec = self.records[index]
        data = self._load(rec)
        is_frames = data.ndim == 4
        if not is_frames:
            if data.ndim != 2:
                raise InputError(f"per-frame features must be T×D (got shape {data.shape})", file=str(rec.source))
            if self._dim is None:
                self._dim = int(data.shape[1])
            elif data.shape[1] != self._dim:
                raise InputError(f"feature dimension {data.shape[1]} differs from the dataset's {self._dim}",
                                 file=str(rec.source))
        toa = rec.toa if rec.label == 1 else data.shape[0] + 1
        objects = None
        if self._load_objects is not None:
            objects = np.ascontiguousarray(self._load_objects(rec), dtype=np.float32)
            if objects.ndim != 3 or objects.shape[0] != data.shape[0]:
                raise InputError(f"object slots must be T×K×F with T = {data.shape[0]} (got shape {objects.shape})",
                                 file=str(rec.source))
        return ClipItem(id=rec.id, label=rec.label, toa=int(toa), fps=self.fps,
                        features=None if is_frames else np.ascontiguousarray(data, dtype=np.float32),
                        frames=data if is_frames else None,
                        metadata={**rec.metadata, "source": str(rec.source)}, objects=objects)

    def __iter__(self) -> Iterator[ClipItem]:
        for i in range(len(self)):
            yield self[i]

    @property
    def labels(self) -> np.ndarray:
        return np.array([r.label for r in self.records], dtype=np.int64)

    @property
    def feature_dim(self) -> int:
        """Per-frame feature size (reads the first clip if nothing was read yet)."""
        if self._dim is None:
            self[0]
        assert self._dim is not None  # reading a clip sets it
        return int(self._dim)

    def summary(self) -> dict:
        """Counts for checkpoints and reports."""
        labels = self.labels
        return {"kind": self.kind, "root": str(self.root), "split": self.split, "videos": int(labels.size),
                "positives": int(labels.sum()), "fps": self.fps, "encoder": self.encoder, "objects": self.objects}


def npz_array(path: Path, key: str, *, ndim: int | tuple[int, ...]) -> np.ndarray:
    """Read one array from an npz, turning every failure into one InputError line naming file and key."""
    try:
        with np.load(path, allow_pickle=False) as data:
            if key not in data.files:
                raise InputError(f"missing key {key!r} (has {', '.join(data.files) or 'none'})", file=str(path))
            arr = data[key]
    except InputError:
        raise
    except Exception as err:  # zipfile.BadZipFile, ValueError, OSError, EOFError...
        raise InputError(f"cannot read npz: {err}", file=str(path)) from None
    dims = (ndim,) if isinstance(ndim, int) else ndim
    if arr.ndim not in dims:
        raise InputError(f"{key!r} must have {' or '.join(map(str, dims))} dimensions (got shape {arr.shape})",
                         file=str(path))
    return arr


def onehot_label(arr: np.ndarray, path: Path, key: str = "labels") -> int:
    """1 for a positive one-hot ``[0, 1]``, 0 for ``[1, 0]`` (the UString convention ``labels[1] > 0``)."""
    if arr.shape != (2,):
        raise InputError(f"{key!r} must be a one-hot of length 2 (got shape {arr.shape})", file=str(path))
    return int(arr[1] > 0)


def phase_dir(root: Path, split: str, names: dict[str, str]) -> Path:
    """Map a split alias (train/training, test/testing, ...) to its folder name."""
    if split not in names:
        raise InputError(f"unknown split {split!r} (use one of {', '.join(sorted(names))})", field="split")
    return root / names[split]
