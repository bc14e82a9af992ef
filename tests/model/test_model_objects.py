"""Object inputs: crops of detected boxes show what the box frames (a lit brake light), box geometry over time
(looming = inverse time to contact, lateral drift), slot layout and sensor slot scaling."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import torch
from camera_support import baseline_run

from envs.camera import Dashcam
from envs.camera.detector import CLASSES, Detector
from envs.suite import parse_suite
from model.objects import (
    CROP_PX,
    GEOMETRY_DIM,
    GEOMETRY_FIELDS,
    MIRROR_NEGATE,
    MIRROR_SWAP,
    SENSOR_DIM,
    SPANS,
    BoxTracks,
    clip_geometry,
    crop_objects,
    mirror_slots,
    object_features,
    pad_slots,
    sensor_features,
    with_ego,
)

torch.set_num_threads(1)  # per-crop tiny convolutions: threads only add contention
COL = {name: i for i, name in enumerate(GEOMETRY_FIELDS)}


def _brake_red(img: np.ndarray) -> np.ndarray:
    """Saturated lamp red (as in test_camera_cues)."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r > 200) & (g < 90) & (b < 90)


def braking_lead_suite():
    """A grey lead 15 m ahead at the ego's speed that brakes hard at t = 1 s."""
    return parse_suite({
        "suite": "crops",
        "defaults": {"duration_s": 2, "road": {"kind": "highway", "lanes": 3}, "ego": {"lane": 1, "speed_kmh": 54}},
        "scenarios": [{"id": "brake", "family": "ccrb", "expect": {"baseline": "collision"}, "actors": [
            {"id": "lead", "lane": 1, "gap_m": 15, "speed_kmh": 54, "color_rgb": [150, 150, 150],
             "events": [{"when": {"time_s": 1.0}, "do": {"brake": {"decel_ms2": 6.0}}}]}]}],
    }, "crops.yaml")


def test_crop_of_a_braking_leads_box_shows_its_lit_brake_lights():
    env, truths, ep = baseline_run(braking_lead_suite().scenarios[0], 0)
    try:
        cam = Dashcam(env.unwrapped.road, ep, 224, 224)
        det = Detector(ep, 224, 224)
        lit, dark = [], []
        for tr in truths:
            frame = cam.render(tr)
            boxes = [d.box_px for d in det.detect(tr) if d.actor_id == "lead"]
            if not boxes:
                continue
            crop = crop_objects(frame, np.array(boxes))[0]
            assert crop.shape == (CROP_PX, CROP_PX, 3) and crop.dtype == np.uint8
            red = _brake_red(crop)
            # the two rear clusters: one in each half of the crop
            (lit if tr.actor("lead").brake_light else dark).append((red[:, :16].sum(), red[:, 16:].sum()))
    finally:
        env.close()
    assert len(dark) >= 15 and len(lit) >= 15
    assert all(left == 0 and right == 0 for left, right in dark)  # a cruising lead shows no lit lamp red
    assert all(left >= 3 and right >= 3 for left, right in lit), lit
    assert np.mean([sum(x) for x in lit]) >= 20


def test_crop_resamples_the_grown_box():
    frame = np.zeros((100, 200, 3), np.uint8)
    frame[40:60, 50:90] = (255, 0, 0)  # a red 40×20 block
    frame[:, 150:] = (0, 0, 255)
    crops = crop_objects(frame, np.array([(50.0, 40.0, 89.0, 59.0), (150.0, 0.0, 199.0, 99.0)]))
    assert crops.shape == (2, CROP_PX, CROP_PX, 3)
    inner = crops[0, 6:-6, 6:-6]
    assert (inner[..., 0] == 255).all() and (inner[..., 1:] == 0).all()  # the block fills the crop's middle
    assert (crops[0, :2, :, 0] == 0).all() and (crops[0, -2:, :, 0] == 0).all()  # margin: the dark above and below
    # grown by 15 % + 0.5 px each side (8 dark columns on the left), clipped at the frame's right edge
    assert (crops[1, ..., 2] > 0).mean() == pytest.approx(50 / 58, abs=0.04)


