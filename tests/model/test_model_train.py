"""Training on a synthetic separable task, checkpoints, the closed-loop anticipator and the CLI commands."""

import json
import math
from dataclasses import replace

import numpy as np
import pytest
import torch
from model_support import write_paper_split

from envs.errors import InputError
from envs.truth import Conditions, EpisodeInfo, StepTruth, VehicleState
from model.checkpoint import load_checkpoint, read_metadata, save_checkpoint
from model.dual_branch import DualBranchConfig, DualBranchModel
from model.encoders.frame import SimCNNEncoder
from model.learned import LearnedAnticipator
from model.textbank import TextBank
from model.train import TrainConfig, evaluate_checkpoint, stratified_split, train
from testbed.cli import main

torch.set_num_threads(1)
T, D = 20, 16


def _write_split(folder, n, seed):
    write_paper_split(folder, n, seed, frames=T, dim=D, onset=5, toa=15)


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    root = tmp_path_factory.mktemp("syn")
    _write_split(root / "data" / "training", 60, 0)
    _write_split(root / "data" / "testing", 30, 1)
    bank = TextBank(np.random.default_rng(2).normal(size=(2, 8)).astype(np.float32), ("non_accident", "accident"),
                    "test-vectors", "0" * 64).save(root / "bank.npz")
    return root, bank


def _config(root, bank, out, epochs):
    return TrainConfig(dataset=f"paper:{root / 'data'}", out=out, text_bank=bank, epochs=epochs, hidden_dim=32,
                       num_heads=4, window=8, val_fraction=0.25, progress=False)


@pytest.fixture(scope="module")
def trained(synthetic):
    root, bank = synthetic
    return train(_config(root, bank, root / "ck.safetensors", epochs=10))


def test_training_lowers_the_loss_and_beats_chance(trained, synthetic):
    root, _ = synthetic
    meta = read_metadata(trained)
    losses = [h["train_loss"] for h in meta["history"]]
    assert losses[-1] < 0.6 * losses[0]
    result = evaluate_checkpoint(trained, f"paper:{root / 'data'}", "test")
    for mode in ("ustring", "seconds"):
        assert result["modes"][mode]["ap"] > 0.7  # chance = positive rate = 1/3
    assert meta["data"]["train_videos"] + meta["data"]["val_videos"] == 60
    assert meta["threshold"]["probability"] == pytest.approx(1 / (1 + math.exp(-meta["threshold"]["tau"])))
    assert all(w > 0 for h in meta["history"] for w in h["loss_weights"])


def test_training_is_deterministic(synthetic, tmp_path):
    root, bank = synthetic
    out = tmp_path / "ck.safetensors"  # the output path is part of the stored config
    first = train(_config(root, bank, out, epochs=2)).read_bytes()
    assert train(_config(root, bank, out, epochs=2)).read_bytes() == first


def test_stratified_validation_split():
    labels = np.array([1] * 10 + [0] * 30)
    tr, va = stratified_split(labels, 0.1, 0)
    assert sorted(np.concatenate([tr, va]).tolist()) == list(range(40))
    assert labels[va].sum() == 1 and (labels[va] == 0).sum() == 3


def test_checkpoint_roundtrip_and_errors(trained, tmp_path):
    ckpt = load_checkpoint(trained)
    assert ckpt.model.config.input_dim == D and ckpt.fps == 20.0 and ckpt.meta["text_bank"]["hash"] == "0" * 64
    broken = tmp_path / "broken.safetensors"
    broken.write_bytes(trained.read_bytes()[:500])
    with pytest.raises(InputError, match="broken.safetensors"):
        load_checkpoint(broken)
    (tmp_path / "junk.safetensors").write_bytes(b"\x00" * 64)
    with pytest.raises(InputError, match="not a safetensors checkpoint"):
        load_checkpoint(tmp_path / "junk.safetensors")
    meta = dict(ckpt.meta)
    meta["config"] = {**meta["config"], "hidden_dim": 64, "num_heads": 4}  # tensors no longer match
    from safetensors.torch import load_file, save_file

    save_file(load_file(str(trained)), str(tmp_path / "mismatch.safetensors"), metadata={"testbed": json.dumps(meta)})
    with pytest.raises(InputError, match="do not match the config"):
        load_checkpoint(tmp_path / "mismatch.safetensors")


def _truth(step):
    ego = VehicleState("ego", "car", 0.0, 0.0, 0.0, 20.0, 0.0, 4.5, 1.8, 1.5, 1, ("a", "b", 1))
    return StepTruth(step, step / 10, ego, (), None, math.inf, math.inf)


