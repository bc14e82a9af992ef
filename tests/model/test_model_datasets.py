"""Every dataset loader on a fixture in its real on-disk format (small T and D), and its error messages."""

import dataclasses
import pickle

import numpy as np
import pytest
from model_support import write_sim_clip

from envs.errors import InputError
from model.datasets import get_dataset, parse_dataset_spec, register_dataset
from model.datasets.a3d import clip_id

T, D = 6, 8


def feats(seed, t=T, d=D, objects=3):
    return np.random.default_rng(seed).normal(size=(t, objects, d)).astype(np.float32)


def onehot(label):
    return np.array([0.0, 1.0]) if label else np.array([1.0, 0.0])


def test_dad_per_video(tmp_path):
    folder = tmp_path / "vgg16_features" / "training"
    folder.mkdir(parents=True)
    for i, label in enumerate([1, 0, 1]):
        name = f"b001_00049{i}"
        np.savez_compressed(folder / f"{name}.npz", data=feats(i), labels=onehot(label),
                            det=np.zeros((T, 2, 6)), ID=name)
    ds = get_dataset("dad", tmp_path, "train")
    assert len(ds) == 3 and ds.fps == 20.0 and ds.encoder == "vgg16"
    item = ds[1]
    assert (item.id, item.label, item.toa) == ("b001_000491", 0, T + 1)
    assert ds[0].toa == 90 and ds[0].label == 1
    np.testing.assert_array_equal(ds[2].features, feats(2)[:, 0, :])  # the full-frame slot
    assert ds.summary()["positives"] == 2


def test_dad_original_batches(tmp_path):
    folder = tmp_path / "features" / "testing"
    folder.mkdir(parents=True)
    data = np.stack([feats(i) for i in range(3)])
    np.savez(folder / "batch_001.npz", data=data, labels=np.stack([onehot(1), onehot(0), onehot(1)]),
             det=np.zeros((3, T, 2, 6)), ID=np.array([b"000490", b"000490", b"000777"]))
    ds = get_dataset("dad", tmp_path, "test")
    assert [it.id for it in ds] == ["batch_001/0_000490", "batch_001/1_000490", "batch_001/2_000777"]
    assert [it.label for it in ds] == [1, 0, 1]
    np.testing.assert_array_equal(ds[1].features, data[1, :, 0, :])


def _ccd(tmp_path, bins_first=3):
    feat = tmp_path / "vgg16_features"
    for cls, label in (("positive", 1), ("negative", 0)):
        (feat / cls).mkdir(parents=True)
        np.savez_compressed(feat / cls / "000001.npz", data=feats(label, t=50), labels=onehot(label),
                            det=np.zeros((50, 2, 6)), ID="000001")
    (feat / "train.txt").write_text("positive/000001.npz 1\nnegative/000001.npz 0\n")
    (tmp_path / "videos").mkdir()
    bins = ", ".join("1" if i >= bins_first else "0" for i in range(50))
    (tmp_path / "videos" / "Crash-1500.txt").write_text(f"000001,[{bins}],000285,0000,Day,Rainy,Yes\n")


def test_ccd(tmp_path):
    _ccd(tmp_path, bins_first=31)
    ds = get_dataset("ccd", tmp_path, "train")
    pos, neg = ds[0], ds[1]
    assert (pos.id, pos.label, pos.toa, pos.fps) == ("positive/000001", 1, 31, 10.0)
    assert (neg.id, neg.label, neg.toa) == ("negative/000001", 0, 51)  # ids collide without the folder
    assert pos.metadata["weather"] == "Rainy" and pos.metadata["ego_involved"] is True


def test_ccd_toa_is_clipped_to_one(tmp_path):
    _ccd(tmp_path, bins_first=0)
    assert get_dataset("ccd", tmp_path, "train")[0].toa == 1