def _box_row(cx: float, h: float, aspect: float = 1.2, score: float = 0.9, cls: str = "car") -> np.ndarray:
    w = aspect * h
    return np.array((cx - w / 2, 240.0 - h / 2, cx + w / 2, 240.0 + h / 2, score, CLASSES.index(cls) + 1),
                    dtype=np.float32)


def test_looming_is_the_inverse_time_to_contact_of_a_closing_body():
    fps, focal, height_m, d0, v = 20.0, 320.0, 1.5, 40.0, 10.0
    tracks = BoxTracks(640, 480, fps)
    depth = lambda n: d0 - v * n / fps  # noqa: E731
    rows = []
    for n in range(60):  # 40 m → 10.5 m
        det = np.stack([_box_row(320.0, focal * height_m / depth(n)), np.zeros(6, np.float32)])
        rows.append(tracks.update(det, np.array([7, 0])))
    rows = np.stack(rows)
    assert rows.shape == (60, 2, GEOMETRY_DIM) and not rows[:, 1].any()  # the empty slot stays a zero row
    assert rows[0, 0, COL["looming_10"]] == 0.0 and rows[0, 0, COL["age"]] == 0.0
    for n in range(max(SPANS), 60):
        for span in SPANS:
            frames = np.arange(n - span, n + 1)
            log_h = -np.log(depth(frames))  # log h = log(f H) - log d: the least-squares slope of its samples
            exact = np.polyfit(frames / fps, log_h, 1)[0]
            assert rows[n, 0, COL[f"looming_{span}"]] == pytest.approx(exact, rel=1e-4, abs=1e-4)
            ttc_mid = (depth(n) + 0.5 * v * span / fps) / v  # the inverse time to contact at the span's middle
            if ttc_mid > 2.0:
                assert rows[n, 0, COL[f"looming_{span}"]] == pytest.approx(1.0 / ttc_mid, rel=0.03)
        assert rows[n, 0, COL["drift_10"]] == pytest.approx(0.0, abs=1e-6)
    assert rows[-1, 0, COL["looming_10"]] > 2.5 * rows[15, 0, COL["looming_10"]]  # grows as contact nears
    assert rows[10, 0, COL["age"]] == pytest.approx(0.5)  # seconds since first sight
    assert rows[30, 0, COL["age"]] == pytest.approx(1.0)  # capped at 1 s (longer than the kept history)
    n = 30
    h = focal * height_m / depth(n)
    assert rows[n, 0, COL["height"]] == pytest.approx(h / 480, rel=1e-5)
    assert rows[n, 0, COL["log_height"]] == pytest.approx(math.log(h) / 5.0, rel=1e-5)
    assert rows[n, 0, COL["score"]] == pytest.approx(0.9) and rows[n, 0, COL["class_car"]] == 1.0


def test_lateral_drift_has_the_sign_and_speed_of_the_box():
    fps, width = 20.0, 640
    rows = []
    tracks = BoxTracks(width, 480, fps)
    for n in range(20):  # one box moving right 2 px per frame, another moving left 3 px per frame
        det = np.stack([_box_row(200.0 + 2.0 * n, 30.0), _box_row(500.0 - 3.0 * n, 30.0, cls="truck")])
        rows.append(tracks.update(det, np.array([1, 2])))
    last = rows[-1]
    for span in SPANS:
        assert last[0, COL[f"drift_{span}"]] == pytest.approx(2.0 * fps / width, rel=1e-4)
        assert last[1, COL[f"drift_{span}"]] == pytest.approx(-3.0 * fps / width, rel=1e-4)
        assert last[0, COL[f"looming_{span}"]] == pytest.approx(0.0, abs=1e-5)
    assert last[0, COL["centre_x"]] == pytest.approx(2 * (238.0 / width) - 1)
    assert last[1, COL["class_truck"]] == 1.0
    # tracker ids keep histories apart: swapping slots does not mix the two boxes' motion
    swapped = tracks.update(np.stack([_box_row(500.0 - 60.0, 30.0), _box_row(240.0, 30.0)]), np.array([2, 1]))
    assert swapped[0, COL["drift_10"]] < 0 < swapped[1, COL["drift_10"]]
    # the clip form equals frame-by-frame updates
    det = np.stack([np.stack([_box_row(200.0 + 2.0 * n, 30.0), np.zeros(6, np.float32)]) for n in range(12)])
    ids = np.tile(np.array([4, 0]), (12, 1))
    by_frame = BoxTracks(width, 480, fps)
    np.testing.assert_array_equal(clip_geometry(det, ids, width, 480, fps),
                                  np.stack([by_frame.update(d, t) for d, t in zip(det, ids)]))


