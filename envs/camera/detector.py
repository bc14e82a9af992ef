"""A 2D object detector as a sensor model: image boxes of the road users the dashcam sees, with seeded noise.

The boxes come from the camera projection of each actor's 3D body (the same :class:`~envs.camera.projection.Pinhole`
as the dashcam, so a box frames the actor drawn in the frame), then pass through what makes a real detector
imperfect:

* **misses** — a seeded draw per actor and frame with a probability that grows with distance (quadratically from
  ``clear_range_m`` to zero detection at ``max_range_m``), shrinks the usable range in the dark and in fog/rain/snow,
  and grows with the share of the box hidden behind nearer boxes (fully hidden boxes are never reported);
* **box jitter** — Gaussian noise on each edge, ``jitter_frac`` of the box size plus ``jitter_px``;
* **false positives** — spurious boxes near the horizon (Poisson, ``false_positive_rate`` per frame), each living a
  few frames under a track id of its own;
* **score** — a confidence that falls with the miss probability, with noise.

Its output is boxes only — pixel rectangles, a class, a score and a track id (a tracker's id, stable while the
actor is in view) — never depth, speed or TTC. :meth:`Detector.detect` reads the :class:`~envs.truth.StepTruth`
like the dashcam does; the frame it goes with is rendered from the same truth.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from envs.camera.config import CameraConfig
from envs.camera.dashcam import camera_config
from envs.camera.projection import Pinhole, Pose
from envs.errors import InputError
from envs.truth import Conditions, EpisodeInfo, StepTruth, VehicleState

CLASSES: tuple[str, ...] = ("car", "truck", "motorcycle", "obstacle", "pedestrian", "cyclist")
"""Detector classes; a box's ``cls`` column in :func:`det_array` is the index here plus one (0 = empty slot)."""
MAX_OBJECTS = 19
"""Object slots per frame, as in DAD's released features (slot 0 there is the full frame)."""
FALSE_POSITIVE_ID0 = 1_000_000
"""Track ids of false positives start here (real actors get 1, 2, ... in order of first sight)."""

_LIGHT_RANGE = {"day": 1.0, "dusk": 0.9, "night_lit": 0.8, "night_unlit": 0.7}
_WEATHER_RANGE = {"clear": 1.0, "rain": 0.85, "snow": 0.8, "fog": 0.6}


@dataclass(frozen=True)
class DetectorConfig:
    """Noise of the detector sensor model.

    :param clear_range_m: up to this distance (in daylight, clear air) nothing is missed beyond ``miss_prob``
    :param max_range_m: at this distance the detection probability has fallen to 0 (scaled by light and weather)
    :param miss_prob: miss probability at short range
    :param occlusion_miss: extra miss probability per unit of hidden box share (squared)
    :param jitter_frac: std of each box edge as a fraction of the box width (x edges) or height (y edges)
    :param jitter_px: std added to each edge [px]
    :param false_positive_rate: expected spurious boxes started per frame
    :param false_positive_frames: mean life of a spurious box [frames]
    :param min_box_px: boxes smaller than this (either side) are never reported [px]
    """

    clear_range_m: float = 35.0
    max_range_m: float = 130.0
    miss_prob: float = 0.02
    occlusion_miss: float = 1.0
    jitter_frac: float = 0.03
    jitter_px: float = 0.25
    false_positive_rate: float = 0.03
    false_positive_frames: float = 3.0
    min_box_px: float = 1.5

    def __post_init__(self) -> None:
        if not 0.0 < self.clear_range_m < self.max_range_m:
            raise InputError("needs 0 < clear_range_m < max_range_m", field="detector")
        for name in ("miss_prob", "occlusion_miss", "jitter_frac", "jitter_px", "false_positive_rate"):
            if not 0.0 <= getattr(self, name) <= (1.0 if name == "miss_prob" else 100.0):
                raise InputError(f"out of range (got {getattr(self, name)!r})", field=f"detector.{name}")
        if self.false_positive_frames < 1.0:
            raise InputError("must be >= 1", field="detector.false_positive_frames")

    def usable_range_m(self, conditions: Conditions) -> float:
        """``max_range_m`` scaled by the lighting and the weather."""
        return self.max_range_m * _LIGHT_RANGE[conditions.lighting] * _WEATHER_RANGE[conditions.weather]

    def distance_miss(self, range_m: float, conditions: Conditions) -> float:
        """Miss probability of an unoccluded actor ``range_m`` ahead (without the short-range ``miss_prob``)."""
        far = self.usable_range_m(conditions)
        near = min(self.clear_range_m, 0.9 * far)
        return float(np.clip((range_m - near) / (far - near), 0.0, 1.0) ** 2)


