"""The ``sim`` dataset kind: dashcam clips generated from the simulator (``testbed dataset generate``).

Layout of a dataset root::

    <root>/<split>/<clip_id>.npz            one clip (np.savez_compressed)
    <root>/<split>/generation.json          how the split was generated (suites, hashes, clip spec, seeds)
    <root>/<split>/features/<tag>/<clip_id>.npy   T×D float32 frame-encoder features of the clip (optional)
    <root>/<split>/features/<tag>/encoder.json    {"encoder": "simcnn", "weights_sha256": ..., "dim": D}
    <root>/<split>/features/<tag>/<clip_id>.objects.npy   T×19×D pixel object slots (with the crop encoder)
    <root>/<split>/features/<tag>/<clip_id>.state.npy     T×19×14 state estimates of those slots (optional)
    <root>/<split>/features/<tag>/state.json      {"weights_sha256": ..., "objects_sha256": ..., "estimator": ...}

Keys of a clip file: ``frames`` T×S×S×3 uint8 RGB (already resized to the encoder's input size), ``signals`` T×K
float32 ground-truth signals of each frame (names in :data:`SIGNALS`, used to pretrain the frame encoder), ``label``
(1 = the baseline rollout collided), ``toa`` (0-based frame of first contact; T + 1 for negatives; the simulation
stops at contact, so the frames after ``toa`` repeat the contact frame), ``fps`` [Hz],
``meta`` (a JSON string: scenario, suite, family, seed, conditions, params, contact step and impact speed).

With ``features`` (a tag under ``features/``, or ``"auto"`` for the only one present) items carry per-frame
features; with ``features=None`` (or ``"auto"`` when none were extracted) they carry the frames.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from envs.errors import InputError
from model.datasets.base import ClipDataset, ClipRecord, npz_array

SIGNALS: tuple[str, ...] = (
    "lead_present",      # an in-path lead within LEAD_RANGE_M (0/1)
    "lead_inv_gap",      # 10 / (10 + gap_m) of that lead, 0 without one
    "lead_brake_light",  # the lead's brake lights are lit (0/1)
    "inv_ttc",           # min(1 / ttc_s, 2) [1/s] to the lead, 0 when not closing (needs motion: not a frame target)
    "near_present",      # a road user ahead within NEAR_RANGE_M longitudinally and 6 m laterally (0/1)
    "near_lateral",      # its lateral offset from the ego's centre line / 4 m, clipped to [-1, 1]
    "near_inv_gap",      # 10 / (10 + longitudinal distance) of that road user, 0 without one
    "near_indicator_in", # its indicator toward the ego's path (or hazard) is lit in this frame (0/1, blinks)
    "crossing_present",  # a road user ahead within 50 m whose heading differs from the ego's by more than 30° (0/1)
)
"""Names of the columns of a clip's ``signals``, in order."""

OBJECT_KEYS: tuple[str, ...] = ("det", "tracks", "crops", "sensor", "object_truth")
"""Per-frame object arrays of a clip (19 slots each): ``det`` T×19×6 boxes in DAD's layout (x1 y1 x2 y2 score
class+1, px of the rendered ``frame_size`` frame), ``tracks`` T×19 tracker ids, ``crops`` T×19×32×32×3 uint8,
``sensor`` T×19×7 object-list readings and ``object_truth`` T×19×7 exact relative states
(:data:`envs.sensors.STATE_FIELDS`); zero rows are empty slots."""

LEAD_RANGE_M = 80.0
NEAR_RANGE_M = 60.0
FEATURES_DIR = "features"
GENERATION_FILE = "generation.json"
ENCODER_FILE = "encoder.json"
STATE_FILE = "state.json"
"""Stamp of a feature folder's state estimates (``<clip>.state.npy``): the estimator's and the object slots' digests;
written last, so a folder without it holds none or an incomplete set."""


def split_dir(root: str | Path, split: str) -> Path:
    """Folder of one split; the split name is the folder name (``train``, ``test``, ...)."""
    if not split or "/" in split or split.startswith("."):
        raise InputError(f"must be a plain folder name (got {split!r})", field="split")
    return Path(root) / split


def clip_files(folder: Path) -> list[Path]:
    """The clip files of a split folder, in name order."""
    return sorted(p for p in folder.glob("*.npz") if not p.name.startswith("."))


def read_clip(path: Path, keys: tuple[str, ...] = ("label", "toa", "fps", "meta")) -> dict:
    """Selected keys of one clip file (only those members are decompressed); ``meta`` is parsed from JSON."""
    out: dict = {}
    try:
        with np.load(path, allow_pickle=False) as data:
            for key in keys:
                if key not in data.files:
                    raise InputError(f"missing key {key!r} (has {', '.join(data.files)})", file=str(path))
                out[key] = data[key]
    except InputError:
        raise
    except Exception as err:
        raise InputError(f"cannot read clip: {err}", file=str(path)) from None
    if "meta" in out:
        try:
            out["meta"] = json.loads(str(out["meta"]))
        except json.JSONDecodeError as err:
            raise InputError(f"'meta' is not JSON: {err}", file=str(path)) from None
    return out


def feature_tags(folder: Path) -> list[str]:
    """Tags of the feature sets extracted for a split folder."""
    base = folder / FEATURES_DIR
    return sorted(p.name for p in base.iterdir() if (p / ENCODER_FILE).is_file()) if base.is_dir() else []