def test_slot_rows_pad_and_zero_empty_slots():
    geo = np.zeros((3, GEOMETRY_DIM), np.float32)
    geo[:2, 0] = 1.0
    app = np.ones((3, 4), np.float32)
    rows = object_features(geo, app)
    assert rows.shape == (3, GEOMETRY_DIM + 4) and (rows[:2, GEOMETRY_DIM:] == 1).all() and not rows[2].any()
    padded = pad_slots(rows, GEOMETRY_DIM + 4)
    assert padded.shape == (19, GEOMETRY_DIM + 4) and not padded[3:].any()
    np.testing.assert_array_equal(padded[:3], rows)


def test_sensor_slots_scale_the_readings_by_hand():
    states = np.array([(25.0, -1.5, -4.0, 0.6, 1.0, 0.0, 1.0), (0.0,) * 7], np.float32)
    det = np.array([(1, 2, 3, 4, 0.8, CLASSES.index("truck") + 1), (0,) * 6], np.float32)
    rows = sensor_features(states, det)
    assert rows.shape == (2, SENSOR_DIM)
    np.testing.assert_allclose(rows[0, :8], (1.0, 0.5, -0.3, -0.4, 0.2, 1.0, 0.0, 1.0), rtol=1e-6)
    assert rows[0, 8 + CLASSES.index("truck")] == 1.0 and rows[0, 8:].sum() == 1.0
    assert not rows[1].any()


def test_ego_columns_join_filled_slots_only_by_hand():
    slots = np.zeros((2, 3, 4), np.float32)  # T=2 frames, K=3 slots
    slots[0, 0, 0] = slots[1, :2, 0] = 1.0
    ego = np.array([(15.0, -2.5), (12.0, 0.0)], np.float32)  # speed [m/s], acceleration [m/s²]
    out = with_ego(slots, ego)
    assert out.shape == (2, 3, 6)
    np.testing.assert_array_equal(out[..., :4], slots)
    np.testing.assert_allclose(out[0, 0, 4:], (0.5, -0.5))  # 15/30, -2.5/5
    np.testing.assert_allclose(out[1, :2, 4:], [(0.4, 0.0)] * 2)
    assert not out[0, 1:, 4:].any() and not out[1, 2, 4:].any()
    one = with_ego(slots[0], ego[0])  # one frame's K×F rows, as the closed loop feeds them
    np.testing.assert_array_equal(one, out[0])


def test_mirror_slots_are_the_slots_of_the_mirrored_readings():
    """The mirror image of a scene, built independently from its readings: a car 20 m ahead, 1.5 m to the left and
    drifting left at 0.6 m/s with its left indicator on, mirrored, is 1.5 m to the right drifting right with its
    right indicator on; range, range rate, brake light, class and the ego's state stay. Twice is the identity, empty
    slots stay zero, numpy and torch agree."""
    from envs.sensors import STATE_FIELDS

    reading = (20.0, 1.5, -4.0, 0.6, 1.0, 1.0, 0.0)
    mirrored = (20.0, -1.5, -4.0, -0.6, 1.0, 0.0, 1.0)
    det = np.array([(1, 2, 3, 4, 0.9, CLASSES.index("car") + 1), (0,) * 6], np.float32)
    ego = np.array((14.0, -1.0), np.float32)
    rows = with_ego(sensor_features(np.array([reading, (0.0,) * 7], np.float32), det), ego)
    want = with_ego(sensor_features(np.array([mirrored, (0.0,) * 7], np.float32), det), ego)
    got = mirror_slots(rows)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(mirror_slots(got), rows)
    assert not got[1].any()
    np.testing.assert_array_equal(rows, with_ego(sensor_features(np.array([reading, (0.0,) * 7], np.float32), det),
                                                 ego))  # the input is not modified
    np.testing.assert_array_equal(mirror_slots(torch.from_numpy(rows)).numpy(), want)
    # the columns follow the sensor's field order (present first)
    assert [STATE_FIELDS[c - 1] for c in MIRROR_NEGATE] == ["lateral_m", "lateral_speed_ms"]
    assert [STATE_FIELDS[c - 1] for c in MIRROR_SWAP] == ["indicator_left", "indicator_right"]


