"""The ensemble of Dual-Branch models: every read-out is the members' mean, batch and streaming; checkpoints of K
members round-trip; training K members keeps member 0 the single model's and shares its validation split."""

import json
import math

import numpy as np
import pytest
import torch
from model_support import write_paper_split

from envs.errors import InputError
from model.checkpoint import load_checkpoint, read_metadata, save_checkpoint
from model.datasets import get_dataset
from model.dual_branch import DualBranchConfig, DualBranchModel
from model.ensemble import DualBranchEnsemble
from model.textbank import TextBank
from model.train import TrainConfig, load_features, predict, resume_model, score, stratified_split, train

torch.set_num_threads(1)
F = 9
CFG = DualBranchConfig(input_dim=0, hidden_dim=32, num_heads=4, window=6, text_dim=12, num_classes=3, object_dim=F,
                       aux_dim=3, kinematics=True)


def _members(k: int = 3) -> list[DualBranchModel]:
    text = torch.randn(3, 12, generator=torch.Generator().manual_seed(5))
    out = []
    for seed in range(k):
        torch.manual_seed(seed)
        out.append(DualBranchModel(CFG, text).eval())
    return out


def _slots(frames: int, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    obj = torch.zeros(1, frames, 5, F)
    obj[:, :, :3] = torch.randn(1, frames, 3, F, generator=g)
    obj[:, :, :3, 0] = 1.0
    obj[0, 4] = 0.0  # a frame without objects
    return obj


def test_batch_read_outs_are_the_members_means():
    members = _members()
    ens = DualBranchEnsemble(members).eval()
    obj = _slots(15)
    with torch.no_grad():
        outs = [m(None, obj) for m in members]
        got = ens(None, obj)
    want = sum(o.probs for o in outs) / 3
    assert torch.allclose(got.probs, want, atol=1e-6)
    # the logits are those of the mean probability: anything that reads σ(z₁ − z₀) sees it
    assert torch.allclose(torch.sigmoid(got.logits[..., 1] - got.logits[..., 0]), want, atol=1e-6)
    for name in ("within_1s", "within_2s", "within_3s"):
        assert torch.allclose(got.readout(name), sum(o.readout(name) for o in outs) / 3, atol=1e-6)
    assert torch.allclose(got.similarities, sum(o.similarities for o in outs) / 3, atol=1e-6)
    assert ens.threshold_probability == pytest.approx(sum(m.threshold_probability for m in members) / 3)
    assert float(torch.sigmoid(ens.tau)) == pytest.approx(ens.threshold_probability)


def test_streaming_equals_the_batch_mean_beyond_the_window():
    ens = DualBranchEnsemble(_members()).eval()
    obj = _slots(3 * CFG.window + 2, seed=1)
    with torch.no_grad():
        batch = ens(None, obj)
    ens.reset()
    for t in range(obj.shape[1]):
        prob, sims = ens.step(None, obj[0, t])
        assert abs(prob - float(batch.probs[0, t])) < 1e-5
        assert torch.allclose(sims, batch.similarities[0, t], atol=1e-5)
        assert abs(ens.readout_probability("within_2s") - float(batch.readout("within_2s")[0, t])) < 1e-5


def test_members_must_share_shape_and_bank():
    a, b = _members(2)
    with pytest.raises(ValueError, match="at least two"):
        DualBranchEnsemble([a])
    other = DualBranchModel(DualBranchConfig(**{**CFG.to_dict(), "hidden_dim": 64}), a.text_embeddings)
    with pytest.raises(ValueError, match="another configuration"):
        DualBranchEnsemble([a, other])
    with pytest.raises(ValueError, match="another text bank"):
        DualBranchEnsemble([a, DualBranchModel(CFG, torch.zeros(3, 12))])


def _meta() -> dict:
    return {"encoder": {"name": None, "dim": 0}, "fps": 20.0,
            "text_bank": {"hash": "0" * 64, "encoder": "test", "classes": ["a", "b", "c"]}}


def test_checkpoint_of_members_round_trips_and_refuses_broken_ones(tmp_path):
    from safetensors.torch import load_file, save_file

    ens = DualBranchEnsemble(_members())
    path = save_checkpoint(tmp_path / "ens.safetensors", ens, _meta())
    meta = read_metadata(path)
    assert meta["members"] == 3 and meta["threshold"]["probability"] == pytest.approx(ens.threshold_probability)
    back = load_checkpoint(path).model
    assert isinstance(back, DualBranchEnsemble) and len(back.members) == 3
    obj = _slots(8)
    with torch.no_grad():
        assert torch.equal(back(None, obj).probs, ens.eval()(None, obj).probs)
    tensors = load_file(str(path))

    def write(name, tensors, meta):
        save_file(tensors, str(tmp_path / name), metadata={"testbed": json.dumps(meta)})
        return tmp_path / name

    lost = {k: v for k, v in tensors.items() if not k.startswith("model.members.2.")}
    with pytest.raises(InputError, match="no model.members.2.text_embeddings"):
        load_checkpoint(write("lost.safetensors", lost, meta))
    with pytest.raises(InputError, match="beyond the 2 members"):
        load_checkpoint(write("extra.safetensors", tensors, {**meta, "members": 2}))
    with pytest.raises(InputError, match="members must be a positive integer"):
        load_checkpoint(write("bad.safetensors", tensors, {**meta, "members": "3"}))
    with pytest.raises(InputError, match="no model.text_embeddings"):  # read as one model
        load_checkpoint(write("single.safetensors", tensors, {k: v for k, v in meta.items() if k != "members"}))


T, D = 20, 16


@pytest.fixture(scope="module")
def synthetic(tmp_path_factory):
    root = tmp_path_factory.mktemp("ens")
    write_paper_split(root / "data" / "training", 60, 0, frames=T, dim=D, onset=5, toa=15)
    write_paper_split(root / "data" / "testing", 30, 1, frames=T, dim=D, onset=5, toa=15)
    bank = TextBank(np.random.default_rng(2).normal(size=(2, 8)).astype(np.float32), ("non_accident", "accident"),
                    "test-vectors", "0" * 64).save(root / "bank.npz")
    return root, bank


def _config(root, bank, out, members):
    return TrainConfig(dataset=f"paper:{root / 'data'}", out=out, text_bank=bank, epochs=3, hidden_dim=32,
                       num_heads=4, window=8, val_fraction=0.25, progress=False, members=members, seed=4)


def test_training_members_keeps_member_zero_and_the_split(synthetic, tmp_path):
    root, bank = synthetic
    single = load_checkpoint(train(_config(root, bank, tmp_path / "one.safetensors", 1)))
    path = train(_config(root, bank, tmp_path / "three.safetensors", 3))
    ens = load_checkpoint(path)
    assert isinstance(ens.model, DualBranchEnsemble) and len(ens.model.members) == 3
    first = single.model.state_dict()
    assert all(torch.equal(v, first[k]) for k, v in ens.model.members[0].state_dict().items())
    others = ens.model.members[1].state_dict()
    assert not torch.equal(others["head.weight"], first["head.weight"])  # another draw
    records = ens.meta["metrics"]["members"]
    assert [r["seed"] for r in records] == [4, 5, 6]
    assert ens.meta["data"]["val_videos"] == single.meta["data"]["val_videos"]
    assert len(ens.meta["member_histories"]) == 2 and ens.meta["train"]["members"] == 3
    assert "members" not in single.meta["train"]  # one model: the field is left out (the old recipes' hash)
    # the stored validation metrics are the ensemble's on the shared split
    data = _features(root, "train")
    _, val_idx = stratified_split(data.labels.numpy(), 0.25, 4)
    stored = ens.meta["metrics"]["val"]["seconds"]
    assert score(ens.model, data, val_idx, ("seconds",))["seconds"]["mtta"] == pytest.approx(stored["mtta"])
    assert score(ens.model.members[0], data, val_idx, ("seconds",))["seconds"]["mtta"] == \
        pytest.approx(single.meta["metrics"]["val"]["seconds"]["mtta"])
    # the same config trains the same bytes
    assert train(_config(root, bank, path, 3)).read_bytes() == path.read_bytes()
    with pytest.raises(InputError, match="cannot be resumed"):
        resume_model(path)
    with pytest.raises(InputError, match="members must be 1"):
        train(TrainConfig(**{**_config(root, bank, tmp_path / "r.safetensors", 2).__dict__,
                             "resume_from": tmp_path / "one.safetensors"}))
    with pytest.raises(InputError, match="members"):
        _config(root, bank, tmp_path / "z.safetensors", 0)
    assert math.isfinite(float(predict(ens.model, _features(root, "test"))[0].max()))


def _features(root, split):
    return load_features(get_dataset("paper", root / "data", split))


def test_cli_trains_an_ensemble_that_eval_and_model_info_read(synthetic, tmp_path, capsys):
    from testbed.cli import main

    root, bank = synthetic
    out = tmp_path / "cli.safetensors"
    args = ["train", "--dataset", f"paper:{root / 'data'}", "--text-bank", str(bank), "--epochs", "1",
            "--hidden-dim", "32", "--heads", "4", "--window", "8", "--val-fraction", "0.25", "--out", str(out)]
    assert main([*args, "--members", "2"]) == 0
    assert read_metadata(out)["members"] == 2
    assert main(["eval", "--checkpoint", str(out), "--dataset", f"paper:{root / 'data'}", "--mode", "seconds"]) == 0
    assert main(["model-info", str(out), "--steps", "5"]) == 0
    assert "│ ensemble" in capsys.readouterr().out  # the member count has its own row
    assert main([*args, "--members", "0"]) == 2
    assert "members" in capsys.readouterr().err
