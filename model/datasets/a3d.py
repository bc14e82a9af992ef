"""A3D (Yao et al. 2019) in UString's processed layout.

``<root>/vgg16_features/{train,test}.txt`` of ``<subdir>/<file_id>.npz <label>`` lines (the label comes from the list);
npz key ``features`` (100,20,4096); per-frame labels ``frame_labels/<clip_id>.txt`` (space separated, 2nd column 0/1),
toa = first 1, at least 1, no upper clip. ``clip_id`` is ``file_id`` without a trailing ``_k`` (1-character last
token), as in UString. 100 frames at a nominal 20 fps.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from envs.errors import InputError
from model.datasets.base import ClipDataset, ClipRecord, npz_array
from model.datasets.ccd import read_split_list, split_list_file

FPS = 20.0


def clip_id(file_id: str) -> str:
    """``uXXC8uQHCoc_000011_0`` → ``uXXC8uQHCoc_000011``; ids without a 1-character last token are kept."""
    return file_id[:-2] if len(file_id.split("_")[-1]) <= 1 else file_id


def read_toa(path: Path) -> int:
    """First frame whose 2nd column is 1, at least 1."""
    if not path.is_file():
        raise InputError("frame labels of a positive clip not found", file=str(path))
    flags = []
    for n, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip():
            continue
        cols = line.split(" ")
        if len(cols) < 2 or not cols[1].strip().isdigit():
            raise InputError("expected space-separated columns with 0/1 in the 2nd", file=str(path), field=f"line {n}")
        flags.append(int(cols[1]))
    ones = np.flatnonzero(np.array(flags) == 1)
    if ones.size == 0:
        raise InputError("positive clip has no frame labelled 1", file=str(path))
    return max(1, int(ones[0]))


def load_a3d(path: str | Path, split: str = "train", **_: object) -> ClipDataset:
    """A3D split ``train``/``test``."""
    root = Path(path)
    list_file = split_list_file(root, "A3D", split)
    feat = list_file.parent
    records = []
    for n, (rel, label) in enumerate(read_split_list(list_file), start=1):
        parts = rel.split("/")
        if len(parts) != 2 or not parts[1].endswith(".npz") or label not in (0, 1):
            raise InputError(f"expected '<subdir>/<id>.npz <0|1>' (got {rel!r} {label})", file=str(list_file),
                             field=f"line {n}")
        f = feat / rel
        if not f.is_file():
            raise InputError("listed clip not found", file=str(f))
        file_id = parts[1][: -len(".npz")]
        toa = read_toa(root / "frame_labels" / f"{clip_id(file_id)}.txt") if label == 1 else 0
        records.append(ClipRecord(id=file_id, label=label, toa=toa, source=f, metadata={"subdir": parts[0]}))

    def load(rec: ClipRecord) -> np.ndarray:
        arr = npz_array(rec.source, "features", ndim=3)
        return arr[:, 0, :]

    return ClipDataset("a3d", root, split, records, load, FPS, "vgg16")
