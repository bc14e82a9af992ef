"""CCD, the Car Crash Dataset (Bao et al. 2020), in its release layout.

``<root>/vgg16_features/{positive,negative}/NNNNNN.npz`` with ``data`` (50,20,4096), ``labels`` one-hot, ``det``,
``ID``; split lists ``vgg16_features/{train,test}.txt`` of ``positive/000123.npz 1`` lines (the label is read from the npz,
as UString does); accident timing in ``videos/Crash-1500.txt``: ``vid,[b0, b1, …],start,youtube,timing,weather,ego``,
toa = the first 1 of the binary labels, clipped to [1, T-1]. Positive and negative numbers collide, so item ids keep the
folder: ``positive/000123``. 50 frames at 10 fps.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from envs.errors import InputError
from model.datasets.base import ClipDataset, ClipRecord, npz_array, onehot_label

FPS = 10.0
N_FRAMES = 50
SPLITS = {"train": "train.txt", "training": "train.txt", "test": "test.txt", "testing": "test.txt"}


def split_list_file(root: Path, dataset: str, split: str) -> Path:
    """``<root>/vgg16_features/{train,test}.txt`` of a CCD-style release (CCD and UString's A3D share the layout)."""
    feat = root / "vgg16_features"
    if not feat.is_dir():
        raise InputError(f"expected the vgg16_features/ folder of a {dataset} release", file=str(root), field="dataset")
    if split not in SPLITS:
        raise InputError(f"unknown split {split!r} (use train or test)", field="split")
    return feat / SPLITS[split]


def read_split_list(path: Path) -> list[tuple[str, int]]:
    """``<relative path> <label>`` lines → (path, label)."""
    if not path.is_file():
        raise InputError("split list not found", file=str(path))
    entries = []
    for n, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        parts = line.strip().split(" ")
        if len(parts) != 2 or not parts[1].lstrip("-").isdigit():
            raise InputError(f"expected '<path>.npz <label>' (got {line.strip()!r})", file=str(path), field=f"line {n}")
        entries.append((parts[0], int(parts[1])))
    return entries


def read_crash_annotations(path: Path, n_frames: int = N_FRAMES) -> dict[str, dict]:
    """Crash-1500.txt → {vid: {toa, start_frame, youtube_id, timing, weather, ego_involved}}."""
    if not path.is_file():
        raise InputError("accident annotations not found", file=str(path))
    out = {}
    for n, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            vid, rest = line.split(",[", 1)
            bins_txt, tail = rest.split("],", 1)
            bins = [int(b) for b in bins_txt.split(",")]
            start, youtube, timing, weather, ego = tail.strip().split(",")
        except ValueError:
            raise InputError("expected 'vid,[0, 1, …],start,youtube,timing,weather,ego'", file=str(path),
                             field=f"line {n}") from None
        ones = np.flatnonzero(np.array(bins) == 1)
        if ones.size == 0:
            raise InputError("accident clip has no frame labelled 1", file=str(path), field=f"line {n}")
        out[vid.strip()] = {"toa": int(np.clip(ones[0], 1, n_frames - 1)), "start_frame": int(start),
                            "youtube_id": youtube, "timing": timing, "weather": weather, "ego_involved": ego == "Yes"}
    return out


def load_ccd(path: str | Path, split: str = "train", **_: object) -> ClipDataset:
    """CCD split ``train``/``test``."""
    root = Path(path)
    list_file = split_list_file(root, "CCD", split)
    feat = list_file.parent
    entries = read_split_list(list_file)
    notes = read_crash_annotations(root / "videos" / "Crash-1500.txt")
    records = []
    for rel, _list_label in entries:
        f = feat / rel
        if not f.is_file():
            raise InputError("listed clip not found", file=str(f))
        label = onehot_label(npz_array(f, "labels", ndim=1), f)
        vid = str(npz_array(f, "ID", ndim=0))
        meta: dict = {}
        toa = N_FRAMES + 1
        if label == 1:
            if vid not in notes:
                raise InputError(f"positive clip {vid!r} has no line in videos/Crash-1500.txt", file=str(f))
            meta = {k: v for k, v in notes[vid].items() if k != "toa"}
            toa = notes[vid]["toa"]
        records.append(ClipRecord(id=f"{f.parent.name}/{f.stem}", label=label, toa=toa, source=f, metadata=meta))

    def load(rec: ClipRecord) -> np.ndarray:
        arr = npz_array(rec.source, "data", ndim=3)
        return arr[:, 0, :]

    return ClipDataset("ccd", root, split, records, load, FPS, "vgg16")
