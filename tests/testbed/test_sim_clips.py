"""Simulator clips: generation → the ``sim`` loader, alignment, determinism, resume, export, pretraining."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from envs.errors import InputError
from envs.suite import parse_suite
from envs.truth import StepTruth, VehicleState
from model.datasets import get_dataset
from model.datasets.sim import SIGNALS
from testbed.clips import ClipSpec, export_clips, frame_signals, generate_clips, plan_clips

V_EGO_KMH = 54.0  # 15 m/s
TTC_S = 5.0


def tiny_suite():
    """A CCRs that must collide at t = TTC_S (gap = TTC × closing speed, constant speed) and a safe pass-by."""
    return parse_suite({
        "suite": "tiny",
        "defaults": {"duration_s": 6, "road": {"kind": "highway", "lanes": 3}, "camera": {"width": 64, "height": 64},
                     "ego": {"lane": 1, "speed_kmh": V_EGO_KMH}},
        "scenarios": [
            {"id": "hit", "family": "ccrs", "actors": [{"id": "t", "lane": 1, "ttc_s": TTC_S, "speed_kmh": 0}],
             "expect": {"baseline": "collision"}},
            {"id": "pass", "family": "false-alarm", "actors": [{"id": "t", "lane": 2, "ttc_s": 3.0, "speed_kmh": 0}],
             "expect": {"baseline": "safe"}},
        ],
    }, "tiny.yaml")


SPEC = ClipSpec(fps=20, frames=100, align="dad", size=32)


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    torch.set_num_threads(1)
    root = tmp_path_factory.mktemp("sim")
    summary = generate_clips([tiny_suite()], root, "train", SPEC, episodes=2)
    return root, summary


def test_labels_and_toa_round_trip_through_the_sim_loader(generated):
    root, summary = generated
    assert (summary["clips"], summary["positives"]) == (2, 1)
    ds = get_dataset("sim", root, "train", features=None)
    assert ds.kind == "sim" and ds.fps == 20.0 and ds.encoder is None
    hit, safe = ds[0], ds[1]
    assert (hit.label, hit.toa, safe.label, safe.toa) == (1, 90, 0, 101)
    assert hit.frames.shape == (100, 32, 32, 3) and hit.frames.dtype == np.uint8
    assert hit.metadata["family"] == "ccrs" and safe.metadata["family"] == "false-alarm"
    # frames after contact repeat the contact frame; the approach before it is moving
    assert all(np.array_equal(hit.frames[k], hit.frames[90]) for k in range(91, 100))
    assert not np.array_equal(hit.frames[80], hit.frames[90])


def test_contact_time_matches_the_closed_form(generated):
    from model.datasets.sim import read_clip

    root, _ = generated
    meta = read_clip(sorted((root / "train").glob("*.npz"))[0])["meta"]
    # constant 15 m/s into a stationary body placed TTC_S × 15 m ahead: contact at TTC_S, i.e. step 100 at 20 fps,
    # resolved to a 60 Hz physics tick, so the decision step is 100 or 101
    assert meta["contact_step"] in (100, 101)
    assert meta["steps"] == [meta["contact_step"] - 90, meta["contact_step"]]
    assert meta["impact_speed_ms"] == pytest.approx(15.0, abs=0.01)


def test_generation_is_deterministic_and_resumes(generated, tmp_path):
    root, _ = generated
    other = tmp_path / "again"
    generate_clips([tiny_suite()], other, "train", SPEC, episodes=2)
    names = sorted(p.name for p in (root / "train").glob("*.npz"))
    assert names == sorted(p.name for p in (other / "train").glob("*.npz"))
    for name in names:
        assert (root / "train" / name).read_bytes() == (other / "train" / name).read_bytes()
    first = other / "train" / names[0]
    before = first.read_bytes()
    first.unlink()
    seen = []
    generate_clips([tiny_suite()], other, "train", SPEC, episodes=2, on_clip=lambda i, label: seen.append(label))
    assert first.read_bytes() == before and sorted(seen) == [0, 1]
    with pytest.raises(InputError, match="other suites, spec, episodes or seed"):
        generate_clips([tiny_suite()], other, "train", SPEC, episodes=2, seed=7)


def test_ccd_alignment_puts_contact_in_the_last_two_seconds(tmp_path):
    spec = ClipSpec(fps=20, frames=60, align="ccd", size=16)
    generate_clips([tiny_suite()], tmp_path, "train", spec, episodes=1)
    item = get_dataset("sim", tmp_path, "train")[0]
    assert item.label == 1 and 60 - 40 <= item.toa <= 59 and item.num_frames == 60


def test_plan_interleaves_families_and_cycles_with_new_seeds():
    jobs = plan_clips([tiny_suite()], 5, seed=100)
    assert [j.scenario.family for j in jobs] == ["ccrs", "false-alarm"] * 2 + ["ccrs"]
    assert len({j.seed for j in jobs}) == 5 and len({j.clip_id for j in jobs}) == 5


def test_bad_spec_is_an_input_error():
    with pytest.raises(InputError, match="--align"):
        ClipSpec(align="a3d")
    with pytest.raises(InputError, match="--frames"):
        ClipSpec(frames=50, align="dad")


def _state(actor_id, x, y, heading=0.0, brake=False, indicator="off"):
    return VehicleState(actor_id, "car", x, y, heading, 10.0, 0.0, 4.5, 1.8, 1.5, 1, ("a", "b", 1),
                        brake_light=brake, indicator=indicator)


def test_frame_signals_by_hand():
    ego = _state("ego", 0.0, 0.0)
    lead = _state("lead", 30.0, 0.2, brake=True)
    left = _state("left", 12.0, -3.75, indicator="right")  # left of the ego (y < 0), signalling toward it
    truth = StepTruth(step=0, time_s=0.0, ego=ego, actors=(lead, left), lead_id="lead", gap_m=25.5, ttc_s=5.0)
    s = dict(zip(SIGNALS, frame_signals(truth)))
    assert s["lead_present"] == 1 and s["lead_brake_light"] == 1
    assert s["lead_inv_gap"] == pytest.approx(10 / 35.5) and s["inv_ttc"] == pytest.approx(0.2)
    assert s["near_present"] == 1 and s["near_lateral"] == pytest.approx(-3.75 / 4)
    assert s["near_inv_gap"] == pytest.approx(10 / 22) and s["near_indicator_in"] == 1  # lit at t = 0
    assert s["crossing_present"] == 0
    blink_off = StepTruth(step=7, time_s=0.35, ego=ego, actors=(lead, left), lead_id="lead", gap_m=25.5, ttc_s=math.inf)
    s = dict(zip(SIGNALS, frame_signals(blink_off)))
    assert s["near_indicator_in"] == 0 and s["inv_ttc"] == 0  # 1.5 Hz: dark from 1/3 s to 2/3 s


def test_features_export_to_dad_and_paper_layouts(generated, tmp_path):
    from model.pretrain import extract_features

    root, _ = generated
    extract_features(root, "train", None, "rand", progress=False)
    ds = get_dataset("sim", root, "train")
    assert ds.encoder == "simcnn" and ds.feature_dim == 1024 and ds[0].features.shape == (100, 1024)
    export_clips(root, "train", "dad", tmp_path / "dad", phase="testing")
    dad = get_dataset("dad", tmp_path / "dad", "test")
    assert dad.labels.tolist() == [1, 0] and [it.toa for it in dad] == [90, 101]
    np.testing.assert_array_equal(dad[0].features, ds[0].features)
    export_clips(root, "train", "paper", tmp_path / "paper")
    paper = get_dataset("paper", tmp_path / "paper", "train")
    by_id = {it.id: it for it in paper}
    assert {it.label for it in paper} == {0, 1} and by_id[ds[0].id].toa == 90
    np.testing.assert_array_equal(by_id[ds[1].id].features, ds[1].features)


def test_dad_export_refuses_ccd_clips(tmp_path):
    from model.pretrain import extract_features

    generate_clips([tiny_suite()], tmp_path, "test", ClipSpec(frames=100, align="ccd", size=16), episodes=1)
    extract_features(tmp_path, "test", None, progress=False)
    with pytest.raises(InputError, match="--align dad"):
        export_clips(tmp_path, "test", "dad", tmp_path / "out")


def test_pretraining_writes_weights_the_encoder_loads(generated, tmp_path):
    from model.encoders.frame import SimCNNEncoder
    from model.pretrain import TARGETS, PretrainConfig, pretrain_simcnn

    root, _ = generated
    out = tmp_path / "w.safetensors"
    result = pretrain_simcnn(PretrainConfig(dataset=root, out=out, frames_per_clip=4, epochs=1, batch_size=4,
                                            val_fraction=0.5, progress=False))
    assert set(result["val"]) == set(TARGETS) and result["frames"] == 8
    enc = SimCNNEncoder(out)
    assert enc.encode(np.zeros((2, 32, 32, 3), np.uint8)).shape == (2, 1024)
    assert not torch.equal(enc.state_dict()["body.0.weight"], SimCNNEncoder(seed=0).state_dict()["body.0.weight"])


def test_simulation_and_expectations_hashes_split_the_content_hash():
    from testbed.clips import ClipJob

    sc = tiny_suite().scenarios[0]
    renamed = sc.model_copy(update={"id": "renamed", "description": "x", "params": {"a": 1}})
    reexpected = sc.model_copy(update={"expect": sc.expect.model_copy(update={"warning": True})})
    longer = sc.model_copy(update={"duration_s": 7.0})
    assert renamed.simulation_hash() == reexpected.simulation_hash() == sc.simulation_hash() != longer.simulation_hash()
    assert renamed.expectations_hash() == longer.expectations_hash() == sc.expectations_hash() != reexpected.expectations_hash()
    assert len({sc.content_hash(), renamed.content_hash(), reexpected.content_hash(), longer.content_hash()}) == 4
    # clip ids follow the simulation alone: renaming a scenario or changing what it expects keeps its clips
    assert ClipJob(0, renamed, 0).clip_id == ClipJob(0, reexpected, 0).clip_id == ClipJob(0, sc, 0).clip_id
    assert ClipJob(0, longer, 0).clip_id != ClipJob(0, sc, 0).clip_id


def test_clips_store_the_object_slots_of_the_detector(generated):
    from envs.camera.detector import FALSE_POSITIVE_ID0, MAX_OBJECTS
    from model.datasets.sim import OBJECT_KEYS, clip_files, read_clip, split_dir
    from model.objects import SENSOR_DIM

    root, _ = generated
    hit = read_clip(clip_files(split_dir(root, "train"))[0], (*OBJECT_KEYS, "frame_size", "toa"))
    t = SPEC.frames
    assert hit["det"].shape == (t, MAX_OBJECTS, 6) and hit["det"].dtype == np.float32
    assert hit["tracks"].shape == (t, MAX_OBJECTS) and hit["crops"].shape == (t, MAX_OBJECTS, 32, 32, 3)
    assert hit["sensor"].shape == hit["object_truth"].shape == (t, MAX_OBJECTS, 7)
    assert tuple(hit["frame_size"]) == (64, 64)  # the scenario's camera block: the boxes' pixel frame
    filled = hit["det"][..., 5] > 0
    assert np.array_equal(filled, hit["tracks"] > 0)
    assert not hit["crops"][~filled].any() and not hit["sensor"][~filled].any()
    assert (hit["det"][filled][:, [0, 1]] < hit["det"][filled][:, [2, 3]]).all()
    assert (hit["det"][filled][:, :4] <= 63).all()
    # the stopped target: tracked under id 1 once near enough to be seen, its exact range falling to contact
    target = (hit["tracks"] == 1) & filled
    frames = np.flatnonzero(target.any(axis=1))
    assert len(frames) > 20 and frames[-1] >= int(hit["toa"]) - 1
    ranges = hit["object_truth"][target][:, 0]
    assert (np.diff(ranges) <= 1e-4).all() and ranges[-1] < 2.0
    assert not hit["object_truth"][hit["tracks"] >= FALSE_POSITIVE_ID0].any()  # ghosts have no truth
    item = get_dataset("sim", root, "train", objects="sensor")[0]
    assert item.objects.shape == (t, MAX_OBJECTS, SENSOR_DIM)
    np.testing.assert_array_equal(item.objects[..., 0], filled.astype(np.float32))


def test_clips_store_the_egos_speed_and_the_loader_appends_it(generated):
    from model.datasets.sim import read_clip
    from model.objects import EGO_SCALE, SENSOR_DIM

    root, _ = generated
    path = sorted((root / "train").glob("*.npz"))[0]
    ego = read_clip(path, ("ego",))["ego"]
    assert ego.shape == (SPEC.frames, 2) and ego.dtype == np.float32
    np.testing.assert_allclose(ego[:80, 0], 15.0, atol=1e-4)  # a constant 54 km/h ego, no braking
    np.testing.assert_allclose(ego[:80, 1], 0.0, atol=1e-4)
    item = get_dataset("sim", root, "train", objects="sensor", ego=True)[0]
    plain = get_dataset("sim", root, "train", objects="sensor")[0]
    assert item.objects.shape[-1] == SENSOR_DIM + 2
    np.testing.assert_array_equal(item.objects[..., :SENSOR_DIM], plain.objects)
    filled = plain.objects[..., 0] > 0
    np.testing.assert_allclose(item.objects[filled][:, SENSOR_DIM:],
                               np.broadcast_to(ego[:, None, :], (*filled.shape, 2))[filled] / EGO_SCALE)
    assert not item.objects[~filled][:, SENSOR_DIM:].any()
    with pytest.raises(InputError, match="needs objects"):
        get_dataset("sim", root, "train", ego=True)


def test_negative_clips_end_within_the_configured_span_after_the_critical_moment(tmp_path):
    from model.datasets.sim import read_clip

    for after_s in (0.0, 3.0):
        spec = ClipSpec(fps=20, frames=100, align="dad", size=16, negative_after_s=after_s)
        out = tmp_path / f"after{after_s:g}"
        generate_clips([tiny_suite()], out, "train", spec, episodes=2)
        meta = read_clip(sorted((out / "train").glob("*.npz"))[1])["meta"]
        assert meta["family"] == "false-alarm"
        end = meta["steps"][1]
        lo = max(meta["critical_step"], spec.frames - 1)  # a clip is never shorter than its frames
        assert lo <= end <= max(lo, meta["critical_step"] + int(after_s * 20))
    with pytest.raises(InputError, match="negative_after_s"):
        ClipSpec(negative_after_s=-1.0)