@dataclass(frozen=True)
class Detection:
    """One reported box.

    :param track_id: tracker id, stable while the actor stays in view (>= FALSE_POSITIVE_ID0 for false positives)
    :param cls: one of :data:`CLASSES`
    :param score: confidence in (0, 1]
    :param box_px: (x1, y1, x2, y2) in pixels of the frame, x to the right, y down, clipped to the frame
    :param actor_id: the actor it frames (``None`` for a false positive); ground truth, never a model input
    """

    track_id: int
    cls: str
    score: float
    box_px: tuple[float, float, float, float]
    actor_id: str | None = None

    @property
    def width_px(self) -> float:
        return self.box_px[2] - self.box_px[0]

    @property
    def height_px(self) -> float:
        return self.box_px[3] - self.box_px[1]


def body_corners(actor: VehicleState) -> np.ndarray:
    """The 8 corners (x, y, z) [m] of an actor's bounding box in the world frame."""
    c, s = math.cos(actor.heading_rad), math.sin(actor.heading_rad)
    hl, hw = 0.5 * actor.length_m, 0.5 * actor.width_m
    lx = np.array((hl, hl, -hl, -hl))
    ly = np.array((hw, -hw, -hw, hw))
    x = actor.x_m + lx * c - ly * s
    y = actor.y_m + lx * s + ly * c
    return np.stack((np.tile(x, 2), np.tile(y, 2), np.repeat((0.0, actor.height_m), 4)), axis=1)