def test_a3d(tmp_path):
    feat = tmp_path / "vgg16_features" / "clips"
    feat.mkdir(parents=True)
    for name in ("uXXC8uQHCoc_000011_0", "neg_000002"):
        np.savez_compressed(feat / f"{name}.npz", features=feats(len(name), t=10))
    (tmp_path / "vgg16_features" / "test.txt").write_text("clips/uXXC8uQHCoc_000011_0.npz 1\nclips/neg_000002.npz 0\n")
    (tmp_path / "frame_labels").mkdir()
    (tmp_path / "frame_labels" / "uXXC8uQHCoc_000011.txt").write_text(
        "\n".join(f"{i} {int(i >= 7)}" for i in range(10)) + "\n")
    (tmp_path / "detections" / "positive").mkdir(parents=True)
    with open(tmp_path / "detections" / "positive" / "uXXC8uQHCoc_000011_0.pkl", "wb") as fh:
        pickle.dump(np.zeros((10, 2, 6)), fh)
    ds = get_dataset("a3d", tmp_path, "test")
    assert (ds[0].label, ds[0].toa, ds[1].label, ds[1].toa) == (1, 7, 0, 11)
    assert clip_id("uXXC8uQHCoc_000011_0") == "uXXC8uQHCoc_000011" and clip_id("abc_000011") == "abc_000011"


def test_paper_format(tmp_path):
    folder = tmp_path / "training" / "positive"
    folder.mkdir(parents=True)
    np.savez(folder / "a.npz", ffeat=np.ones((T, 5), np.float32), label=np.array(1), toa=np.array(4))
    np.savez(folder / "b.npz", ffeat=np.zeros((T, 5), np.float32), label=np.array(0))
    ds = get_dataset("paper", tmp_path, "train")
    assert [(it.id, it.label, it.toa) for it in ds] == [("positive/a", 1, 4), ("positive/b", 0, T + 1)]
    assert ds.encoder is None and ds.feature_dim == 5


def test_missing_key_names_file_and_key(tmp_path):
    folder = tmp_path / "vgg16_features" / "training"
    folder.mkdir(parents=True)
    np.savez(folder / "b001_000001.npz", data=feats(0), ID="b001_000001")
    with pytest.raises(InputError, match="missing key 'labels'") as err:
        get_dataset("dad", tmp_path, "train")
    assert "b001_000001.npz" in str(err.value)


def test_corrupt_file(tmp_path):
    folder = tmp_path / "vgg16_features" / "training"
    folder.mkdir(parents=True)
    (folder / "b001_000001.npz").write_bytes(b"not a zip")
    with pytest.raises(InputError, match="cannot read npz"):
        get_dataset("dad", tmp_path, "train")


def test_wrong_dimensions(tmp_path):
    folder = tmp_path / "training"
    folder.mkdir(parents=True)
    np.savez(folder / "a.npz", ffeat=np.ones((T, 5), np.float32), label=np.array(1))
    np.savez(folder / "b.npz", ffeat=np.ones((T, 7), np.float32), label=np.array(0))
    ds = get_dataset("paper", tmp_path, "train")
    ds[0]
    with pytest.raises(InputError, match="dimension 7 differs") as err:
        ds[1]
    assert "b.npz" in str(err.value)
    np.savez(folder / "a.npz", ffeat=np.ones((T, 2, 5), np.float32), label=np.array(1))
    with pytest.raises(InputError, match="'ffeat' must have 2 dimensions"):
        get_dataset("paper", tmp_path, "train")[0]


def test_unknown_kind_split_and_spec(tmp_path):
    with pytest.raises(InputError, match="unknown dataset kind"):
        get_dataset("kitti", tmp_path, "train")
    with pytest.raises(InputError, match="unknown split"):
        get_dataset("paper", tmp_path, "val")
    with pytest.raises(InputError, match="KIND:PATH"):
        parse_dataset_spec("data/dad")
    assert parse_dataset_spec("dad:data/dad")[0] == "dad"


def test_register_a_new_kind(tmp_path):
    from model.datasets.paper import load_paper

    register_dataset("paper-alias", load_paper)
    (tmp_path / "testing").mkdir()
    np.savez(tmp_path / "testing" / "a.npz", ffeat=np.ones((T, 5), np.float32), label=np.array(0))
    assert len(get_dataset("paper-alias", tmp_path, "test")) == 1


# ------------------------------------------------------------------------------------------------ object slots

K = 19  # object slots per frame, as in DAD's release


def dad_det(seed, t=T):
    """T×19×6 boxes (x1 y1 x2 y2 prob cls) in 1280×720 pixels: slots 0 and 1 filled, slot 2 from frame 3 on."""
    rng = np.random.default_rng(seed)
    det = np.zeros((t, K, 6), np.float32)
    for k, frames in ((0, range(t)), (1, range(t)), (2, range(3, t))):
        for f in frames:
            x1, y1 = rng.uniform(0, 1000), rng.uniform(0, 600)
            det[f, k] = (x1, y1, x1 + rng.uniform(10, 200), y1 + rng.uniform(10, 100), rng.uniform(0.3, 1), 1 + k)
    return det


