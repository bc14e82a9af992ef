"""Dashcam geometry against closed-form pinhole answers: axis, size with distance, side, occlusion, clipping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from camera_support import EGO, LANE_M, MAGENTA, episode, magenta, straight_road, truth, vehicle

from envs.camera import CameraConfig, Dashcam
from envs.camera.projection import Pinhole, clip_plane


@pytest.fixture(scope="module")
def road():
    return straight_road()


def test_point_on_optical_axis_lands_at_image_centre():
    config = CameraConfig(pitch_deg=7.0, height_m=1.4, forward_m=0.5)
    cam = Pinhole(config, 320, 180)
    pose = cam.pose(10.0, 2.0, 0.3)
    # 25 m along the optical axis: along the heading, dropping by tan(pitch) per metre
    t = 25.0
    pitch = math.radians(7.0)
    ahead, down = t * math.cos(pitch), t * math.sin(pitch)
    x = pose.x_m + ahead * math.cos(0.3)
    y = pose.y_m + ahead * math.sin(0.3)
    pix = cam.project(cam.to_camera(pose, np.array([x]), np.array([y]), np.array([1.4 - down])))[0]
    assert pix == pytest.approx((159.5, 89.5), abs=1e-9)
    # focal length from the horizontal FOV: a point 45 deg to the right (fov 90) lands on the right edge
    cam0 = Pinhole(CameraConfig(pitch_deg=0.0), 320, 180)
    pose0 = cam0.pose(0.0, 0.0, 0.0)
    edge = cam0.project(cam0.to_camera(pose0, np.array([0.8 + 10.0]), np.array([10.0]), np.array([1.3])))[0]
    assert edge == pytest.approx((159.5 + 160.0, 89.5))


def _face_rows(frame: np.ndarray) -> int:
    column = magenta(frame)[:, frame.shape[1] // 2]
    return int(column.sum())


def test_vehicle_twice_as_far_is_half_as_tall(road):
    config = CameraConfig(pitch_deg=0.0)
    cam = Dashcam(road, episode(), 448, 448, config=config)
    heights = {}
    for d in (20.0, 40.0):  # depth of the rear face from the camera [m]
        x = EGO.x_m + config.forward_m + d + 0.5
        box = vehicle("box", x, EGO.y_m, kind="obstacle", rgb=MAGENTA, length_m=1.0, width_m=1.8, height_m=2.0)
        heights[d] = _face_rows(cam.render(truth(box)))
        assert heights[d] == pytest.approx(224.0 * 2.0 / d, abs=1.0)  # f * H / Z, f = W / 2 at 90 deg
    assert abs(heights[40.0] - heights[20.0] / 2.0) <= 1.0


@pytest.mark.parametrize("lane_y, side", [(0.0, -1), (2 * LANE_M, 1)])
def test_vehicle_in_left_lane_appears_left_of_centre(road, lane_y, side):
    cam = Dashcam(road, episode(), 224, 224)
    frame = cam.render(truth(vehicle("car", EGO.x_m + 25.0, lane_y, rgb=MAGENTA)))
    cols = np.nonzero(magenta(frame))[1]
    assert len(cols) > 20
    assert np.sign(cols.mean() - 111.5) == side
    assert (np.sign(cols - 111.5) == side).all()


def test_near_vehicle_occludes_far_one_in_same_lane(road):
    cam = Dashcam(road, episode(), 224, 224)
    far = vehicle("far", EGO.x_m + 40.0, EGO.y_m, rgb=MAGENTA)
    near = vehicle("near", EGO.x_m + 15.0, EGO.y_m, rgb=(120, 120, 120))
    assert magenta(cam.render(truth(far))).sum() > 8
    both = cam.render(truth(far, near))
    assert magenta(both).sum() == 0
    assert np.array_equal(both, cam.render(truth(near, far)))  # drawn by distance, not by list order


def test_clip_plane_cuts_a_quad_at_the_near_plane():
    quad = np.array([[[-1.0, 0.0, -1.0], [1.0, 0.0, -1.0], [1.0, 0.0, 3.0], [-1.0, 0.0, 3.0]]])
    clipped, valid = clip_plane(quad, np.array((0.0, 0.0, 1.0)), 0.5)
    assert valid.tolist() == [True]
    corners = {tuple(np.round(p, 9)) for p in clipped[0]}
    assert corners == {(1.0, 0.0, 0.5), (1.0, 0.0, 3.0), (-1.0, 0.0, 3.0), (-1.0, 0.0, 0.5)}
    behind = quad.copy()
    behind[..., 2] = -2.0
    assert clip_plane(behind, np.array((0.0, 0.0, 1.0)), 0.5)[1].tolist() == [False]


def test_vehicle_straddling_the_near_plane_is_clipped_not_dropped(road):
    cam = Dashcam(road, episode(), 224, 224)
    beside = vehicle("beside", EGO.x_m + 1.0, EGO.y_m - LANE_M, rgb=MAGENTA, length_m=12.0, kind="truck", height_m=3.5)
    frame = cam.render(truth(beside))
    mask = magenta(frame) | (frame.astype(int).sum(axis=2) < 120)
    assert mask[:, :60].mean() > 0.3  # fills the left edge of the view
