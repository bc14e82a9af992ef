"""The detector sensor model: seeded noise, miss rate against distance, light and weather, occlusion, boxes that frame
the rendered actor, boxes-only output, false positives."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from camera_support import EGO, LANE_M, MAGENTA, baseline_run, episode, magenta, straight_road, truth, vehicle

from envs.camera import Dashcam
from envs.camera.detector import CLASSES, FALSE_POSITIVE_ID0, MAX_OBJECTS, Detection, Detector, DetectorConfig, det_array
from envs.suite import parse_suite

CFG = DetectorConfig()
# A 640×480 frame keeps a car at 110 m ~6 px wide, so boxes never fall under ``min_box_px``: every miss measured
# below is the model's miss draw, nothing else.
W, H = 640, 480
PITCH = math.radians(2.0)  # the default camera: 1.3 m high, 0.8 m ahead of the ego's centre, pitched down 2°


def rear_depth_m(centre_ahead_m: float, length_m: float = 4.5, height_m: float = 1.5) -> float:
    """Optical-axis depth of the nearest corner of a body straight ahead: its rear face's top edge
    (Z = cos(pitch)·dx − sin(pitch)·(z − 1.3), smallest at z = height)."""
    dx = centre_ahead_m - 0.8 - 0.5 * length_m
    return math.cos(PITCH) * dx - math.sin(PITCH) * (height_m - 1.3)


def expected_miss(depth_m: float, usable_m: float) -> float:
    """The documented model by hand: quadratic from ``clear_range_m`` (at most 0.9 of the usable range) to zero
    detection at the usable range, combined with the short-range ``miss_prob``."""
    near = min(CFG.clear_range_m, 0.9 * usable_m)
    far_miss = min(max((depth_m - near) / (usable_m - near), 0.0), 1.0) ** 2
    return 1.0 - (1.0 - CFG.miss_prob) * (1.0 - far_miss)


def miss_rate(actor, seeds: range, frames: int, **conditions) -> float:  # noqa: ANN001
    """Share of frames (over episodes ``seeds``) in which ``actor`` is not reported."""
    missed = 0
    for seed in seeds:
        det = Detector(episode(seed=seed, **conditions), W, H)
        for k in range(frames):
            missed += not any(d.actor_id == actor.actor_id for d in det.detect(truth(actor, step=k)))
    return missed / (len(seeds) * frames)


def binomial_tol(p: float, n: int) -> float:
    return 4.0 * math.sqrt(p * (1.0 - p) / n) + 2.0 / n


def small_traffic_suite():
    """A lead closing in the ego lane, a car in the next lane and a truck ahead of it: a few actors, all in view."""
    return parse_suite({
        "suite": "det",
        "defaults": {"duration_s": 3, "road": {"kind": "highway", "lanes": 3}, "ego": {"lane": 1, "speed_kmh": 72}},
        "scenarios": [{"id": "traffic", "family": "ccrm", "expect": {"baseline": "safe"}, "actors": [
            {"id": "lead", "lane": 1, "gap_m": 40, "speed_kmh": 60},
            {"id": "side", "lane": 2, "gap_m": 15, "speed_kmh": 70},
            {"id": "far", "lane": 0, "gap_m": 60, "speed_kmh": 80, "type": "truck"},
        ]}],
    }, "det.yaml")


def test_same_seed_gives_identical_detections_and_another_seed_other_noise():
    env, truths, ep = baseline_run(small_traffic_suite().scenarios[0], 0)
    env.close()
    runs = {}
    for seed in (ep.seed, ep.seed, ep.seed + 1):
        det = Detector(dataclasses.replace(ep, seed=seed), 224, 224)
        runs.setdefault(seed, []).append([det.detect(t) for t in truths])
    a, b = runs[ep.seed]
    (c,) = runs[ep.seed + 1]
    assert a == b  # every box, score and id of the rollout
    assert sum(len(frame) for frame in a) >= 2 * len(truths)  # the actors are seen: the comparison is not vacuous
    boxes = lambda run: [(d.actor_id, d.box_px) for frame in run for d in frame]  # noqa: E731
    assert boxes(a) != boxes(c)
    # the noise is real: reported boxes are not the noise-free projection
    noise_free = Detector(ep, 224, 224)
    first = next(d for d in a[0] if d.actor_id == "lead")
    assert first.box_px != noise_free.project(truths[0], truths[0].actor("lead"))[0]


@pytest.mark.slow
def test_miss_rate_grows_with_distance_as_configured():
    rates, expected = [], []
    for ahead in (20.0, 50.0, 70.0, 90.0, 110.0):
        car = vehicle("lead", EGO.x_m + ahead, EGO.y_m)
        depth = rear_depth_m(ahead)
        assert Detector(episode(), W, H).project(truth(car), car)[1] == pytest.approx(depth, abs=1e-9)
        assert CFG.miss_prob + CFG.distance_miss(depth, episode().conditions) * (1 - CFG.miss_prob) == \
            pytest.approx(expected_miss(depth, CFG.max_range_m), abs=1e-12)
        rates.append(miss_rate(car, range(10), 300))
        expected.append(expected_miss(depth, CFG.max_range_m))
    n = 10 * 300
    for got, want in zip(rates, expected):
        assert abs(got - want) <= binomial_tol(want, n), (rates, expected)
    assert all(far > near for near, far in zip(rates, rates[1:])), rates
    assert rates[0] == pytest.approx(CFG.miss_prob, abs=binomial_tol(CFG.miss_prob, n))  # short range: miss_prob


@pytest.mark.parametrize("conditions, usable_m", [
    ({"lighting": "dusk"}, 0.9 * 130.0),
    ({"lighting": "night_unlit"}, 0.7 * 130.0),
    ({"weather": "rain"}, 0.85 * 130.0),
    ({"weather": "fog"}, 0.6 * 130.0),
])
def test_darkness_and_weather_lower_the_detection_rate(conditions, usable_m):
    car = vehicle("lead", EGO.x_m + 80.0, EGO.y_m)
    depth = rear_depth_m(80.0)
    n = 6 * 250
    day = miss_rate(car, range(6), 250)
    worse = miss_rate(car, range(6), 250, **conditions)
    assert CFG.usable_range_m(episode(**conditions).conditions) == pytest.approx(usable_m)
    assert day == pytest.approx(expected_miss(depth, CFG.max_range_m), abs=binomial_tol(0.21, n))
    want = expected_miss(depth, usable_m)
    assert worse == pytest.approx(want, abs=binomial_tol(want, n))
    assert worse > day + 0.05


def test_car_hidden_behind_a_nearer_truck_is_not_reported():
    truck = vehicle("truck", EGO.x_m + 15.0, EGO.y_m, kind="truck", length_m=10.0, width_m=2.5, height_m=3.5)
    car = vehicle("car", EGO.x_m + 40.0, EGO.y_m)
    # the fixture: the car is wholly behind the truck in the rendered frame, its box inside the truck's
    cam = Dashcam(straight_road(), episode(), 224, 224)
    assert np.array_equal(cam.render(truth(truck)), cam.render(truth(truck, car)))
    det = Detector(episode(), 224, 224)
    (tx1, ty1, tx2, ty2), _ = det.project(truth(truck, car), truck)
    (cx1, cy1, cx2, cy2), _ = det.project(truth(truck, car), car)
    assert tx1 < cx1 and cx2 < tx2 and ty1 < cy1 and cy2 < ty2
    seen = {"truck": 0, "car": 0}
    for k in range(200):
        for d in det.detect(truth(truck, car, step=k)):
            if d.actor_id is not None:
                seen[d.actor_id] += 1
    assert seen["car"] == 0
    assert seen["truck"] >= 190
    alone = Detector(episode(), 224, 224)  # the same car in plain view is reported
    assert sum(any(d.actor_id == "car" for d in alone.detect(truth(car, step=k))) for k in range(200)) >= 190


@pytest.mark.parametrize("kind, size", [("car", (4.5, 1.8, 1.5)), ("truck", (10.0, 2.5, 3.5)),
                                        ("obstacle", (1.0, 1.8, 2.0))])
def test_noise_free_box_frames_the_rendered_actor(kind, size):
    length, width, height = size
    cam = Dashcam(straight_road(), episode(), 224, 224)
    det = Detector(episode(), 224, 224, DetectorConfig(min_box_px=0.0))
    empty = cam.render(truth()).astype(int)
    for ahead in (8.0, 12.0, 25.0):
        for lateral in (-LANE_M, 0.0, LANE_M, 2 * LANE_M):  # the last one leaves the frame on the right
            actor = vehicle("a", EGO.x_m + ahead, EGO.y_m + lateral, kind=kind, rgb=MAGENTA, length_m=length,
                            width_m=width, height_m=height)
            frame = cam.render(truth(actor))
            box, _ = det.project(truth(actor), actor)
            # the ground shadow reaches 15 cm beyond the body: the one drawn part that is not the actor
            shadow = dataclasses.replace(actor, length_m=length + 0.3, width_m=width + 0.3, height_m=0.0)
            shadow_box, _ = det.project(truth(shadow), shadow)
            rows, cols = np.nonzero(np.abs(frame.astype(int) - empty).sum(axis=2) > 0)
            inside = lambda b, tol, rows=rows, cols=cols: ((cols >= b[0] - tol) & (cols <= b[2] + tol)  # noqa: E731
                                                         & (rows >= b[1] - tol) & (rows <= b[3] + tol))
            assert rows.size > 20
            assert (inside(box, 1.0) | inside(shadow_box, 1.0)).all(), (kind, ahead, lateral)
            # the painted body lies in the box and spans it: the box is tight, not merely containing
            body_rows, body_cols = np.nonzero(magenta(frame))
            assert body_rows.size > 0
            assert body_cols.min() >= box[0] - 0.5 and body_cols.max() <= box[2] + 0.5
            assert body_rows.min() >= box[1] - 0.5 and body_rows.max() <= box[3] + 0.5
            assert body_cols.max() - body_cols.min() + 1 >= 0.9 * (box[2] - box[0] + 1), (kind, ahead, lateral)


def test_output_is_boxes_only_in_dads_det_layout():
    assert [f.name for f in dataclasses.fields(Detection)] == ["track_id", "cls", "score", "box_px", "actor_id"]
    lead = vehicle("lead", EGO.x_m + 20.0, EGO.y_m)
    truck = vehicle("truck", EGO.x_m + 30.0, EGO.y_m + LANE_M, kind="truck", length_m=10.0, width_m=2.5,
                    height_m=3.5)
    dets = Detector(episode(), 224, 224, DetectorConfig(miss_prob=0.0)).detect(truth(lead, truck))
    assert {d.actor_id for d in dets} >= {"lead", "truck"}
    assert [d.width_px * d.height_px for d in dets] == sorted((d.width_px * d.height_px for d in dets), reverse=True)
    arr = det_array(dets)
    assert arr.shape == (MAX_OBJECTS, 6) and arr.dtype == np.float32
    for row, d in zip(arr, dets):
        np.testing.assert_allclose(row, (*d.box_px, d.score, CLASSES.index(d.cls) + 1), rtol=1e-6)
        assert 0.0 < d.score <= 1.0 and 0 <= d.box_px[0] < d.box_px[2] <= 223 and 0 <= d.box_px[1] < d.box_px[3]
    assert not arr[len(dets):].any()  # empty slots are zero rows
    assert {int(r[5]) for r in arr[: len(dets)]} >= {CLASSES.index("car") + 1, CLASSES.index("truck") + 1}


@pytest.mark.parametrize("rate, frames", [(CFG.false_positive_rate, 6000), (0.5, 2000)])
def test_false_positives_come_at_the_configured_rate_near_the_horizon(rate, frames):
    det = Detector(episode(seed=3), 224, 224, DetectorConfig(false_positive_rate=rate))
    horizon = det.camera.horizon_row
    ids: list[int] = []
    box_frames = 0
    for k in range(frames):
        for d in det.detect(truth(step=k)):  # an empty road: every box is a false positive
            assert d.actor_id is None and d.track_id >= FALSE_POSITIVE_ID0 and d.cls == "car"
            assert horizon - 1e-9 <= d.box_px[3] <= horizon + 0.2 * 224 + 1e-9
            box_frames += 1
            if d.track_id not in ids:
                ids.append(d.track_id)
    expected = rate * frames  # Poisson starts
    assert abs(len(ids) - expected) <= 4.0 * math.sqrt(expected)
    assert sorted(ids) == list(range(FALSE_POSITIVE_ID0, FALSE_POSITIVE_ID0 + len(ids)))  # a new id per spurious box
    assert box_frames / len(ids) == pytest.approx(CFG.false_positive_frames, rel=0.25)  # each lives a few frames
    # on a road with a real car, the car keeps its small id and the false positives keep theirs
    car = vehicle("lead", EGO.x_m + 20.0, EGO.y_m)
    mixed = Detector(episode(seed=3), 224, 224, DetectorConfig(false_positive_rate=rate, miss_prob=0.0))
    for k in range(50):
        for d in mixed.detect(truth(car, step=k)):
            assert (d.track_id == 1) == (d.actor_id == "lead")