def encoder_info(folder: Path, tag: str) -> dict:
    """The ``encoder.json`` of a feature set."""
    path = folder / FEATURES_DIR / tag / ENCODER_FILE
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"no feature set {tag!r} (have: {', '.join(feature_tags(folder)) or 'none'})",
                         file=str(folder), field="features") from None
    except (OSError, json.JSONDecodeError) as err:
        raise InputError(f"cannot read: {err}", file=str(path)) from None


OBJECT_KINDS = ("pixel", "estimated", "sensor")
"""What a ``sim`` item's object slots hold: ``pixel`` — box geometry and crop-encoder features, extracted with the
frame features (``features/<tag>/<clip>.objects.npy``); ``estimated`` — those slots through the state estimator
(:mod:`model.encoders.state`), in the ``sensor`` layout (``features/<tag>/<clip>.state.npy``, written by
:func:`model.pretrain.pretrain_state`); ``sensor`` — the object-list sensor's readings
(:func:`model.objects.sensor_features`, read from the clip itself; the items then carry no frame features)."""


def load_sim(  # noqa: C901 - a chain of independent file checks
        path: str | Path, split: str = "train", features: str | None = "auto", objects: str | None = None,
        ego: bool = False, **_: object) -> ClipDataset:
    """Open split ``split`` of a generated clip folder.

    :param features: feature-set tag, ``"auto"`` (the only one present, else frames) or None (frames)
    :param objects: object slots, one of :data:`OBJECT_KINDS`, or None (frame features only)
    :param ego: append the ego's own speed and acceleration (the clip's ``ego`` array, clip format 3) to every
        filled slot (:func:`model.objects.with_ego`)
    """
    if objects not in (None, *OBJECT_KINDS):
        raise InputError(f"must be one of {', '.join(OBJECT_KINDS)} (got {objects!r})", field="objects")
    if ego and objects is None:
        raise InputError("the ego's speed and acceleration join the object slots: needs objects=...", field="ego")
    root = Path(path)
    folder = split_dir(root, split)
    if not folder.is_dir():
        have = sorted(p.name for p in root.iterdir() if p.is_dir()) if root.is_dir() else []
        raise InputError(f"no split folder {split!r} (have: {', '.join(have) or 'none'})", file=str(root),
                         field="dataset")
    files = clip_files(folder)
    if not files:
        raise InputError(f"no clips in split {split!r}", file=str(folder), field="dataset")
    if objects == "sensor":
        features = None
    elif features == "auto":
        tags = feature_tags(folder)
        if len(tags) > 1:
            raise InputError(f"several feature sets ({', '.join(tags)}): pick one with features=TAG",
                             file=str(folder), field="features")
        features = tags[0] if tags else None
    encoder = None
    feat_dir = None
    if features is not None:
        encoder = str(encoder_info(folder, features).get("encoder") or "") or None
        feat_dir = folder / FEATURES_DIR / features
    records = []
    fps_seen: set[float] = set()
    for f in files:
        head = read_clip(f)
        label = int(head["label"])
        if label not in (0, 1):
            raise InputError(f"'label' must be 0 or 1 (got {label})", file=str(f))
        fps_seen.add(float(head["fps"]))
        meta = head["meta"]
        records.append(ClipRecord(id=f.stem, label=label, toa=int(head["toa"]), source=f,
                                  key=None if feat_dir is None else feat_dir / f"{f.stem}.npy",
                                  metadata={k: meta.get(k) for k in ("family", "scenario_id", "suite", "seed",
                                                                     "conditions")}))
    if len(fps_seen) != 1:
        raise InputError(f"clips have different frame rates ({sorted(fps_seen)})", file=str(folder), field="fps")

    def load(rec: ClipRecord) -> np.ndarray:
        if objects == "sensor":  # an objects-only item: T×0 frame features
            return np.zeros((npz_array(rec.source, "tracks", ndim=2).shape[0], 0), dtype=np.float32)
        if rec.key is None:
            return npz_array(rec.source, "frames", ndim=4)
        return _npy(rec.key, "features")

    from model.objects import sensor_features, with_ego  # OpenCV and the detector: only for object slots

    if objects == "estimated" and feat_dir is not None and not (feat_dir / STATE_FILE).is_file():
        raise InputError("no state estimates in this feature set (the recipe's state-estimator stage writes them)",
                         file=str(feat_dir), field="objects")

    def slots(rec: ClipRecord) -> np.ndarray:
        if objects in ("pixel", "estimated"):
            if rec.key is None:
                raise InputError(f"{objects} object slots need extracted features (testbed dataset features ...)",
                                 file=str(rec.source), field="objects")
            if objects == "estimated":
                return _npy(rec.key.with_suffix(".state.npy"), "state estimates")
            return _npy(rec.key.with_suffix(".objects.npy"), "object slots")
        sensor, det = npz_array(rec.source, "sensor", ndim=3), npz_array(rec.source, "det", ndim=3)
        return np.stack([sensor_features(s, d) for s, d in zip(sensor, det)])

    def load_objects(rec: ClipRecord) -> np.ndarray:
        # a format-2 clip has no 'ego' array: npz_array names the missing key and the file
        return with_ego(slots(rec), npz_array(rec.source, "ego", ndim=2)) if ego else slots(rec)

    return ClipDataset("sim", root, split, records, load, fps_seen.pop(), encoder,
                       load_objects if objects else None, objects, ego)


def _npy(path: Path, what: str) -> np.ndarray:
    """One extracted array; every failure is one InputError naming the file."""
    try:
        return np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise InputError(f"{what} not extracted for this clip", file=str(path)) from None
    except Exception as err:
        raise InputError(f"cannot read {what}: {err}", file=str(path)) from None