def test_learned_anticipator_streams_simcnn_frames(tmp_path):
    torch.manual_seed(0)
    cfg = DualBranchConfig(input_dim=1024, hidden_dim=32, num_heads=4, window=4, text_dim=8)
    model = DualBranchModel(cfg, torch.randn(2, 8)).eval()
    with torch.no_grad():
        model.tau.fill_(0.4)
    enc = SimCNNEncoder(seed=5)
    path = save_checkpoint(tmp_path / "sim", model, {"encoder": {"name": "simcnn", "dim": 1024}, "fps": 10,
                                                      "text_bank": {"hash": "h"}}, encoder_state=enc.state_dict())
    ant = LearnedAnticipator.from_checkpoint(path)
    assert (ant.fps, ant.needs_frames) == (10, True)
    assert ant.threshold == pytest.approx(1 / (1 + math.exp(-0.4)))
    frames = np.random.default_rng(0).integers(0, 256, (7, 64, 96, 3), dtype=np.uint8)
    episode = EpisodeInfo("s", "suite", "ccrs", 0, 10, 100, 1.0, Conditions(), 0.9)
    ant.reset(episode)
    online = [ant.step(f, _truth(i)) for i, f in enumerate(frames)]
    with torch.no_grad():
        batch = model(torch.from_numpy(enc.encode(frames))[None]).probs[0]
    np.testing.assert_allclose(online, batch.numpy(), atol=1e-5)
    assert LearnedAnticipator.from_checkpoint(path, threshold=0.3).threshold == 0.3
    from model.registry import make_anticipator

    assert make_anticipator(f"model:{path},threshold=0.25").threshold == 0.25  # the closed loop's spec path
    unknown = save_checkpoint(tmp_path / "unk", model, {"encoder": {"name": None, "dim": 1024}, "fps": 10,
                                                         "text_bank": {"hash": "h"}})
    with pytest.raises(InputError, match="unknown encoder"):
        LearnedAnticipator.from_checkpoint(unknown)


def test_eval_encodes_frame_clips_with_the_checkpoint_encoder(tmp_path):
    from model.datasets import ClipDataset, ClipRecord, register_dataset
    from model.train import load_features, score

    rng = np.random.default_rng(0)
    clips = {f"c{i}": rng.integers(0, 256, (6, 32, 32, 3), dtype=np.uint8) for i in range(4)}
    records = [ClipRecord(f"c{i}", i % 2, 4, tmp_path / f"c{i}") for i in range(4)]

    def factory(path, split="test", **_):
        return ClipDataset("frames-test", path, split, records, lambda r: clips[r.id], 10.0, None)

    register_dataset("frames-test", factory)
    torch.manual_seed(0)
    model = DualBranchModel(DualBranchConfig(input_dim=1024, hidden_dim=32, num_heads=4, window=4, text_dim=8),
                            torch.randn(2, 8)).eval()
    enc = SimCNNEncoder(seed=2)
    path = save_checkpoint(tmp_path / "f", model, {"encoder": {"name": "simcnn", "dim": 1024}, "fps": 10,
                                                    "text_bank": {"hash": "h"}}, encoder_state=enc.state_dict())
    result = evaluate_checkpoint(path, f"frames-test:{tmp_path}", modes=("seconds",))
    direct = score(model, load_features(factory(tmp_path), encoder=enc), modes=("seconds",))
    # compared as JSON: an undefined value (e.g. the far view's TTA when no positive warns) is NaN, and NaN != NaN
    assert json.dumps(result["modes"], sort_keys=True) == json.dumps(direct, sort_keys=True)