def test_kinematic_features_by_hand():
    """Closed-form values on readings built through :func:`sensor_features`:
    - a car 20 m ahead, +1 m lateral, closing at 5 m/s and drifting at −0.5 m/s: inverse TTC 5/20 = 0.25 /s, contact
      in 4 s at 1 − 0.5·4 = −1 m lateral, 5²/(2·20) = 0.625 m/s² to stop the closing;
    - a car pulling away at 3 m/s from 10 m, −2 m lateral and not drifting: nothing closing, lateral extrapolated to
      the horizon (−2 m, it does not drift), no deceleration needed;
    - a car 0.5 m ahead closing at 10 m/s: the range is floored at 1 m and every column clipped (10 /s → 4, 50 m/s²
      → 20);
    - an empty slot: zeros.
    The mirror image negates the lateral column only, and the ego columns after the slot do not matter."""
    from model.objects import KINEMATIC_FIELDS, KINEMATIC_HORIZON_S, KINEMATIC_SCALE, kinematic_features

    readings = np.array([(20.0, 1.0, -5.0, -0.5, 0, 0, 0), (10.0, -2.0, 3.0, 0.0, 1, 0, 0),
                         (0.5, 0.0, -10.0, 0.0, 0, 0, 0), (0.0,) * 7], np.float32)
    det = np.array([(1, 2, 3, 4, 0.9, CLASSES.index("car") + 1)] * 3 + [(0,) * 6], np.float32)
    rows = torch.from_numpy(with_ego(sensor_features(readings, det), np.array((20.0, 0.0), np.float32)))
    got = kinematic_features(rows).numpy() * np.array(KINEMATIC_SCALE, np.float32)
    want = np.array([(0.25, -1.0, 0.625), (0.0, -2.0, 0.0), (4.0, 0.0, 20.0), (0.0, 0.0, 0.0)], np.float32)
    assert KINEMATIC_FIELDS == ("inverse_ttc", "lateral_at_contact", "required_decel") and KINEMATIC_HORIZON_S == 6.0
    np.testing.assert_allclose(got, want, atol=1e-5)
    mirrored = kinematic_features(mirror_slots(rows)).numpy()
    np.testing.assert_allclose(mirrored, kinematic_features(rows).numpy() * np.array((1, -1, 1), np.float32),
                               atol=1e-6)
    np.testing.assert_array_equal(kinematic_features(rows[:, :SENSOR_DIM]).numpy(), kinematic_features(rows).numpy())


def ccrs_suite():
    """The ego (54 km/h) closing on a stopped car 60 m ahead: contact at t = 4 s, 112×112 camera."""
    return parse_suite({
        "suite": "loop-objects",
        "defaults": {"duration_s": 5, "road": {"kind": "highway", "lanes": 3}, "ego": {"lane": 1, "speed_kmh": 54},
                     "camera": {"width": 112, "height": 112}},
        "scenarios": [{"id": "hit", "family": "ccrs", "expect": {"baseline": "collision"},
                       "actors": [{"id": "t", "lane": 1, "gap_m": 60, "speed_kmh": 0}]}],
    }, "loop-objects.yaml")


