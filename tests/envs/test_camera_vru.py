"""Pedestrians and cyclists in the dashcam: drawn at their real size, a walking cycle, the bicycle's lamps at
night, the ego's headlights lighting a pedestrian on an unlit road, the obstruction hiding a child until it
steps out (pixel test), and the detector reporting them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from camera_support import EGO, LANE_M, baseline_run, episode, luminance, straight_road, truth, vehicle

from envs.camera import Dashcam
from envs.camera.bodies import GAIT_PHASES, WALK_STRIDE_M, gait_phase
from envs.camera.detector import Detector
from envs.scenario import Scenario
from envs.vehicles import DIMENSIONS

PED, KID, BIKE = DIMENSIONS["pedestrian"], DIMENSIONS["pedestrian-child"], DIMENSIONS["cyclist"]


@pytest.fixture(scope="module")
def road():
    return straight_road(3)


def pedestrian(x_m, y_m, heading_rad=-np.pi / 2, speed_ms=1.39, rgb=(60, 70, 140), dims=PED):  # noqa: ANN001
    state = vehicle("ped", x_m, y_m, kind="pedestrian", rgb=rgb, length_m=dims.length_m, width_m=dims.width_m,
                    height_m=dims.height_m, heading_rad=heading_rad)
    return dataclasses.replace(state, speed_ms=speed_ms)


def cyclist(x_m, y_m, heading_rad=0.0, speed_ms=4.2):  # noqa: ANN001
    state = vehicle("bike", x_m, y_m, kind="cyclist", rgb=(150, 40, 40), length_m=BIKE.length_m,
                    width_m=BIKE.width_m, height_m=BIKE.height_m, heading_rad=heading_rad)
    return dataclasses.replace(state, speed_ms=speed_ms)


def drawn(cam: Dashcam, *actors) -> np.ndarray:  # noqa: ANN002
    """Mask of the pixels the actors change against the empty scene."""
    with_ = cam.render(truth(*actors)).astype(int)
    without = cam.render(truth()).astype(int)
    return np.abs(with_ - without).max(axis=2) > 12


@pytest.mark.parametrize("size, dims", [((224, 224), PED), ((640, 360), PED), ((640, 360), KID)])
def test_pedestrian_drawn_at_its_height_and_upright(road, size, dims):
    """The drawn figure is as tall as the pinhole projects the target's height at its distance (±15 %), and much
    taller than wide."""
    cam = Dashcam(road, episode(), *size)
    ahead = 15.0
    mask = drawn(cam, pedestrian(EGO.x_m + ahead, EGO.y_m, dims=dims))
    rows, cols = np.nonzero(mask)
    assert len(rows) > 20
    depth = ahead - cam.config.forward_m  # the camera sits forward_m ahead of the ego's centre
    expected_px = cam.camera.focal_px * dims.height_m / depth
    assert (rows.max() - rows.min() + 1) == pytest.approx(expected_px, rel=0.2)
    assert rows.max() - rows.min() > 2.0 * (cols.max() - cols.min())


def test_walking_cycle(road):
    """The gait phase steps through the cycle over one stride; legs apart and together draw differently, and a
    standing pedestrian has no phase."""
    step = WALK_STRIDE_M / GAIT_PHASES
    phases = [gait_phase("pedestrian", 0.0, -(k + 0.5) * step, -np.pi / 2, 1.39) for k in range(GAIT_PHASES)]
    assert phases == list(range(GAIT_PHASES))
    assert gait_phase("pedestrian", 5.0, 1.0, 0.0, 0.0) == -1 and gait_phase("car", 5.0, 1.0, 0.0, 9.0) == -1
    cam = Dashcam(road, episode(), 640, 360)
    side_on = [cam.render(truth(pedestrian(EGO.x_m + 10.0, EGO.y_m - d))) for d in (0.0, 2 * WALK_STRIDE_M / 8)]
    assert (np.abs(side_on[0].astype(int) - side_on[1].astype(int)).max(axis=2) > 12).sum() > 20


def test_cyclist_side_on_shows_two_wheels_and_a_rider(road):
    """Crossing side-on, a cyclist is wider than its rider: the bottom rows (the wheels) span most of its length."""
    cam = Dashcam(road, episode(), 640, 360)
    mask = drawn(cam, cyclist(EGO.x_m + 12.0, EGO.y_m, heading_rad=-np.pi / 2))
    rows, cols = np.nonzero(mask)
    height = rows.max() - rows.min() + 1
    width_px = cam.camera.focal_px * BIKE.length_m / 12.0
    wheels = mask[rows.max() - height // 5: rows.max() - height // 12]  # 0.15-0.35 m up: above the shadow
    span = np.flatnonzero(wheels.any(axis=0))
    assert span.max() - span.min() == pytest.approx(width_px, rel=0.25)
    gap = wheels[:, span.min():span.max() + 1].any(axis=0)
    assert not gap.all()  # two wheels with daylight between them


def test_cyclist_lamps_at_night_only(road):
    lit = Dashcam(road, episode(lighting="night_unlit"), 640, 360).render(truth(cyclist(EGO.x_m + 15.0, EGO.y_m)))
    day = Dashcam(road, episode(), 640, 360).render(truth(cyclist(EGO.x_m + 15.0, EGO.y_m)))
    red = lambda img: ((img[..., 0].astype(int) > 150) & (img[..., 1] < 70)).sum()  # noqa: E731
    assert red(lit) > 0 and red(day) == 0


def test_headlights_light_a_pedestrian_on_an_unlit_road(road):
    """At night without street lights, a pedestrian in the ego's low-beam cone is much brighter than the same
    pedestrian outside it, and than it would be with ambient light alone."""
    cam = Dashcam(road, episode(lighting="night_unlit"), 640, 360)
    in_cone = drawn(cam, pedestrian(EGO.x_m + 15.0, EGO.y_m, rgb=(200, 200, 200)))
    frame = luminance(cam.render(truth(pedestrian(EGO.x_m + 15.0, EGO.y_m, rgb=(200, 200, 200)))))
    aside = pedestrian(EGO.x_m + 15.0, EGO.y_m + 2 * LANE_M, rgb=(200, 200, 200))
    out_mask = drawn(cam, aside)
    out_frame = luminance(cam.render(truth(aside)))
    assert in_cone.sum() > 20 and out_mask.sum() > 5
    assert frame[in_cone].mean() > 2.0 * out_frame[out_mask].mean()
    assert frame[in_cone].mean() > 60.0


def test_detector_reports_pedestrians_and_cyclists(road):
    det = Detector(episode())
    found = det.detect(truth(pedestrian(EGO.x_m + 15.0, EGO.y_m), cyclist(EGO.x_m + 25.0, EGO.y_m + LANE_M)))
    assert {d.cls for d in found if d.actor_id} == {"pedestrian", "cyclist"}
    box = next(d.box_px for d in found if d.cls == "pedestrian")
    assert box[3] - box[1] > 2.0 * (box[2] - box[0])  # upright


@pytest.mark.slow
def test_obstruction_hides_the_child_until_it_steps_out():
    """CPNCO: rendering each step with and without the child, no pixel differs while it stands behind the parked
    car; it appears only after it has walked out, and well before the contact."""
    data = {"id": "cpnco", "fps": 20, "physics_hz": 60, "duration_s": 6.0,
            "road": {"kind": "highway", "lanes": 2, "lane_width_m": 3.5}, "ego": {"lane": 1, "speed_kmh": 40},
            "actors": [{"id": "child", "type": "pedestrian", "size": "child", "speed_kmh": 5,
                        "path": {"side": "near", "impact_pct": 50, "start_m": 3.6, "accel_ms2": 1.0, "delay_s": 0.5},
                        "obstruction": {"gap_m": 1.0, "lateral_m": 1.0}}],
            "expect": {"baseline": "collision"}}
    env, truths, ep = baseline_run(Scenario.model_validate(data), 0)
    cam = Dashcam(env.unwrapped.road, ep, 224, 224)
    start_y = truths[0].actor("child").y_m
    seen = []
    for t in truths:
        alone = dataclasses.replace(t, actors=tuple(a for a in t.actors if a.actor_id != "child"))
        diff = np.abs(cam.render(t).astype(int) - cam.render(alone).astype(int)).max(axis=2) > 0
        seen.append((t.time_s, start_y - t.actor("child").y_m, int(diff.sum())))
    hidden = [s for s in seen if s[2] == 0]
    visible = [s for s in seen if s[2] > 0]
    assert hidden and hidden[0][0] == 0.0 and visible
    first = visible[0]
    assert all(s[0] < first[0] for s in hidden)  # hidden, then visible for good
    assert first[1] > 0.3  # it has walked out from behind the car
    assert truths[-1].collision is not None and truths[-1].collision.time_s - first[0] > 0.5
    assert visible[-1][2] > 100