def test_cli_train_eval_model_info(synthetic, tmp_path, capsys):
    root, bank = synthetic
    out = tmp_path / "cli.safetensors"
    assert main(["train", "--dataset", f"paper:{root / 'data'}", "--text-bank", str(bank), "--epochs", "1",
                 "--hidden-dim", "32", "--heads", "4", "--window", "8", "--val-fraction", "0.25",
                 "--out", str(out)]) == 0
    assert main(["eval", "--checkpoint", str(out), "--dataset", f"paper:{root / 'data'}", "--mode", "ustring",
                 "--far", "0.25", "--out", str(tmp_path / "m.json")]) == 0
    metrics = json.loads((tmp_path / "m.json").read_text())
    assert set(metrics["modes"]) == {"ustring"} and 0 <= metrics["modes"]["ustring"]["ap"] <= 1
    far = metrics["modes"]["ustring"]["far"]
    assert far["rate"] == 0.25 and far["far"] <= 0.25 and 0 <= far["recall"] <= 1
    assert "at 25.0% false alarms" in capsys.readouterr().out
    assert main(["eval", "--checkpoint", str(out), "--dataset", f"paper:{root / 'data'}", "--far", "1.5"]) == 2
    assert "--far" in capsys.readouterr().err
    assert main(["model-info", str(out), "--steps", "5"]) == 0
    assert "FLOPs per frame" in capsys.readouterr().out
    assert main(["eval", "--checkpoint", str(bank), "--dataset", f"paper:{root / 'data'}"]) == 2
    assert main(["eval", "--checkpoint", str(out), "--dataset", "nowhere"]) == 2
    assert "KIND:PATH" in capsys.readouterr().err


def test_text_loss_off_holds_the_mil_loss_at_zero():
    """The text-branch ablation: L_mil contributes nothing, the other two losses are untouched."""
    from model.dual_branch import DualBranchConfig, DualBranchModel
    from model.losses import LearnedLossWeights
    from model.train import compute_losses

    torch.manual_seed(0)
    model = DualBranchModel(DualBranchConfig(input_dim=D, hidden_dim=16, num_heads=2, window=8, text_dim=8, dropout=0.0),
                            torch.randn(2, 8))
    weights = LearnedLossWeights()
    feats = torch.randn(4, T, D)
    lengths = torch.full((4,), T)
    labels = torch.tensor([1, 0, 1, 0])
    toas = torch.tensor([15, T + 1, 12, T + 1])
    _, with_text = compute_losses(model, weights, feats, lengths, labels, toas, 10.0, 5)
    _, without = compute_losses(model, weights, feats, lengths, labels, toas, 10.0, 5, text_loss=False)
    assert with_text[2] > 0 and without[2] == 0
    assert torch.equal(with_text[:2], without[:2])


def test_modality_dropout_zeroes_whole_clips_of_one_input_and_is_seeded():
    """Per clip and per input: the frame features of a dropped clip are zero at every frame, its slots lose only
    the appearance columns (geometry and the rest kept), the inputs are not modified, and the draws follow the
    generator (same seed, same pattern); p = 0 returns the very tensors."""
    from model.train import drop_modalities

    feats = torch.ones(64, 5, 3)
    objects = torch.ones(64, 5, 2, 8)
    cols = slice(2, 6)
    f1, o1 = drop_modalities(feats, objects, 0.5, np.random.default_rng(7), cols)
    f2, o2 = drop_modalities(feats, objects, 0.5, np.random.default_rng(7), cols)
    assert torch.equal(f1, f2) and torch.equal(o1, o2)
    assert feats.eq(1).all() and objects.eq(1).all()  # inputs untouched
    frame_dropped = f1.eq(0).all(dim=(1, 2))
    assert (frame_dropped | f1.eq(1).all(dim=(1, 2))).all()  # whole clips, never single frames
    app_dropped = o1[..., cols].eq(0).all(dim=(1, 2, 3))
    assert (app_dropped | o1[..., cols].eq(1).all(dim=(1, 2, 3))).all()
    assert o1[..., :2].eq(1).all() and o1[..., 6:].eq(1).all()  # geometry and what follows the appearance kept
    assert 16 < int(frame_dropped.sum()) < 48 and 16 < int(app_dropped.sum()) < 48  # about half, independently
    assert not torch.equal(frame_dropped, app_dropped)
    assert drop_modalities(feats, objects, 0.0, np.random.default_rng(7), cols) == (feats, objects)
    with pytest.raises(InputError, match="modality_dropout"):
        TrainConfig(dataset="sim:x", out="x.safetensors", modality_dropout=1.0)


def test_mirror_batch_mirrors_whole_clips_and_is_seeded():
    """About half the clips of a batch become their mirror image (lateral columns negated, indicators swapped), the
    others stay as they were, every frame and slot of a clip alike; the draws follow the generator."""
    from model.objects import mirror_slots
    from model.train import mirror_batch

    objects = torch.randn(64, 5, 3, 12)
    first = mirror_batch(objects, np.random.default_rng(3))
    assert torch.equal(first, mirror_batch(objects, np.random.default_rng(3)))
    kept = (first == objects).flatten(1).all(1)
    flipped = (first == mirror_slots(objects)).flatten(1).all(1)
    assert (kept ^ flipped).all()  # each clip wholly one or the other
    assert 16 < int(flipped.sum()) < 48


