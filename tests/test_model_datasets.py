"""Every dataset loader on a fixture in its real on-disk format (small T and D), and its error messages."""

import pickle

import numpy as np
import pytest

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
