"""Road geometry as highway-env defines it: lane markings by line type, curved lanes, shoulders, street lights."""

from __future__ import annotations

import math

import numpy as np
import pytest
from camera_support import episode, luminance, truth, vehicle
from highway_env.road.lane import CircularLane, LineType, SineLane, StraightLane
from highway_env.road.road import Road, RoadNetwork

from envs.camera import Dashcam
from envs.camera.road_mesh import STRIPE_LENGTH_M, STRIPE_SPACING_M, Layer, build_road_mesh

S, C, N = LineType.STRIPED, LineType.CONTINUOUS_LINE, LineType.NONE


def _one_lane(line_types, length_m=100.0) -> Road:  # noqa: ANN001
    net = RoadNetwork()
    net.add_lane("a", "b", StraightLane([0.0, 0.0], [length_m, 0.0], line_types=line_types))
    return Road(network=net)


def test_marking_quads_follow_line_types():
    mesh = build_road_mesh(_one_lane((C, S)))
    markings = mesh.quads[mesh.layers == Layer.MARKING]
    dashes = [q for q in markings if q[:, 1].mean() > 0]  # right edge (y = +2) is striped
    solid = [q for q in markings if q[:, 1].mean() < 0]
    assert len(dashes) == math.ceil(100.0 / STRIPE_SPACING_M)
    first = dashes[0]
    assert first[:, 0].min() == pytest.approx(0.0) and first[:, 0].max() == pytest.approx(STRIPE_LENGTH_M)
    assert sum(np.ptp(q[:, 0]) for q in solid) == pytest.approx(100.0)  # one continuous line over the lane
    assert (mesh.layers == Layer.SHOULDER).sum() > 0  # a solid edge gets a shoulder
    bare = build_road_mesh(_one_lane((N, N)))
    assert (bare.layers == Layer.MARKING).sum() == 0 and (bare.layers == Layer.SHOULDER).sum() == 0


def test_striped_line_is_dashed_in_the_image_and_solid_line_is_not():
    ego = vehicle("ego", 10.0, 0.0, kind="ego")
    cam = Dashcam(_one_lane((C, S), 400.0), episode(), 448, 448)
    bright = luminance(cam.render(truth(ego=ego))) > 200
    pose = cam.camera.pose(ego.x_m, ego.y_m, 0.0)
    xs = np.arange(13.5, 25.5, 0.1)  # world x along the lane; dashes cover [4.33 k, 4.33 k + 3]
    runs = {}
    for side, lateral in (("left", -2.0), ("right", 2.0)):
        pix = cam.camera.project(cam.camera.to_camera(pose, xs, np.full_like(xs, lateral), 0.0))
        hits = [bool(bright[int(round(v)), int(round(u))]) for u, v in pix]
        runs[side] = sum(1 for a, b in zip(hits, hits[1:]) if b and not a) + hits[0]
    assert runs["left"] == 1
    assert runs["right"] == 3  # the dashes at 12.99 (seen from 13.5), 17.32 and 21.65 m


def test_curved_and_merge_lanes_render_road_surface():
    net = RoadNetwork()
    net.add_lane("a", "b", StraightLane([0.0, 0.0], [60.0, 0.0], line_types=(C, S)))
    net.add_lane("b", "c", CircularLane([60.0, 30.0], 30.0, -math.pi / 2, 0.0, clockwise=True, line_types=(C, C)))
    net.add_lane("j", "k", SineLane([0.0, 10.0], [60.0, 4.0], 2.0, 2 * math.pi / 60.0, 0.0, line_types=(C, C)))
    road = Road(network=net)
    mesh = build_road_mesh(road)
    assert len(mesh.quads) > 30
    ego = vehicle("ego", 50.0, 0.0, kind="ego")
    frame = Dashcam(road, episode(), 160, 120).render(truth(ego=ego))
    asphalt = np.all(np.abs(frame.astype(int) - np.array((88, 88, 92))) <= 2, axis=2)
    assert asphalt[70:, :].mean() > 0.3  # the road fills much of the lower image
    assert asphalt[70:, 120:].mean() > 0.05  # and the circular lane bends off to the right (y grows)


def test_street_lights_only_at_night_lit():
    road = _one_lane((C, C), 500.0)
    assert len(build_road_mesh(road).lamps) == 0
    lit = build_road_mesh(road, street_lights=True)
    assert len(lit.lamps) == 2 * 10  # both edges, every 50 m
    assert (lit.layers == Layer.POOL).sum() > 0