class _Recorder:
    """Stands in for the model's ``step_probability`` (what the anticipator calls each frame): keeps the object
    slots the anticipator hands it."""

    def __init__(self, model) -> None:  # noqa: ANN001
        self.model, self.slots = model, []

    def __call__(self, feature, objects):  # noqa: ANN001, ANN204
        self.slots.append(objects.numpy().copy())
        return self.model.__class__.step_probability(self.model, feature, objects)


def _pixel_anticipator(fps: float):
    from model.dual_branch import DualBranchConfig, DualBranchModel
    from model.encoders.crop import CROP_DIM, CropEncoder
    from model.learned import LearnedAnticipator

    torch.manual_seed(0)
    cfg = DualBranchConfig(input_dim=0, hidden_dim=16, num_heads=2, window=4, text_dim=8,
                           object_dim=GEOMETRY_DIM + CROP_DIM)
    model = DualBranchModel(cfg, torch.randn(2, 8))
    ant = LearnedAnticipator(model, None, fps, "model:test", "pixel", CropEncoder(seed=3))
    recorder = _Recorder(ant.model)
    ant.model.step_probability = recorder
    return ant, recorder


def test_closed_loop_object_slots_equal_the_training_clips():
    from model.encoders.crop import CropEncoder
    from model.pretrain import clip_object_slots
    from testbed.clips import ClipJob, ClipSpec, make_clip

    sc = ccrs_suite().scenarios[0]
    clip = make_clip(ClipJob(0, sc, 4), ClipSpec(fps=20, frames=100, align="dad", size=32))
    ant, rec = _pixel_anticipator(20.0)
    _assert_streamed_slots_equal_the_clip(ant, rec, sc, clip, clip_object_slots(clip, CropEncoder(seed=3)), 1e-5)


def _assert_streamed_slots_equal_the_clip(ant, rec, sc, clip, expected, rtol):  # noqa: ANN001
    """Stream the seed-4 baseline rollout of ``sc`` through ``ant`` (frames from the scenario's dashcam, as the
    runner renders them) and compare the slots it handed the model with ``expected``, the clip's offline slots,
    from 1 s in (age capped, motion history of real frames only) up to contact."""
    meta = json.loads(str(clip["meta"]))
    env, truths, ep = baseline_run(sc, 4)
    try:
        cam = Dashcam(env.unwrapped.road, ep)  # as the runner: the scenario's camera block
        ant.reset(ep)
        for truth in truths:
            ant.step(cam.render(truth), truth)
    finally:
        env.close()
    toa, contact = int(clip["toa"]), int(meta["contact_step"])
    assert meta["steps"][0] == 0 and toa == 90 and meta["padded_start"] == toa - contact
    compared = 0
    for k in range(len(expected)):
        step = k - (toa - contact)  # clip frame k shows this step (its first frames repeat step 0)
        if step < 20 or step > contact:
            continue
        got = rec.slots[step]  # the filled slots (the model's pooling ignores empty ones, so they are not fed)
        assert got.shape[1] == expected.shape[-1] and not expected[k][len(got):].any(), f"step {step}: slot dropped"
        np.testing.assert_allclose(got, expected[k][: len(got)], rtol=rtol, atol=1e-5, err_msg=f"step {step}")
        compared += expected[k][:, 0].sum() > 0
    assert compared >= 30  # frames with the target detected


