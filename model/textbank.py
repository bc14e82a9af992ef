"""The report bank: class embeddings X (C×E) from accident / non-accident reports (Step 2 of the paper).

Each report is encoded (chunked and max-pooled when long, L2-normalised); each class is the element-wise max over its
reports' embeddings, as in the paper's ``X = maxpool(norm(LongCLIP(Y)))``. Row 0 is ``non_accident``, row 1 ``accident``;
further classes (e.g. accident kinds) follow in the order given. Banks are cached by a content hash of the encoder
spec and the ordered reports, so rebuilding the same bank costs nothing.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from envs.errors import InputError
from model.encoders.text import get_text_encoder

REQUIRED = ("non_accident", "accident")

# Default reports when no bank is given: short accident / normal driving descriptions in the style of the paper's
# DMV-report-derived corpus (its examples: "failed to slow down in wet conditions, leading to a rear-end collision").
DEFAULT_REPORTS: dict[str, list[str]] = {
    "non_accident": [
        "The vehicle reduced speed and maintained a safe following distance on the wet road, avoiding any incident.",
        "Traffic flowed normally; the car kept its lane at a steady speed with ample space to the vehicle ahead.",
        "The driver noticed the slower truck early, eased off and followed at a safe gap without braking hard.",
        "A vehicle merged ahead with plenty of room; the ego car adjusted its speed smoothly and continued safely.",
        "The road was clear and dry, vehicles travelled at consistent speeds and no evasive action was required.",
        "A pedestrian waiting at the kerb stayed on the pavement while the car passed at a steady speed.",
        "The car overtook a bicyclist riding in the next lane, leaving ample lateral clearance.",
    ],
    "accident": [
        "The vehicle failed to slow down in wet conditions, leading to a rear-end collision with the car ahead.",
        "The lead vehicle braked suddenly and the following car, too close and too fast, struck its rear bumper.",
        "A car cut into the lane directly in front of the ego vehicle, which could not stop in time and collided.",
        "The ego vehicle approached a stopped vehicle at high speed and hit it before the driver could react.",
        "A vehicle crossed the path of the ego car at an intersection, causing a broadside collision.",
        "A child ran into the road from behind a parked car and was struck by the vehicle, which did not brake.",
        "The driver did not see a bicyclist crossing the road at night and hit the rider at speed.",
    ],
}


def content_hash(classes: dict[str, list[str]], encoder: str) -> str:
    """sha256 over the encoder spec and the ordered class names and reports."""
    payload = json.dumps({"encoder": encoder, "classes": [[k, list(v)] for k, v in classes.items()]},
                         ensure_ascii=False, sort_keys=False)
    return hashlib.sha256(payload.encode("utf-8")).hexdigest()


@dataclass(frozen=True, eq=False)
class TextBank:
    """Class embeddings of a report bank.

    :param embeddings: C×E float32, row 0 = non_accident, row 1 = accident
    :param class_names: the C class names in row order
    :param encoder: text-encoder spec that produced it
    :param content_hash: hash of encoder and reports (cache key; stored in checkpoints)
    """

    embeddings: np.ndarray
    class_names: tuple[str, ...]
    encoder: str
    content_hash: str

    def __post_init__(self) -> None:
        if self.embeddings.ndim != 2 or self.embeddings.shape[0] != len(self.class_names):
            raise InputError(f"embeddings must be C×E with C = {len(self.class_names)} classes "
                             f"(got shape {self.embeddings.shape})", field="text bank")
        if tuple(self.class_names[:2]) != REQUIRED:
            raise InputError(f"rows 0 and 1 must be {REQUIRED} (got {tuple(self.class_names[:2])})", field="text bank")

    @property
    def dim(self) -> int:
        return int(self.embeddings.shape[1])

    def save(self, path: str | Path) -> Path:
        """Write an ``.npz`` (no pickles)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb") as fh:
            np.savez(fh, embeddings=self.embeddings.astype(np.float32), class_names=np.array(self.class_names),
                     encoder=np.array(self.encoder), content_hash=np.array(self.content_hash))
        return path

    @classmethod
    def load(cls, path: str | Path) -> "TextBank":
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                missing = [k for k in ("embeddings", "class_names", "encoder", "content_hash") if k not in data.files]
                if missing:
                    raise InputError(f"not a text bank: missing {', '.join(missing)}", file=str(path))
                bank = cls(embeddings=data["embeddings"].astype(np.float32),
                           class_names=tuple(str(c) for c in data["class_names"]),
                           encoder=str(data["encoder"]), content_hash=str(data["content_hash"]))
        except InputError as err:
            raise InputError(err.reason, file=str(path), field=err.field) from None
        except Exception as err:
            raise InputError(f"cannot read text bank: {err}", file=str(path)) from None
        return bank


def _validate(classes: dict[str, list[str]]) -> dict[str, list[str]]:
    names = list(classes)
    for req in REQUIRED:
        if req not in classes:
            raise InputError(f"missing class {req!r}", field="classes")
    for name, reports in classes.items():
        if not isinstance(reports, (list, tuple)) or not reports or not all(isinstance(r, str) for r in reports):
            raise InputError("must be a non-empty list of report texts", field=f"classes.{name}")
    ordered = list(REQUIRED) + [n for n in names if n not in REQUIRED]
    return {n: list(classes[n]) for n in ordered}


def build_text_bank(classes: dict[str, list[str]], encoder: str = "minilm",
                    cache_dir: str | Path | None = None) -> TextBank:
    """Encode the reports of each class and max-pool them to one row per class.

    :param classes: class name → reports; must hold ``non_accident`` and ``accident`` (placed in rows 0 and 1; the
        others follow in the order given)
    :param encoder: text-encoder spec (:func:`model.encoders.text.get_text_encoder`)
    :param cache_dir: folder of ``<hash>.npz`` banks; a hit skips loading the encoder
    """
    classes = _validate(classes)
    key = content_hash(classes, encoder)
    cached = Path(cache_dir) / f"{key}.npz" if cache_dir is not None else None
    if cached is not None and cached.is_file():
        return TextBank.load(cached)
    enc = get_text_encoder(encoder)
    rows = [enc.encode(reports).max(axis=0) for reports in classes.values()]
    bank = TextBank(np.stack(rows).astype(np.float32), tuple(classes), encoder, key)
    if cached is not None:
        bank.save(cached)
    return bank
