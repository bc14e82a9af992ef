"""Driver cues and conditions: brake lights, blinking indicators, night, fog, rain, snow, noise, blur, determinism."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from camera_support import EGO, LANE_M, episode, luminance, magenta, straight_road, truth, vehicle

from envs.camera import BLINK_HZ, CameraConfig, Dashcam, blink_on
from envs.errors import InputError


@pytest.fixture(scope="module")
def road():
    return straight_road()


def _brake_red(img: np.ndarray) -> np.ndarray:
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r > 200) & (g < 90) & (b < 90)


def _amber(img: np.ndarray) -> np.ndarray:
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r > 200) & (g > 120) & (g < 200) & (b < 70)


def test_braking_lead_shows_red_brake_lights_on_its_rear(road):
    cam = Dashcam(road, episode(), 224, 224)
    lead = vehicle("lead", EGO.x_m + 18.0, EGO.y_m)
    cruising = cam.render(truth(lead))
    braking = cam.render(truth(vehicle("lead", EGO.x_m + 18.0, EGO.y_m, brake_light=True)))
    assert _brake_red(cruising).sum() == 0
    lit = _brake_red(braking)
    assert lit.sum() >= 6
    rows, cols = np.nonzero(lit)
    # on the lead's rear face: within its projected width around the image centre, below the horizon
    half_width_px = 112.0 * 0.9 / (18.0 - 2.25 - 0.8)
    assert np.abs(cols - 111.5).max() <= half_width_px + 1
    assert rows.min() > 100


def test_blink_rate_is_1_5_hz_with_half_duty():
    times = np.arange(0, 60) / 30.0  # 2 s at 30 fps
    states = [blink_on(t) for t in times]
    assert states[:10] == [True] * 10 and states[10:20] == [False] * 10  # 1/3 s lit, 1/3 s dark
    assert sum(states) == 30 and BLINK_HZ == 1.5


@pytest.mark.parametrize(
    "indicator, left, right", [("left", True, False), ("right", False, True), ("hazard", True, True)]
)
def test_indicators_alternate_between_frames_at_the_blink_rate(road, indicator, left, right):
    cam = Dashcam(road, episode(), 224, 224)
    fps = 15
    lit_left, lit_right = [], []
    for step in range(20):
        t = step / fps
        car = vehicle("car", EGO.x_m + 12.0, EGO.y_m, indicator=indicator)
        amber = _amber(cam.render(truth(car, time_s=t, step=step)))
        lit_left.append(bool(amber[:, :112].any()))
        lit_right.append(bool(amber[:, 112:].any()))
    expected = [blink_on(step / fps) for step in range(20)]
    assert expected[:5] == [True] * 5 and expected[5:10] == [False] * 5  # 10 frames per period at 15 fps
    assert lit_left == [e and left for e in expected]
    assert lit_right == [e and right for e in expected]


def test_night_is_darker_than_dusk_is_darker_than_day(road):
    scene = truth(vehicle("lead", EGO.x_m + 20.0, EGO.y_m))
    means = {light: luminance(Dashcam(road, episode(lighting=light), 160, 120).render(scene)).mean()
             for light in ("day", "dusk", "night_lit", "night_unlit")}
    assert means["day"] > means["dusk"] > means["night_lit"] > means["night_unlit"]
    assert means["night_unlit"] < 0.25 * means["day"]


def test_night_shows_tail_lights_and_the_ego_headlight_cone(road):
    night = Dashcam(road, episode(lighting="night_unlit"), 224, 224)
    frame = night.render(truth(vehicle("lead", EGO.x_m + 25.0, EGO.y_m)))
    r, g = frame[..., 0].astype(int), frame[..., 1].astype(int)
    assert ((r > 150) & (g < 60)).sum() > 0  # tail lights lit though not braking
    road_rows = luminance(frame[130:170, :])  # the road 4-10 m ahead
    assert road_rows[:, 100:124].mean() > 3 * road_rows[:, :20].mean()  # lit in the cone, dark outside


def _contrast(frame: np.ndarray, mask: np.ndarray, haze: tuple) -> float:
    return float(np.abs(frame[mask].astype(float) - np.array(haze)).mean())


def test_fog_lowers_contrast_with_distance(road):
    fog = Dashcam(road, episode(weather="fog"), 224, 224)
    clear = Dashcam(road, episode(), 224, 224)
    ratios = {}
    for name, cam in (("fog", fog), ("clear", clear)):
        haze = cam.look.sky_horizon
        values = []
        for d in (12.0, 60.0):
            box = vehicle("box", EGO.x_m + d, EGO.y_m, kind="obstacle", rgb=(230, 30, 230), length_m=1.0, height_m=2.0)
            frame = cam.render(truth(box))
            mask = magenta(clear.render(truth(box)))  # where the box is (its unhazed colour)
            values.append(_contrast(frame, mask, haze))
        ratios[name] = values[1] / values[0]
    assert ratios["clear"] == pytest.approx(1.0, abs=0.1)
    assert ratios["fog"] < 0.6


def test_every_condition_gives_a_lit_varied_frame_and_rain_snow_differ_from_clear():
    road = straight_road(length_m=250.0)
    scene = truth(vehicle("lead", EGO.x_m + 20.0, EGO.y_m), vehicle("side", EGO.x_m + 35.0, EGO.y_m + LANE_M))
    frames = {}
    for weather, lighting, surface in itertools.product(("clear", "rain", "fog", "snow"),
                                                        ("day", "dusk", "night_lit", "night_unlit"),
                                                        ("dry", "wet", "snow", "ice")):
        frame = Dashcam(road, episode(weather, lighting, surface), 96, 64).render(scene)
        assert frame.dtype == np.uint8 and frame.shape == (64, 96, 3)
        assert frame.max() > 40 and frame.std() > 3, (weather, lighting, surface)
        frames[weather, lighting, surface] = frame
    clear = frames["clear", "day", "dry"].astype(int)
    for weather in ("rain", "snow"):
        assert np.abs(frames[weather, "day", "dry"].astype(int) - clear).mean() > 5
    wet = frames["clear", "day", "wet"].astype(int)
    assert luminance(wet[40:]).mean() < luminance(clear[40:]).mean()  # darker wet asphalt


def test_same_inputs_give_identical_bytes_and_seed_drives_noise(road):
    config = CameraConfig(noise_std=6.0)
    scene = truth(vehicle("lead", EGO.x_m + 20.0, EGO.y_m), step=3)
    a = Dashcam(road, episode(weather="rain", seed=5), 128, 96, config=config).render(scene)
    b = Dashcam(road, episode(weather="rain", seed=5), 128, 96, config=config).render(scene)
    c = Dashcam(road, episode(weather="rain", seed=6), 128, 96, config=config).render(scene)
    assert a.tobytes() == b.tobytes()
    assert a.tobytes() != c.tobytes()
    clean = Dashcam(road, episode(weather="rain", seed=5), 128, 96).render(scene).astype(float)
    assert np.std(a - clean) == pytest.approx(6.0, rel=0.25)


def test_motion_blur_blends_the_previous_frame(road):
    blur = Dashcam(road, episode(), 96, 64, config=CameraConfig(motion_blur=0.5))
    sharp = Dashcam(road, episode(), 96, 64)
    t0 = truth(vehicle("lead", EGO.x_m + 10.0, EGO.y_m), step=0)
    t1 = truth(vehicle("lead", EGO.x_m + 10.0, EGO.y_m - 2.0), step=1)
    assert np.array_equal(blur.render(t0), sharp.render(t0))
    expected = 0.5 * sharp.render(t1).astype(float) + 0.5 * sharp.render(t0).astype(float)
    assert np.abs(blur.render(t1).astype(float) - expected).max() <= 1.0


def test_bad_camera_block_names_the_field(road):
    with pytest.raises(InputError) as err:
        Dashcam(road, episode(camera={"fov_deg": 400}))
    assert "camera.fov_deg" in str(err.value)
    with pytest.raises(InputError):
        Dashcam(road, episode(camera={"zoom": 2}))