def test_decimated_closed_loop_measures_looming_per_second():
    from envs.camera.detector import DetectorConfig

    sc = ccrs_suite().scenarios[0]
    env, truths, ep = baseline_run(sc, 4)
    try:
        cam = Dashcam(env.unwrapped.road, ep)
        ant, rec = _pixel_anticipator(10.0)  # a 10 Hz model on a 20 Hz scenario: every other step
        ant.reset(ep)
        ant.detector = Detector(ep, config=DetectorConfig(miss_prob=0.0, jitter_frac=0.0, jitter_px=0.0,
                                                          false_positive_rate=0.0))
        seen = truths[::2]
        for truth in seen:
            ant.step(cam.render(truth), truth)
    finally:
        env.close()
    checked = 0
    for n in range(10, len(seen)):
        a, b = seen[n - 10], seen[n]  # 10 model frames = 1 s at 10 Hz
        rear = lambda tr: tr.actor("t").x_m - 0.5 * tr.actor("t").length_m - tr.ego.x_m - 0.8  # noqa: E731
        if not (10.0 < rear(b) < 30.0) or b.collided:
            continue
        looming = rec.slots[n][0, COL["looming_10"]]  # the target is the only (so the largest) box
        assert looming == pytest.approx(math.log(rear(a) / rear(b)) / 1.0, rel=0.15), n
        checked += 1
    assert checked >= 5


def test_sensor_checkpoint_with_ego_and_a_look_ahead_readout_runs_as_trained(tmp_path):
    """A ``sensor`` checkpoint trained with the ego's state gets it appended to every filled slot, and a stored
    look-ahead read-out is what its warnings read (an unknown one is one InputError line)."""
    from envs.errors import InputError
    from model.checkpoint import save_checkpoint
    from model.dual_branch import DualBranchConfig, DualBranchModel
    from model.learned import LearnedAnticipator
    from model.registry import make_anticipator

    torch.manual_seed(0)
    cfg = DualBranchConfig(input_dim=0, hidden_dim=16, num_heads=2, window=4, text_dim=8,
                           object_dim=SENSOR_DIM + 2, aux_dim=3)
    model = DualBranchModel(cfg, torch.randn(2, 8)).eval()
    meta = {"encoder": {"name": None, "dim": 0}, "fps": 20, "text_bank": {"hash": "h"}, "readout": "within_2s",
            "objects": {"kind": "sensor", "ego": True, "dim": SENSOR_DIM + 2, "slots": 19}}
    path = save_checkpoint(tmp_path / "ego", model, meta)
    ant = LearnedAnticipator.from_checkpoint(path)
    assert (ant.ego, ant.readout, ant.needs_frames) == (True, "within_2s", False)
    rec = _Recorder(ant.model)
    ant.model.step_probability = rec
    env, truths, ep = baseline_run(ccrs_suite().scenarios[0], 4)
    env.close()
    ant.reset(ep)
    probs = [ant.step(None, tr) for tr in truths]
    seen = [k for k, s in enumerate(rec.slots) if s[0, 0] > 0]
    assert len(seen) > 20
    for k in seen:
        ego = truths[k].ego
        np.testing.assert_allclose(rec.slots[k][:, -2:], [(ego.speed_ms / 30.0, ego.accel_ms2 / 5.0)] *
                                   len(rec.slots[k]), rtol=1e-6)
    assert probs[-1] == pytest.approx(ant.model.readout_probability("within_2s"))
    assert make_anticipator(f"model:{path},readout=accident").readout == "accident"
    with pytest.raises(InputError, match="unknown read-out 'within_9s'"):
        LearnedAnticipator.from_checkpoint(path, readout="within_9s")


def _state_estimator(seed: int = 5):
    """A seeded, untrained state estimator with non-trivial standardisation (its numbers only need to be the same
    offline and online)."""
    from model.encoders.state import STATE_IN, StateEstimator, StateNet

    torch.manual_seed(seed)
    net = StateNet(hidden=32)
    net.mean.copy_(torch.randn(STATE_IN) * 0.1)
    net.std.copy_(torch.rand(STATE_IN) + 0.5)
    return StateEstimator(net=net)