def check_dad_slots(objects, data, det):
    from model.objects import GEOMETRY_DIM, GEOMETRY_FIELDS

    col = {name: i for i, name in enumerate(GEOMETRY_FIELDS)}
    t, d = data.shape[0], data.shape[2]
    assert objects.shape == (t, K, GEOMETRY_DIM + d) and objects.dtype == np.float32
    present = det[..., 2] > det[..., 0]
    np.testing.assert_array_equal(objects[..., 0], present.astype(np.float32))
    np.testing.assert_allclose(objects[..., GEOMETRY_DIM:][present], data[:, 1:, :][present], rtol=1e-6)
    assert not objects[~present].any()  # an empty slot is a zero row, its feature dropped
    x1, y1, x2, y2, prob = (det[..., i][present] for i in range(5))
    np.testing.assert_allclose(objects[present][:, col["centre_x"]], (x1 + x2) / 1280 - 1, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(objects[present][:, col["bottom_y"]], y2 / 720, rtol=1e-5)
    np.testing.assert_allclose(objects[present][:, col["width"]], (x2 - x1) / 1280, rtol=1e-5)
    np.testing.assert_allclose(objects[present][:, col["height"]], (y2 - y1) / 720, rtol=1e-5)
    np.testing.assert_allclose(objects[present][:, col["log_height"]], np.log(y2 - y1) / 5, rtol=1e-5)
    np.testing.assert_allclose(objects[present][:, col["score"]], prob, rtol=1e-6)


def test_dad_object_slots_per_video(tmp_path):
    folder = tmp_path / "vgg16_features" / "training"
    folder.mkdir(parents=True)
    for i, label in enumerate([1, 0]):
        name = f"b001_00050{i}"
        np.savez_compressed(folder / f"{name}.npz", data=feats(i, objects=K + 1), labels=onehot(label),
                            det=dad_det(i), ID=name)
    ds = get_dataset("dad", tmp_path, "train", objects="dad")
    assert ds.objects == "dad" and ds.summary()["objects"] == "dad"
    for i, item in enumerate(ds):
        np.testing.assert_array_equal(item.features, feats(i, objects=K + 1)[:, 0, :])  # slot 0 stays the frame
        check_dad_slots(item.objects, feats(i, objects=K + 1), dad_det(i))
    assert get_dataset("dad", tmp_path, "train")[0].objects is None  # frame-only unless asked


def test_dad_object_slots_original_batches(tmp_path):
    folder = tmp_path / "features" / "training"
    folder.mkdir(parents=True)
    data = np.stack([feats(i, objects=K + 1) for i in range(3)])
    det = np.stack([dad_det(10 + i) for i in range(3)])
    np.savez(folder / "batch_001.npz", data=data, labels=np.stack([onehot(1), onehot(0), onehot(1)]), det=det,
             ID=np.array([b"000490", b"000491", b"000492"]))
    ds = get_dataset("dad", tmp_path, "train", objects="dad")
    for k, item in enumerate(ds):
        check_dad_slots(item.objects, data[k], det[k])


def test_dad_object_slots_refuse_a_wrong_det_shape(tmp_path):
    folder = tmp_path / "vgg16_features" / "training"
    folder.mkdir(parents=True)
    np.savez(folder / "b001_000001.npz", data=feats(0, objects=K + 1), labels=onehot(1),
             det=np.zeros((T, 2, 6), np.float32), ID="b001_000001")
    ds = get_dataset("dad", tmp_path, "train", objects="dad")
    with pytest.raises(InputError, match="'det' must be T×19×6") as err:
        ds[0]
    assert "b001_000001.npz" in str(err.value)
    np.savez(folder / "b001_000001.npz", data=feats(0, objects=K + 1), labels=onehot(1),
             det=np.zeros((T, K * 6), np.float32), ID="b001_000001")
    with pytest.raises(InputError, match="'det' must have 3 dimensions") as err:
        ds[0]
    assert "b001_000001.npz" in str(err.value)
    with pytest.raises(InputError, match="'dad'"):
        get_dataset("dad", tmp_path, "train", objects="pixel")


def test_sim_object_slots_round_trip_pixel_and_sensor(tmp_path):
    import torch
    from safetensors.torch import save_file

    from model.encoders.crop import CROP_DIM, CropEncoder
    from model.objects import GEOMETRY_DIM, SENSOR_DIM, clip_geometry, sensor_features
    from model.pretrain import extract_features

    torch.set_num_threads(1)  # tiny convolutions: threads only add contention
    folder = tmp_path / "train"
    folder.mkdir()
    clips = [write_sim_clip(folder, f"c{i}", i) for i in range(2)]
    with pytest.raises(InputError, match="need extracted features"):
        get_dataset("sim", tmp_path, "train", objects="pixel")[0]
    with pytest.raises(InputError, match="pixel, estimated, sensor"):
        get_dataset("sim", tmp_path, "train", objects="dad")
    encoder = CropEncoder(seed=7)  # not the default seed: the slots must come from the weights file
    save_file({k: v.contiguous() for k, v in encoder.state_dict().items()}, str(tmp_path / "crop.safetensors"))
    extract_features(tmp_path, "train", None, "rand", progress=False, crop_weights=tmp_path / "crop.safetensors")
    pixel = get_dataset("sim", tmp_path, "train", objects="pixel")
    assert pixel.objects == "pixel" and pixel.encoder == "simcnn"
    for item, (det, tracks, crops, _) in zip(pixel, clips):
        assert item.features.shape == (T, 1024)
        assert item.objects.shape == (T, K, GEOMETRY_DIM + CROP_DIM)
        filled = det[..., 5] > 0
        np.testing.assert_array_equal(item.objects[..., 0], filled.astype(np.float32))
        np.testing.assert_allclose(item.objects[..., :GEOMETRY_DIM], clip_geometry(det, tracks, 224, 224, 20.0),
                                   rtol=1e-6)
        appearance = item.objects[..., GEOMETRY_DIM:]
        np.testing.assert_allclose(appearance[filled], encoder.encode(crops[filled]), rtol=1e-5, atol=1e-6)
        assert not appearance[~filled].any()
        assert not np.allclose(appearance[filled], CropEncoder(seed=0).encode(crops[filled]))
    sensor = get_dataset("sim", tmp_path, "train", objects="sensor")
    assert sensor.objects == "sensor" and sensor.feature_dim == 0  # objects only: no frame features
    for item, (det, _, _, readings) in zip(sensor, clips):
        assert item.features.shape == (T, 0) and item.objects.shape == (T, K, SENSOR_DIM)
        np.testing.assert_array_equal(item.objects, np.stack([sensor_features(s, d) for s, d in zip(readings, det)]))
        np.testing.assert_allclose(item.objects[:, 0, 1], readings[:, 0, 0] / 50.0, rtol=1e-6)  # range / 50 m
        assert item.objects[2, 2, 0] == 1.0 and item.objects[4, 2, 0] == 0.0  # the false positive's frames only


def test_state_estimates_are_out_of_fold_on_training_clips_and_the_final_estimator_elsewhere(tmp_path):
    """:func:`model.pretrain.pretrain_state` writes every clip's ``.state.npy``: the held-out split's are the saved
    estimator's on that clip's pixel slots and ego state (what the closed loop computes); the training split's come
    from the fold estimators that did not see the clip, so they differ from the saved one's. Seeded: the same run
    gives the same weights. New object slots make the estimates stale, and the loader names what is missing."""
    import torch
    from safetensors.torch import save_file

    from model.checkpoint import file_sha256
    from model.encoders.crop import CropEncoder
    from model.encoders.state import StateEstimator
    from model.objects import SENSOR_DIM
    from model.pretrain import PretrainConfig, extract_features, pretrain_state, states_current

    torch.set_num_threads(1)
    for split, n in (("train", 4), ("test", 2)):
        (tmp_path / split).mkdir()
        for i in range(n):
            write_sim_clip(tmp_path / split, f"{split}{i}", i + (10 if split == "test" else 0))
    crop = tmp_path / "crop.safetensors"
    save_file({k: v.contiguous() for k, v in CropEncoder(seed=7).state_dict().items()}, str(crop))
    for split in ("train", "test"):
        extract_features(tmp_path, split, None, "rand", progress=False, crop_weights=crop)
    with pytest.raises(InputError, match="needs crop_weights"):
        extract_features(tmp_path, "train", None, "frameless", progress=False, frames=False)
    with pytest.raises(InputError, match="no state estimates"):
        get_dataset("sim", tmp_path, "train", features="rand", objects="estimated")
    cfg = PretrainConfig(dataset=tmp_path, out=tmp_path / "simcnn.safetensors", batch_size=4, state_epochs=2,
                         progress=False)
    weights = tmp_path / "state.safetensors"
    result = pretrain_state(cfg, weights, ("test",), tag="rand")
    assert result["rows"] == 4 * T * 2  # two real objects per frame; the false positive has no state to learn
    assert {"lamps_accuracy"} < set(result["val"]) and result["weights_sha256"] == file_sha256(weights)
    assert states_current(tmp_path, ["train", "test"], weights, "rand")
    final = StateEstimator(weights)
    for split in ("train", "test"):
        pixel = get_dataset("sim", tmp_path, split, features="rand", objects="pixel")
        estimated = get_dataset("sim", tmp_path, split, features="rand", objects="estimated", ego=True)
        for p_item, e_item in zip(pixel, estimated):
            ego = read_ego(tmp_path / split / f"{p_item.id}.npz")
            assert e_item.objects.shape == (T, K, SENSOR_DIM + 2)
            rows = e_item.objects[..., :SENSOR_DIM]
            np.testing.assert_array_equal(rows[..., 0], p_item.objects[..., 0])
            if split == "test":
                np.testing.assert_array_equal(rows, final.slots(p_item.objects, ego))
            else:
                assert not np.allclose(rows, final.slots(p_item.objects, ego))
    again = pretrain_state(cfg, tmp_path / "again.safetensors", ("test",), tag="rand")
    assert again["weights_sha256"] == result["weights_sha256"]
    # an ensemble of 2: member 0 is the single fit above (seed + 0), member 1 another draw; the held-out split's
    # estimates are the ensemble's, the training clips' differ from it (out-of-fold) and from the single fit's
    single = {split: [np.load(tmp_path / split / "features" / "rand" / f"{split}{i}.state.npy") for i in range(n)]
              for split, n in (("train", 4), ("test", 2))}
    pair = pretrain_state(dataclasses.replace(cfg, state_members=2), tmp_path / "pair.safetensors", ("test",),
                          tag="rand")
    assert pair["rows"] == result["rows"] and states_current(tmp_path, ["train", "test"], tmp_path / "pair.safetensors",
                                                             "rand")
    ensemble = StateEstimator(tmp_path / "pair.safetensors")
    assert ensemble.members == 2
    for name, tensor in final.state_dict().items():
        torch.testing.assert_close(ensemble.state_dict()[f"members.0.{name}"], tensor, rtol=0, atol=0)
    assert not torch.equal(ensemble.state_dict()["members.1.body.0.weight"], final.state_dict()["body.0.weight"])
    for split in ("train", "test"):
        for p_item in get_dataset("sim", tmp_path, split, features="rand", objects="pixel"):
            rows = np.load(tmp_path / split / "features" / "rand" / f"{p_item.id}.state.npy")
            ego = read_ego(tmp_path / split / f"{p_item.id}.npz")
            assert not np.allclose(rows, single[split][int(p_item.id[-1])])
            if split == "test":
                np.testing.assert_array_equal(rows, ensemble.slots(p_item.objects, ego))
            else:
                assert not np.allclose(rows, ensemble.slots(p_item.objects, ego))
    with pytest.raises(InputError, match="pretrain.state_members"):
        dataclasses.replace(cfg, state_members=0)
    save_file({k: v.contiguous() for k, v in CropEncoder(seed=8).state_dict().items()}, str(crop))
    extract_features(tmp_path, "test", None, "rand", progress=False, crop_weights=crop)
    assert not states_current(tmp_path, ["train", "test"], tmp_path / "again.safetensors", "rand")
    (tmp_path / "train" / "features" / "rand" / "train1.state.npy").unlink()
    with pytest.raises(InputError, match="state estimates not extracted") as err:
        get_dataset("sim", tmp_path, "train", features="rand", objects="estimated")[1]
    assert "train1.state.npy" in str(err.value)


def read_ego(path):
    from model.datasets.sim import read_clip

    return read_clip(path, ("ego",))["ego"]
