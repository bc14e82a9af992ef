"""Pinhole projection of a dashcam mounted on the ego, and near-plane clipping.

World frame (highway-env): x along the road [m], y to the right of travel [m], z up from the road [m], heading from
+x toward +y [rad]. Camera frame (OpenCV): X to the right, Y down, Z along the optical axis [m]. The camera sits
``forward_m`` ahead of the ego's centre at ``height_m`` above the road, looks along the ego's heading and is pitched
down by ``pitch_deg``; it has no roll. Pixel coordinates put pixel centres on integers, so the optical axis lands on
``((W - 1) / 2, (H - 1) / 2)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from envs.camera.config import CameraConfig

NEAR_M = 0.5
"""Near clipping plane [m]: geometry closer than this along the optical axis is cut away."""


@dataclass(frozen=True)
class Pose:
    """Where the camera is at one frame: optical centre on the road plane (x, y) [m] and heading [rad]."""

    x_m: float
    y_m: float
    heading_rad: float


class Pinhole:
    """Square-pixel pinhole camera of ``width`` × ``height`` pixels with the horizontal FOV of ``config``.

    :param config: mounting and optics (height, forward offset, FOV, pitch, far limit)
    :param width: image width [px]
    :param height: image height [px]
    """

    def __init__(self, config: CameraConfig, width: int, height: int) -> None:
        self.config = config
        self.width = width
        self.height = height
        self.focal_px = (width / 2.0) / math.tan(math.radians(config.fov_deg) / 2.0)
        self.cx = (width - 1) / 2.0
        self.cy = (height - 1) / 2.0
        pitch = math.radians(config.pitch_deg)
        self.cos_pitch = math.cos(pitch)
        self.sin_pitch = math.sin(pitch)
        self.near_m = NEAR_M
        self.far_m = config.far_m
        # half-widths of the frustum per metre of depth, with a margin so that polygons touching the edge are kept
        self.tan_x = (self.cx + 2.0) / self.focal_px
        self.tan_y = (self.cy + 2.0) / self.focal_px
        # |X / Z| bound that keeps fixed-point pixel coordinates (up to 4 fractional bits) below 2^30
        self._guard = float(2**26) / self.focal_px

    @property
    def horizon_row(self) -> float:
        """Image row of the horizon (the vanishing line of the flat road) [px]."""
        return self.cy - self.focal_px * self.sin_pitch / self.cos_pitch

    def pose(self, x_m: float, y_m: float, heading_rad: float) -> Pose:
        """Camera pose of an ego whose centre is at (x_m, y_m) with this heading."""
        forward = self.config.forward_m
        return Pose(x_m + forward * math.cos(heading_rad), y_m + forward * math.sin(heading_rad), heading_rad)

    def world_to_camera(self, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
        """``(R, t)`` such that camera coordinates are ``world_xyz @ R.T + t`` for world points (x, y, z) [m]."""
        c, s = math.cos(pose.heading_rad), math.sin(pose.heading_rad)
        cp, sp = self.cos_pitch, self.sin_pitch
        rot = np.array(
            (
                (-s, c, 0.0),  # X: right of the heading
                (-c * sp, -s * sp, -cp),  # Y: down, tilted by the pitch
                (c * cp, s * cp, -sp),  # Z: optical axis
            )
        )
        origin = np.array((pose.x_m, pose.y_m, self.config.height_m))
        return rot, -(rot @ origin)

    def to_camera(self, pose: Pose, x: np.ndarray, y: np.ndarray, z: np.ndarray | float) -> np.ndarray:
        """World points (arrays of x, y, z [m], of one shape) → camera coordinates ``(..., 3)`` = (X, Y, Z) [m]."""
        rot, offset = self.world_to_camera(pose)
        x, y, z = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(y, np.float64), np.asarray(z, np.float64))
        return np.stack((x, y, z), axis=-1) @ rot.T + offset

    def pixels(self, polygons: np.ndarray, shift: int) -> tuple[np.ndarray, np.ndarray, dict[int, np.ndarray]]:
        """Project polygons ``(N, K, 3)`` (camera coordinates) to OpenCV fixed-point pixel coordinates with ``shift``
        fractional bits, clipping those that cross the near plane or leave a guard band so wide (``|X / Z| <= 2^26 /
        focal_px``) that fixed-point coordinates cannot overflow; OpenCV clips the rest to the image.

        :return: ``(pixels, valid, clipped)``: int32 ``(N, K, 2)`` for the polygons needing no clip, whether anything
            of each polygon is left, and the clipped polygons' pixels by index (they have more vertices)
        """
        depth = polygons[..., 2]
        reach = self._guard * np.maximum(depth, self.near_m)
        easy = (depth.min(axis=-1) >= self.near_m) & (np.abs(polygons[..., 0]) <= reach).all(axis=-1)
        pix = self._fixed(polygons, shift)
        valid = np.ones(len(polygons), dtype=bool)
        hard = np.flatnonzero(~easy)
        clipped_pix: dict[int, np.ndarray] = {}
        if len(hard):
            clipped, ok = clip_plane(polygons[hard], np.array((0.0, 0.0, 1.0)), self.near_m)
            for side in (1.0, -1.0):
                if (side * clipped[..., 0] < -self._guard * clipped[..., 2]).any():
                    clipped, inside = clip_plane(clipped, np.array((side, 0.0, self._guard)), 0.0)
                    ok &= inside
            valid[hard] = ok
            clipped_pix = dict(zip(hard.tolist(), self._fixed(clipped, shift)))
        return pix, valid, clipped_pix

    def _fixed(self, polygons: np.ndarray, shift: int) -> np.ndarray:
        scale = float(1 << shift)
        inv = (self.focal_px * scale) / np.maximum(polygons[..., 2], self.near_m)
        pix = np.empty(polygons.shape[:-1] + (2,), dtype=np.int32)
        np.rint(self.cx * scale + polygons[..., 0] * inv, out=pix[..., 0], casting="unsafe")
        np.rint(self.cy * scale + polygons[..., 1] * inv, out=pix[..., 1], casting="unsafe")
        return pix

    def project(self, cam: np.ndarray) -> np.ndarray:
        """Camera coordinates ``(..., 3)`` with Z > 0 → pixel coordinates ``(..., 2)`` [px]."""
        inv = self.focal_px / cam[..., 2]
        return np.stack((self.cx + cam[..., 0] * inv, self.cy + cam[..., 1] * inv), axis=-1)

    def visible(self, cam: np.ndarray) -> np.ndarray:
        """Mask over polygons ``(N, K, 3)``: some part in front of the near plane, inside the far limit and not wholly
        outside the left, right, top or bottom of the frustum."""
        X, Y, Z = cam[..., 0], cam[..., 1], cam[..., 2]
        front = Z.max(axis=-1) >= self.near_m
        near_enough = Z.min(axis=-1) <= self.far_m
        zc = np.maximum(Z, self.near_m)
        inside_x = ~((X > zc * self.tan_x).all(axis=-1) | (X < -zc * self.tan_x).all(axis=-1))
        inside_y = ~((Y > zc * self.tan_y).all(axis=-1) | (Y < -zc * self.tan_y).all(axis=-1))
        return front & near_enough & inside_x & inside_y


def clip_plane(polygons: np.ndarray, normal: np.ndarray, offset: float) -> tuple[np.ndarray, np.ndarray]:
    """Sutherland–Hodgman clip of convex polygons ``(N, K, 3)`` to the half-space ``p · normal >= offset``.

    Each clipped polygon keeps a fixed ``2K`` vertices (its own vertices and edge crossings in order, gaps filled by
    repeating a neighbour, which leaves a convex polygon unchanged), so the whole batch stays one array.

    :return: ``(clipped (N, 2K, 3), valid (N,))``; ``valid`` is False where nothing is inside the half-space
    """
    count, corners = polygons.shape[:2]
    following = (np.arange(corners) + 1) % corners
    nxt = polygons[:, following]
    dist = polygons @ normal - offset
    dist_next = dist[:, following]
    inside = dist >= 0.0
    crossing = inside != (dist_next >= 0.0)
    t = np.where(crossing, dist / np.where(crossing, dist - dist_next, 1.0), 0.0)
    cut = polygons + t[..., None] * (nxt - polygons)
    candidates = np.stack((polygons, cut), axis=2).reshape(count, 2 * corners, 3)
    keep = np.stack((inside, crossing), axis=2).reshape(count, 2 * corners)
    index = np.where(keep, np.arange(2 * corners), -1)
    filled = np.maximum.accumulate(index, axis=1)
    filled = np.where(filled < 0, index.max(axis=1, keepdims=True), filled)
    clipped = candidates[np.arange(count)[:, None], np.maximum(filled, 0)]
    return clipped, inside.any(axis=1)