def test_closed_loop_state_estimates_equal_the_training_clips():
    """``estimated`` slots online — detector, box tracks, crops, crop encoder, then the state estimator with the
    ego's speed and acceleration — equal the offline pipeline's on the clip of the same rollout
    (:func:`model.pretrain.clip_object_slots` then :meth:`StateEstimator.slots` with the clip's ``ego``)."""
    from model.dual_branch import DualBranchConfig, DualBranchModel
    from model.encoders.crop import CropEncoder
    from model.learned import LearnedAnticipator
    from model.pretrain import clip_object_slots
    from testbed.clips import ClipJob, ClipSpec, make_clip

    sc = ccrs_suite().scenarios[0]
    clip = make_clip(ClipJob(0, sc, 4), ClipSpec(fps=20, frames=100, align="dad", size=32))
    estimator = _state_estimator()
    expected = estimator.slots(clip_object_slots(clip, CropEncoder(seed=3)), clip["ego"])
    assert expected.shape == (100, 19, SENSOR_DIM)
    torch.manual_seed(0)
    model = DualBranchModel(DualBranchConfig(input_dim=0, hidden_dim=16, num_heads=2, window=4, text_dim=8,
                                             object_dim=SENSOR_DIM), torch.randn(2, 8))
    ant = LearnedAnticipator(model, None, 20.0, "model:test", "estimated", CropEncoder(seed=3),
                             state_estimator=estimator)
    assert ant.needs_frames  # crops are cut from the frame
    rec = _Recorder(ant.model)
    ant.model.step_probability = rec
    _assert_streamed_slots_equal_the_clip(ant, rec, sc, clip, expected, 1e-4)


def test_state_estimator_slots_keep_empty_slots_and_the_class():
    from model.encoders.crop import CROP_DIM
    from model.encoders.state import StateEstimator

    est = _state_estimator()
    pixel = np.zeros((3, 4, GEOMETRY_DIM + CROP_DIM), np.float32)
    pixel[:, 0, 0] = pixel[1, 2, 0] = 1.0
    pixel[:, 0, COL["class_truck"]] = pixel[1, 2, COL["class_car"]] = 1.0
    pixel[:, 0, 1:GEOMETRY_DIM - len(CLASSES)] = 0.3
    ego = np.array([(20.0, 0.0), (20.0, -3.0), (0.0, 0.0)], np.float32)
    out = est.slots(pixel, ego)
    assert out.shape == (3, 4, SENSOR_DIM)
    filled = pixel[..., 0] > 0
    np.testing.assert_array_equal(out[..., 0], filled.astype(np.float32))
    assert not out[~filled].any()  # empty slots stay zero rows, as the model's mask needs
    np.testing.assert_array_equal(out[filled][:, 8:], pixel[filled][:, COL["class_car"]:COL["class_car"] + len(CLASSES)])
    assert ((out[filled][:, 5:8] > 0) & (out[filled][:, 5:8] < 1)).all()  # lamp probabilities
    assert not np.allclose(out[0, 0], out[1, 0])  # the ego's state is an input: same box, other reading
    np.testing.assert_allclose(est.slots(pixel[1], ego[1]), out[1], rtol=1e-5, atol=1e-6)  # one frame alone
    assert not est.slots(np.zeros((4, GEOMETRY_DIM + CROP_DIM), np.float32), ego[0]).any()
    reloaded = StateEstimator(state_dict=est.state_dict())
    np.testing.assert_array_equal(reloaded.slots(pixel, ego), out)


