"""The Dual-Branch paper's own per-video feature files.

``<root>/{training,testing}/**/*.npz`` with ``ffeat`` (T,D) per-frame features, ``label`` scalar 0/1, optional ``id``
(the released extractor writes none: the file path is used) and optional ``toa`` (the released loader ignores it and
hard-codes the DAD values; we read it when present and fall back to 90). The released ``ffeat`` went through an
untrained random 4096→512 projection, different per folder, so its encoder is unknown (``encoder=None``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from envs.errors import InputError
from model.datasets.base import ClipDataset, ClipRecord, npz_array, phase_dir

FPS = 20.0
DEFAULT_TOA = 90
PHASES = {"train": "training", "training": "training", "test": "testing", "testing": "testing"}


def _scalar(path: Path, key: str) -> np.ndarray | None:
    try:
        with np.load(path, allow_pickle=False) as data:
            return data[key] if key in data.files else None
    except Exception as err:
        raise InputError(f"cannot read npz: {err}", file=str(path)) from None


def load_paper(path: str | Path, split: str = "train", fps: float = FPS, **_: object) -> ClipDataset:
    """Paper-format split ``train``/``test``; ``fps`` [Hz] is not stored in the files (20 for DAD)."""
    root = Path(path)
    folder = phase_dir(root, split, PHASES)
    if not folder.is_dir():
        raise InputError(f"not a paper-format folder: {folder.name}/ missing", file=str(root), field="dataset")
    records = []
    for f in sorted(folder.rglob("*.npz")):
        label = npz_array(f, "label", ndim=(0, 1)).reshape(-1)
        if label.size != 1 or label[0] not in (0, 1):
            raise InputError(f"'label' must be a scalar 0 or 1 (got {label.tolist()})", file=str(f))
        vid = _scalar(f, "id")
        toa = _scalar(f, "toa")
        records.append(ClipRecord(id=str(vid) if vid is not None else str(f.relative_to(folder).with_suffix("")),
                                  label=int(label[0]),
                                  toa=int(np.asarray(toa).reshape(-1)[0]) if toa is not None else DEFAULT_TOA,
                                  source=f))

    def load(rec: ClipRecord) -> np.ndarray:
        return npz_array(rec.source, "ffeat", ndim=2)

    return ClipDataset("paper", root, split, records, load, fps, None)
