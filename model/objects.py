"""Object-level inputs of the Dual-Branch model: per detected object, a crop feature and its box geometry over time.

DAD's released features hold, per frame, the full frame (slot 0) and up to 19 detected objects (slots 1–19) with
their boxes (``det``, x1 y1 x2 y2 score class). The simulator pipeline has the same structure: the detector sensor
model (:mod:`envs.camera.detector`) gives boxes and tracker ids, :func:`crop_objects` cuts each box out of the
rendered frame at :data:`CROP_PX` (where brake lamps and indicators are a few pixels, not a fraction of one), the
crop encoder (:mod:`model.encoders.crop`) encodes it, and :class:`BoxTracks` adds what a box does over time — its
growth rate (looming: d log h / dt is the inverse time to contact of a body closing straight on) and its lateral
drift (a cut-in) — from the boxes alone. Slot features are ``[present, geometry..., appearance...]``; a zero row is
an empty slot, so the model's mask is channel 0.

The ``objects`` reference (:func:`sensor_features`) uses the same slots with an object-list sensor's noisy range,
range rate, lateral offset, lateral speed and lamp flags (:mod:`envs.sensors`) instead of crops.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, TypeVar

import cv2
import numpy as np

from envs.camera.detector import CLASSES, MAX_OBJECTS

if TYPE_CHECKING:
    import torch

CROP_PX = 32
"""Side of an object crop [px]."""
CROP_MARGIN = 0.15
"""Crops extend each box by this fraction of its size on every side."""
SPANS = (10, 20)
"""Frame spans of the box-motion features (0.5 s and 1 s at 20 fps): least-squares slopes over the boxes of the
track within the span."""
GEOMETRY_FIELDS: tuple[str, ...] = (
    "present", "centre_x", "bottom_y", "width", "height", "log_height",
    *(f"looming_{k}" for k in SPANS), *(f"drift_{k}" for k in SPANS), "age", "score",
    *(f"class_{c}" for c in CLASSES),
)
"""Columns of :meth:`BoxTracks.update` rows: centre/bottom/size in frame units, log height, box growth rate
d(log h)/dt [1/s] and lateral drift d(centre_x)/dt [frame widths/s] fitted over each span, track age [s, capped at 1],
detector score, class one-hot."""
GEOMETRY_DIM = len(GEOMETRY_FIELDS)
SLOTS_FORMAT = f"slots-2:{','.join(GEOMETRY_FIELDS)}:{CROP_PX}:{CROP_MARGIN}"
"""Identity of the pixel slot layout and of how it is computed (bump the number when the computation changes):
extracted slots of another format are recomputed."""
SENSOR_DIM = 1 + 7 + len(CLASSES)
"""``objects`` slot: present, the 7 sensor readings (scaled), class one-hot."""
EGO_FIELDS = ("speed_ms", "accel_ms2")
"""What the ego knows of itself (its CAN bus), appended to every filled slot by :func:`with_ego` where a model was
trained with it: a closing object means something else when the ego is already braking."""
EGO_SCALE = np.array((30.0, 5.0), dtype=np.float32)
"""Scale of the :data:`EGO_FIELDS` columns (m/s, m/s²)."""
EGO_DIM = len(EGO_FIELDS)


def crop_objects(frame: np.ndarray, boxes: np.ndarray, size: int = CROP_PX, margin: float = CROP_MARGIN) -> np.ndarray:
    """Crops ``N×size×size×3`` uint8 of the boxes ``N×4`` (x1 y1 x2 y2 px) from ``frame`` (H×W×3), each box grown by
    ``margin`` on every side and resized to a square (``cv2.INTER_AREA`` when shrinking, bilinear when growing)."""
    h, w = frame.shape[:2]
    out = np.zeros((len(boxes), size, size, 3), dtype=np.uint8)
    for i, (x1, y1, x2, y2) in enumerate(np.asarray(boxes, dtype=np.float64)):
        mx, my = margin * (x2 - x1) + 0.5, margin * (y2 - y1) + 0.5
        a, b = max(int(math.floor(x1 - mx)), 0), min(int(math.ceil(x2 + mx)) + 1, w)
        c, d = max(int(math.floor(y1 - my)), 0), min(int(math.ceil(y2 + my)) + 1, h)
        if b <= a or d <= c:
            continue
        patch = frame[c:d, a:b]
        interp = cv2.INTER_AREA if patch.shape[0] > size and patch.shape[1] > size else cv2.INTER_LINEAR
        out[i] = cv2.resize(patch, (size, size), interpolation=interp)
    return out


class BoxTracks:
    """Box history per tracker id, turning each frame's detections into :data:`GEOMETRY_FIELDS` rows.

    :param width: frame width [px]
    :param height: frame height [px]
    :param fps: frame rate [Hz] (the motion features are per second)
    """

    def __init__(self, width: int, height: int, fps: float) -> None:
        self.width, self.height, self.fps = float(width), float(height), float(fps)
        self.frame = 0
        self._history: dict[int, list[tuple[int, float, float]]] = {}  # id → [(frame, log h, centre x)]
        self._first: dict[int, int] = {}  # id → frame of first sight (the history keeps only the last spans)

    def update(self, det: np.ndarray, tracks: np.ndarray) -> np.ndarray:
        """``det`` K×6 (x1 y1 x2 y2 score class+1, zero rows empty) and ``tracks`` K ids → K×GEOMETRY_DIM rows."""
        out = np.zeros((len(det), GEOMETRY_DIM), dtype=np.float32)
        keep = max(SPANS)
        for i, (row, tid) in enumerate(zip(det, tracks)):
            if row[5] <= 0:
                continue
            x1, y1, x2, y2, score, cls = (float(v) for v in row)
            w, h = max(x2 - x1, 1.0), max(y2 - y1, 1.0)
            cx, logh = (0.5 * (x1 + x2)) / self.width, math.log(h)
            hist = self._history.setdefault(int(tid), [])
            first = self._first.setdefault(int(tid), self.frame)
            hist.append((self.frame, logh, cx))
            while hist and hist[0][0] < self.frame - keep:
                hist.pop(0)
            feats = [1.0, 2.0 * cx - 1.0, y2 / self.height, w / self.width, h / self.height, logh / 5.0]
            motion = [self._slopes([p for p in hist if p[0] >= self.frame - span]) for span in SPANS]
            feats += [m[0] for m in motion] + [m[1] for m in motion]
            feats += [min((self.frame - first) / self.fps, 1.0), score]
            onehot = [0.0] * len(CLASSES)
            onehot[int(cls) - 1] = 1.0
            out[i] = feats + onehot
        self.frame += 1
        return out


    def _slopes(self, points: list[tuple[int, float, float]]) -> tuple[float, float]:
        """Least-squares slopes per second of log h and of centre x over ``points`` (frame, log h, centre x):
        a detector's boxes jitter frame to frame, and a fit over the span averages that out where a two-point
        difference would double it. (0, 0) for fewer than two points."""
        if len(points) < 2:
            return 0.0, 0.0
        arr = np.asarray(points, dtype=np.float64)
        t = (arr[:, 0] - arr[:, 0].mean()) / self.fps
        var = float(t @ t)
        return float(t @ arr[:, 1]) / var, float(t @ arr[:, 2]) / var


def with_ego(slots: np.ndarray, ego: np.ndarray) -> np.ndarray:
    """Slots ``…×K×F`` → ``…×K×(F + EGO_DIM)``: the ego's :data:`EGO_FIELDS` (``…×EGO_DIM``, one row per frame)
    scaled and appended to every filled slot (channel 0 > 0); empty slots stay zero."""
    ego = np.asarray(ego, dtype=np.float32) / EGO_SCALE
    cols = np.broadcast_to(ego[..., None, :], (*slots.shape[:-1], EGO_DIM))
    cols = np.where(slots[..., :1] > 0, cols, 0.0).astype(np.float32)
    return np.concatenate((slots.astype(np.float32, copy=False), cols), axis=-1)


def object_features(geometry: np.ndarray, appearance: np.ndarray | None) -> np.ndarray:
    """Slot rows ``[geometry | appearance]`` (appearance zeroed on empty slots)."""
    if appearance is None:
        return geometry
    app = np.where(geometry[:, :1] > 0, appearance, 0.0).astype(np.float32)
    return np.concatenate((geometry, app), axis=1)


def sensor_features(states: np.ndarray, det: np.ndarray) -> np.ndarray:
    """``objects`` slot rows from object-list readings K×7 (:data:`envs.sensors.STATE_FIELDS`) and the boxes'
    classes: present, range/50, lateral/5, range rate/10, lateral speed/3, three lamp flags, class one-hot."""
    out = np.zeros((len(det), SENSOR_DIM), dtype=np.float32)
    scale = np.array((50.0, 5.0, 10.0, 3.0, 1.0, 1.0, 1.0), dtype=np.float32)
    for i, row in enumerate(det):
        if row[5] <= 0:
            continue
        out[i, 0] = 1.0
        out[i, 1:8] = states[i] / scale
        out[i, 8 + int(row[5]) - 1] = 1.0
    return out


SlotArray = TypeVar("SlotArray", np.ndarray, "torch.Tensor")
MIRROR_NEGATE = (2, 4)
"""Columns of a sensor-layout slot (:func:`sensor_features`) that change sign in the mirror image of a scene: lateral
offset and lateral speed."""
MIRROR_SWAP = (6, 7)
"""Columns a mirror image swaps: the left and the right indicator."""


def mirror_slots(slots: SlotArray) -> SlotArray:
    """The slots of the scene's mirror image about the ego's longitudinal axis (``…×F`` sensor-layout rows, the ego's
    :data:`EGO_FIELDS` after them or not): lateral offset and speed negated, left and right indicators swapped;
    range, range rate, brake light, class and the ego's own state stay. Empty slots stay zero. A new array or tensor
    (numpy or torch, as given)."""
    out = slots.copy() if isinstance(slots, np.ndarray) else slots.clone()
    out[..., list(MIRROR_NEGATE)] = -slots[..., list(MIRROR_NEGATE)]
    out[..., list(MIRROR_SWAP)] = slots[..., list(MIRROR_SWAP[::-1])]
    return out


KINEMATIC_FIELDS = ("inverse_ttc", "lateral_at_contact", "required_decel")
"""What :func:`kinematic_features` derives from a sensor-layout slot's range, lateral offset and their rates: the
closing rate over the range [1/s] (the inverse of the time to contact a TTC rule thresholds), the lateral offset the
object will have at that contact if both keep their rates [m, clipped to ±10], and the constant deceleration that
would stop the closing within the range [m/s², clipped to 20]."""
KINEMATIC_DIM = len(KINEMATIC_FIELDS)
KINEMATIC_SCALE = (2.0, 5.0, 10.0)
"""Scales of the :data:`KINEMATIC_FIELDS` columns (1/s, m, m/s²)."""
KINEMATIC_HORIZON_S = 6.0
"""Longest time to contact the lateral extrapolation runs to [s] (an object not closing is extrapolated this far)."""


def kinematic_features(slots: "torch.Tensor") -> "torch.Tensor":
    """``…×K×KINEMATIC_DIM`` scaled :data:`KINEMATIC_FIELDS` of sensor-layout slots ``…×K×F``
    (:func:`sensor_features`' columns 1–4: range/50, lateral/5, range rate/10, lateral speed/3), zero on empty slots.

    A ratio such as closing rate over range is what a TTC rule thresholds, and what a small MLP over the scaled
    readings only approximates; given as inputs, the temporal model can spend its capacity on what kinematics does
    not say (lamps, indicators, how the rates change). The mirror image (:func:`mirror_slots`) negates the lateral
    column and leaves the other two, as it should.
    """
    import torch

    rng_m = (50.0 * slots[..., 1]).clamp(min=1.0)
    lateral_m, closing_ms = 5.0 * slots[..., 2], (-10.0 * slots[..., 3]).clamp(min=0.0)
    lateral_speed_ms = 3.0 * slots[..., 4]
    ttc_s = (rng_m / closing_ms.clamp(min=1e-3)).clamp(max=KINEMATIC_HORIZON_S)
    cols = (
        (closing_ms / rng_m).clamp(max=2.0 * KINEMATIC_SCALE[0]),
        (lateral_m + lateral_speed_ms * ttc_s).clamp(-10.0, 10.0),
        (closing_ms ** 2 / (2.0 * rng_m)).clamp(max=20.0),
    )
    scale = torch.tensor(KINEMATIC_SCALE, dtype=slots.dtype, device=slots.device)
    out = torch.stack(cols, dim=-1) / scale
    return out * (slots[..., :1] > 0.5).to(slots.dtype)


def clip_geometry(det: np.ndarray, tracks: np.ndarray, width: int, height: int, fps: float) -> np.ndarray:
    """T×K×GEOMETRY_DIM geometry of a whole clip (``det`` T×K×6, ``tracks`` T×K), frame by frame."""
    boxes = BoxTracks(width, height, fps)
    return np.stack([boxes.update(d, t) for d, t in zip(det, tracks)])


def pad_slots(rows: Sequence[np.ndarray] | np.ndarray, dim: int, slots: int = MAX_OBJECTS) -> np.ndarray:
    """K×dim rows → ``slots``×dim (zero rows appended, extra rows dropped)."""
    out = np.zeros((slots, dim), dtype=np.float32)
    rows = np.asarray(rows, dtype=np.float32).reshape(-1, dim)[:slots]
    out[: len(rows)] = rows
    return out