def test_state_ensemble_averages_its_members_raw_outputs_and_round_trips():
    """A :class:`StateEnsemble`'s readings are the mean of its members' scaled readings and its lamp probabilities
    the sigmoid of the mean logit (computed here by hand from each member alone); its state dict prefixes each
    member's tensors, and a reload rebuilds the same members, widths included."""
    from model.encoders.crop import CROP_DIM
    from model.encoders.state import STATE_IN, StateEnsemble, StateEstimator, StateNet

    torch.manual_seed(1)
    nets = [StateNet(32), StateNet(48)]
    for net in nets:
        net.std.uniform_(0.5, 2.0)
    est = StateEstimator(net=StateEnsemble(nets))
    assert est.members == 2 and _state_estimator().members == 1
    rng = np.random.default_rng(0)
    pixel = np.zeros((2, 3, GEOMETRY_DIM + CROP_DIM), np.float32)
    pixel[..., 1:] = rng.normal(size=pixel[..., 1:].shape)
    pixel[0, :2, 0] = pixel[1, 0, 0] = 1.0
    ego = np.array([(12.0, -1.0), (25.0, 0.5)], np.float32)
    out = est.slots(pixel, ego)
    alone = [StateEstimator(net=n).slots(pixel, ego) for n in nets]
    filled = pixel[..., 0] > 0
    np.testing.assert_allclose(out[filled][:, 1:5], (alone[0][filled][:, 1:5] + alone[1][filled][:, 1:5]) / 2,
                               rtol=1e-5, atol=1e-6)
    logit = [np.log(a[filled][:, 5:8] / (1 - a[filled][:, 5:8])) for a in alone]
    np.testing.assert_allclose(out[filled][:, 5:8], 1 / (1 + np.exp(-(logit[0] + logit[1]) / 2)), rtol=1e-4)
    assert not out[~filled].any()
    state = est.state_dict()
    assert {"members.0.body.0.weight", "members.1.mean"} <= set(state) and "body.0.weight" not in state
    reloaded = StateEstimator(state_dict=state)
    assert reloaded.members == 2 and reloaded.net.members[1].body[0].out_features == 48
    np.testing.assert_array_equal(reloaded.slots(pixel, ego), out)
    # members of one width (as pretrain_state fits them) run in one batched pass: the same numbers as the module's
    torch.manual_seed(2)
    same = StateEnsemble([StateNet(32) for _ in range(3)])
    for net in same.members:
        net.mean.normal_()
        net.std.uniform_(0.5, 2.0)
    x = torch.randn(7, STATE_IN)
    fused = same.frozen()
    mixed = StateEnsemble(nets)
    assert fused is not same and mixed.frozen() is mixed  # widths 32 and 48: the module's loop
    with torch.inference_mode():
        torch.testing.assert_close(fused(x), same(x), rtol=1e-5, atol=1e-6)
    batched = StateEstimator(net=same)
    looped = StateEstimator(net=same)
    looped._forward = same  # the module's own per-member loop
    np.testing.assert_allclose(batched.slots(pixel, ego), looped.slots(pixel, ego), rtol=1e-5, atol=1e-6)


def test_estimated_checkpoint_ships_its_crop_encoder_and_state_estimator(tmp_path):
    from envs.errors import InputError
    from model.checkpoint import save_checkpoint
    from model.dual_branch import DualBranchConfig, DualBranchModel
    from model.encoders.crop import CropEncoder
    from model.learned import LearnedAnticipator

    torch.manual_seed(0)
    model = DualBranchModel(DualBranchConfig(input_dim=0, hidden_dim=16, num_heads=2, window=4, text_dim=8,
                                             object_dim=SENSOR_DIM + 2), torch.randn(2, 8)).eval()
    meta = {"encoder": {"name": None, "dim": 0}, "fps": 20, "text_bank": {"hash": "h", "encoder": "minilm"},
            "objects": {"kind": "estimated", "ego": True, "dim": SENSOR_DIM + 2, "slots": 19},
            "operating_point": {"threshold": 0.8, "k": 2, "n": 3, "hold_s": 1.0}}
    est = _state_estimator()
    crop = {f"crop.{k}": v for k, v in CropEncoder(seed=3).state_dict().items()}
    path = save_checkpoint(tmp_path / "est", model, meta,
                           encoder_state={**crop, **{f"state.{k}": v for k, v in est.state_dict().items()}})
    ant = LearnedAnticipator.from_checkpoint(path)
    assert (ant.objects, ant.ego, ant.needs_frames, ant.encoder) == ("estimated", True, True, None)
    for name, tensor in est.state_dict().items():
        torch.testing.assert_close(ant.state_estimator.state_dict()[name], tensor)
    from testbed.cli import main

    assert main(["model-info", str(path), "--steps", "5"]) == 0  # FLOPs and step time with filled object slots
    lacking = save_checkpoint(tmp_path / "lacking", model, meta, encoder_state=crop)
    with pytest.raises(InputError, match=r"estimated object checkpoint without its state estimator \(encoder\.state"):
        LearnedAnticipator.from_checkpoint(lacking)