class Detector:
    """Seeded detector of one episode (:mod:`envs.camera.detector` describes the model).

    :param episode: the episode (its ``camera`` block and conditions; ``seed`` seeds the noise)
    :param width: width of the frames the boxes refer to [px]; None = the camera block's
    :param height: height of those frames [px]; None = the camera block's
    :param config: noise settings
    :param camera: camera settings overriding the episode's ``camera`` block
    """

    def __init__(self, episode: EpisodeInfo, width: int | None = None, height: int | None = None,
                 config: DetectorConfig = DetectorConfig(), camera: CameraConfig | None = None) -> None:
        cam = camera if camera is not None else camera_config(episode)
        self.width = int(width if width is not None else cam.width)
        self.height = int(height if height is not None else cam.height)
        self.camera = Pinhole(cam, self.width, self.height)
        self.config = config
        self.conditions = episode.conditions
        self.rng = np.random.default_rng([int(episode.seed) & 0xFFFFFFFF, 0xDE7EC7])
        self._tracks: dict[str, int] = {}
        self._fps: list[list] = []  # [track id, remaining frames, box]
        self._next_fp = FALSE_POSITIVE_ID0

    def project(self, truth: StepTruth, actor: VehicleState,
                pose: Pose | None = None) -> tuple[tuple[float, float, float, float], float] | None:
        """Noise-free box of ``actor`` (clipped to the frame) and its depth [m], or None when it is not in view.

        :param pose: the camera pose of ``truth`` when the caller has it already (one per frame)
        """
        cam = self.camera
        pose = pose or cam.pose(truth.ego.x_m, truth.ego.y_m, truth.ego.heading_rad)
        pts = cam.to_camera(pose, *body_corners(actor).T)
        front = pts[:, 2] >= cam.near_m
        if not front.any() or pts[:, 2].min() > cam.far_m:
            return None
        pts = pts.copy()
        pts[~front, 2] = cam.near_m  # corners behind the near plane project to the image border
        px = cam.project(pts)
        x1, y1 = px.min(axis=0)
        x2, y2 = px.max(axis=0)
        x1, x2 = max(x1, 0.0), min(x2, self.width - 1.0)
        y1, y2 = max(y1, 0.0), min(y2, self.height - 1.0)
        if x2 - x1 < self.config.min_box_px or y2 - y1 < self.config.min_box_px:
            return None
        return (float(x1), float(y1), float(x2), float(y2)), float(max(pts[front, 2].min(), cam.near_m))

    def detect(self, truth: StepTruth) -> tuple[Detection, ...]:
        """This frame's detections, largest box first (at most :data:`MAX_OBJECTS`)."""
        cfg, rng = self.config, self.rng
        seen = []
        pose = self.camera.pose(truth.ego.x_m, truth.ego.y_m, truth.ego.heading_rad)
        for actor in truth.actors:
            proj = self.project(truth, actor, pose)
            if proj is not None:
                seen.append((proj[1], actor, proj[0]))
        seen.sort(key=lambda item: item[0])
        grid = np.zeros(((self.height + 3) // 4, (self.width + 3) // 4), dtype=bool)
        out: list[Detection] = []
        for depth, actor, box in seen:
            gx1, gy1 = int(box[0] // 4), int(box[1] // 4)
            gx2, gy2 = int(box[2] // 4) + 1, int(box[3] // 4) + 1
            cell = grid[gy1:gy2, gx1:gx2]
            hidden = float(cell.mean()) if cell.size else 1.0
            cell[...] = True
            p_miss = 1.0 - (1.0 - cfg.miss_prob) * (1.0 - cfg.distance_miss(depth, self.conditions)) \
                * (1.0 - min(1.0, cfg.occlusion_miss * hidden * hidden))
            draw = rng.random(6)  # fixed draws per actor and frame, so one actor's fate never shifts another's
            if hidden >= 0.9 or draw[0] < p_miss:
                continue
            w, h = box[2] - box[0], box[3] - box[1]
            sx, sy = cfg.jitter_frac * w + cfg.jitter_px, cfg.jitter_frac * h + cfg.jitter_px
            noise = _normal(draw[1:5]) * np.array((sx, sy, sx, sy))
            x1, y1, x2, y2 = (np.array(box) + noise).tolist()
            x1, x2 = sorted((float(np.clip(x1, 0, self.width - 1)), float(np.clip(x2, 0, self.width - 1))))
            y1, y2 = sorted((float(np.clip(y1, 0, self.height - 1)), float(np.clip(y2, 0, self.height - 1))))
            if x2 - x1 < cfg.min_box_px or y2 - y1 < cfg.min_box_px:
                continue
            track = self._tracks.setdefault(actor.actor_id, len(self._tracks) + 1)
            score = float(np.clip(1.0 - 0.8 * p_miss + 0.05 * (draw[5] - 0.5), 0.05, 1.0))
            out.append(Detection(track, actor.kind, score, (x1, y1, x2, y2), actor.actor_id))
        out.extend(self._false_positives())
        out.sort(key=lambda d: -d.width_px * d.height_px)  # largest first: a detector knows no depth
        return tuple(out[:MAX_OBJECTS])

    def _false_positives(self) -> list[Detection]:
        """Advance the living spurious boxes and start new ones."""
        cfg, rng = self.config, self.rng
        self._fps = [[tid, left - 1, box] for tid, left, box in self._fps if left > 1]
        for _ in range(int(rng.poisson(cfg.false_positive_rate))):
            size = float(rng.uniform(3.0, 0.12 * self.width))
            cx = float(rng.uniform(0.1, 0.9) * self.width)
            bottom = float(self.camera.horizon_row + rng.uniform(0.0, 0.2) * self.height)
            box = (cx - size / 2, bottom - 0.7 * size, cx + size / 2, bottom)
            box = (max(box[0], 0.0), max(box[1], 0.0), min(box[2], self.width - 1.0), min(box[3], self.height - 1.0))
            self._fps.append([self._next_fp, int(rng.geometric(1.0 / cfg.false_positive_frames)), box])
            self._next_fp += 1
        return [Detection(tid, "car", float(rng.uniform(0.3, 0.6)), box) for tid, _, box in self._fps]


def _normal(u: np.ndarray) -> np.ndarray:
    """Standard normals from uniforms (Box–Muller on pairs), so each actor consumes a fixed number of draws."""
    u = np.clip(u, 1e-12, 1.0)
    r = np.sqrt(-2.0 * np.log(u[0::2]))
    return np.concatenate((r * np.cos(2 * np.pi * u[1::2]), r * np.sin(2 * np.pi * u[1::2])))


def track_array(detections: tuple[Detection, ...] | list[Detection], slots: int = MAX_OBJECTS) -> np.ndarray:
    """The tracker ids of :func:`det_array`'s rows (0 for empty slots), int64."""
    out = np.zeros(slots, dtype=np.int64)
    ids = [d.track_id for d in detections[:slots]]
    out[: len(ids)] = ids
    return out


def det_array(detections: tuple[Detection, ...] | list[Detection], slots: int = MAX_OBJECTS) -> np.ndarray:
    """Detections in DAD's ``det`` layout: ``slots``×6 float32 rows (x1, y1, x2, y2, score, class index + 1),
    zero rows for empty slots."""
    out = np.zeros((slots, 6), dtype=np.float32)
    for i, d in enumerate(detections[:slots]):
        out[i] = (*d.box_px, d.score, CLASSES.index(d.cls) + 1)
    return out