def _sensor_data(root, n=12):
    from model_support import write_sim_clip

    (root / "train").mkdir(parents=True)
    for i in range(n):
        write_sim_clip(root / "train", f"c{i:02d}", i, t=8)


def _train_sensor(tmp_path, bank, name, epochs, **options):
    """A small model trained on the ``sensor`` slots of :func:`_sensor_data` under ``tmp_path / "sim"``."""
    return train(TrainConfig(dataset=f"sim:{tmp_path / 'sim'}", out=tmp_path / name, text_bank=bank, epochs=epochs,
                             hidden_dim=16, num_heads=2, window=4, val_fraction=0.25, progress=False,
                             dataset_kwargs={"objects": "sensor"}, **{"frame_features": False, **options}))


def test_mirror_training_is_seeded_and_needs_sensor_layout_slots(synthetic, tmp_path):
    """``mirror`` trains on sensor-layout slots (deterministic, another model than without it, recorded in the
    checkpoint; left out of the stored config when off, as before it existed); on frame features it is one
    InputError naming the field."""
    root, bank = synthetic
    _sensor_data(tmp_path / "sim")

    def run(mirror, name):
        return _train_sensor(tmp_path, bank, name, 2, mirror=mirror)

    on = run(True, "on.safetensors")
    assert run(True, "on.safetensors").read_bytes() == on.read_bytes()
    assert read_metadata(on)["train"]["mirror"] is True
    off = run(False, "off.safetensors")
    assert "mirror" not in read_metadata(off)["train"]
    a, b = load_checkpoint(on).model.state_dict(), load_checkpoint(off).model.state_dict()
    assert any(not torch.equal(a[k], b[k]) for k in a)
    # the objects recipe's setting: frame_features left on, but the objects-only clips carry T×0 frame features
    run_default = _train_sensor(tmp_path, bank, "default.safetensors", 1, mirror=True, frame_features=True)
    assert load_checkpoint(run_default).model.config.input_dim == 0
    with pytest.raises(InputError, match="mirror needs object slots") as err:
        train(replace(_config(root, bank, tmp_path / "x.safetensors", epochs=1), mirror=True))
    assert err.value.field == "mirror"


def test_mirror_refuses_a_model_that_reads_frame_features(synthetic, tmp_path):
    """A model that reads frame features cannot train on mirror images (a frame feature has no mirror image): one
    InputError naming ``mirror``. Whether it reads them is the dataset's question too: T×0 features read none."""
    from model.datasets import get_dataset
    from model.train import _check_sensor_layout, _reads_frame_features

    root, bank = synthetic
    _sensor_data(tmp_path / "sim")
    sensor = get_dataset("sim", tmp_path / "sim", "train", objects="sensor")
    config = replace(_config(root, bank, tmp_path / "x.safetensors", epochs=1), mirror=True)
    paper = get_dataset("paper", root / "data", "train")
    assert _reads_frame_features(config, paper, None)
    assert not _reads_frame_features(config, sensor, None)
    assert not _reads_frame_features(replace(config, frame_features=False), paper, None)
    with pytest.raises(InputError, match="mirror needs frame_features: false") as err:
        _check_sensor_layout(config, sensor, True, "clips")
    assert err.value.field == "mirror"


def test_kinematics_training_is_recorded_and_needs_sensor_layout_slots(synthetic, tmp_path):
    """``kinematics`` trains a model whose slot embedding reads the kinematic columns: recorded in the checkpoint's
    train block and model config, rebuilt on load (and left out, the config False, when off); on a dataset without
    sensor-layout slots it is one InputError naming the field."""
    root, bank = synthetic
    _sensor_data(tmp_path / "sim")

    def run(kinematics, name):
        return _train_sensor(tmp_path, bank, name, 1, kinematics=kinematics)

    on, off = run(True, "on.safetensors"), run(False, "off.safetensors")
    assert read_metadata(on)["train"]["kinematics"] is True and "kinematics" not in read_metadata(off)["train"]
    model_on, model_off = load_checkpoint(on).model, load_checkpoint(off).model
    assert model_on.config.kinematics and model_on.objects.kinematics
    assert not model_off.config.kinematics
    assert model_on.objects.embed[0].in_features > model_off.objects.embed[0].in_features
    with pytest.raises(InputError, match="kinematics needs object slots") as err:
        train(replace(_config(root, bank, tmp_path / "x.safetensors", epochs=1), kinematics=True))
    assert err.value.field == "kinematics"
