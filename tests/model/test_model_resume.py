"""Resuming training from a checkpoint with a grown text bank (issue 7's self-improving loop), and C > 2 banks.

Tiny synthetic paper-format clips and fake text banks built directly (no MiniLM), one thread.
"""

import hashlib

import numpy as np
import pytest
import torch
from model_support import write_paper_split

from envs.errors import InputError
from model.checkpoint import load_checkpoint, read_metadata
from model.dual_branch import DualBranchConfig, DualBranchModel
from model.losses import LearnedLossWeights
from model.textbank import TextBank
from model.train import FeatureSet, TrainConfig, compute_losses, resume_model, stratified_split, train
from testbed.cli import main

torch.set_num_threads(1)
T, D, E = 16, 12, 8
PER_TYPE = ("non_accident", "accident", "accident:rear_end", "accident:side_swipe")


def _write_split(folder, n, seed):
    write_paper_split(folder, n, seed, frames=T, dim=D, onset=4, toa=12)


def _bank(names, dim=E, encoder="test-vectors", seed=2):
    x = np.random.default_rng(seed).normal(size=(len(names), dim)).astype(np.float32)
    return TextBank(x, tuple(names), encoder, hashlib.sha256(f"{names}{dim}{encoder}{seed}".encode()).hexdigest())


def _config(root, out, bank, epochs, resume=None):
    return TrainConfig(dataset=f"paper:{root / 'data'}", out=out, text_bank=bank, epochs=epochs, hidden_dim=16,
                       num_heads=2, window=6, val_fraction=0.25, batch_size=6, progress=False, resume_from=resume)


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("resume")
    _write_split(root / "data" / "training", 24, 0)
    banks = {"two": _bank(("non_accident", "accident")).save(root / "two.npz"),
             "grown": _bank(PER_TYPE, seed=3).save(root / "grown.npz"),
             "wide": _bank(PER_TYPE, dim=E + 4).save(root / "wide.npz"),
             "other": _bank(("non_accident", "accident"), encoder="openclip:ViT-B-32").save(root / "other.npz")}
    parent = train(_config(root, root / "parent.safetensors", banks["two"], epochs=3))
    return root, banks, parent


def _val_batch(root):
    """The validation batch a run on ``root`` uses (same seed and fraction as :func:`_config`)."""
    from model.datasets import get_dataset
    from model.train import load_features

    data: FeatureSet = load_features(get_dataset("paper", root / "data", "train"))
    _, val = stratified_split(data.labels.numpy(), 0.25, 0)
    return data, data.batch(val)


def test_resume_starts_from_the_parent_weights(setup):
    root, banks, parent = setup
    data, batch = _val_batch(root)
    ckpt = load_checkpoint(parent)
    weights = LearnedLossWeights()
    weights.load_state_dict(ckpt.loss_state)
    with torch.no_grad():
        before = compute_losses(ckpt.model.eval(), weights, *batch, data.fps, 20)
        resumed = resume_model(parent)
        after = compute_losses(resumed.model.eval(), resumed.loss_weights, *batch, data.fps, 20)
        torch.manual_seed(0)
        fresh = DualBranchModel(ckpt.model.config, ckpt.model.text_embeddings).eval()
        fresh_parts = compute_losses(fresh, LearnedLossWeights(), *batch, data.fps, 20)[1]
    torch.testing.assert_close(after[0], before[0], rtol=1e-6, atol=1e-6)
    torch.testing.assert_close(after[1], before[1], rtol=1e-6, atol=1e-6)
    assert abs(float(fresh_parts.sum() - after[1].sum())) > 1e-2  # not a fresh initialisation

    out = train(_config(root, root / "child.safetensors", None, epochs=1, resume=parent))
    meta, pmeta = read_metadata(out), read_metadata(parent)
    best = pmeta["history"][pmeta["metrics"]["best_epoch"] - 1]
    # the recorded start loss is the parent's final (selected-epoch) validation loss on the same batch
    assert meta["resume"]["start_val_loss"] == pytest.approx(best["val_loss"], rel=1e-5)
    assert meta["resume"]["text_bank_swapped"] is False
    assert meta["resume"]["parent_text_bank_hash"] == meta["resume"]["text_bank_hash"] == pmeta["text_bank"]["hash"]
    assert meta["resume"]["parent_sha256"] == hashlib.sha256(parent.read_bytes()).hexdigest()
    assert meta["config"] == pmeta["config"]  # the parent's shape, whatever the config's defaults say


def test_bank_swap_replaces_x_keeps_weights_and_records_both_hashes(setup):
    root, banks, parent = setup
    resumed = resume_model(parent, banks["grown"])
    old = load_checkpoint(parent).model
    grown = TextBank.load(banks["grown"])
    assert resumed.model.config.num_classes == 4
    assert torch.equal(resumed.model.text_embeddings, torch.from_numpy(grown.embeddings))
    for name, value in old.state_dict().items():
        if name != "text_embeddings":
            assert torch.equal(resumed.model.state_dict()[name], value), name

    out = root / "swapped.safetensors"
    first = train(_config(root, out, banks["grown"], epochs=1, resume=parent)).read_bytes()
    assert train(_config(root, out, banks["grown"], epochs=1, resume=parent)).read_bytes() == first  # deterministic
    ckpt = load_checkpoint(out)
    r = ckpt.meta["resume"]
    assert torch.equal(ckpt.model.text_embeddings, torch.from_numpy(grown.embeddings))
    assert ckpt.meta["text_bank"] == {"hash": grown.content_hash, "encoder": "test-vectors", "classes": list(PER_TYPE)}
    assert r["text_bank_swapped"] is True and r["text_bank_hash"] == grown.content_hash
    assert r["parent_text_bank_hash"] == TextBank.load(banks["two"]).content_hash
    assert r["parent_sha256"] == hashlib.sha256(parent.read_bytes()).hexdigest()
    assert ckpt.meta["train"]["resume_from"] == str(parent)


def test_per_type_bank_trains_and_streams_like_the_batch(setup):
    root, banks, _ = setup
    out = train(_config(root, root / "c4.safetensors", banks["grown"], epochs=2))
    model = load_checkpoint(out).model
    assert model.config.num_classes == 4 and read_metadata(out)["text_bank"]["classes"] == list(PER_TYPE)
    x = torch.randn(T, D)
    with torch.no_grad():
        batch = model(x[None])
    model.reset()
    steps = [model.step(f) for f in x]
    np.testing.assert_allclose([p for p, _ in steps], batch.probs[0].numpy(), atol=1e-5)
    np.testing.assert_allclose(torch.stack([s for _, s in steps]).numpy(), batch.similarities[0].numpy(), atol=1e-5)


def test_incompatible_bank_is_an_input_error(setup):
    root, banks, parent = setup
    with pytest.raises(InputError, match=r"wide\.npz: text_bank: the bank holds 12-d .* takes 8-d"):
        resume_model(parent, banks["wide"])
    with pytest.raises(InputError, match=r"other\.npz: text_bank: .*encoded with openclip:ViT-B-32"):
        train(_config(root, root / "x.safetensors", banks["other"], epochs=1, resume=parent))
    with pytest.raises(ValueError, match="C×8"):
        load_checkpoint(parent).model.with_text_embeddings(torch.zeros(3, 5))


def test_corrupt_or_missing_parent_is_an_input_error(setup, tmp_path):
    root, banks, parent = setup
    broken = tmp_path / "broken.safetensors"
    broken.write_bytes(parent.read_bytes()[:400])
    for bad in (broken, tmp_path / "missing.safetensors"):
        with pytest.raises(InputError, match=bad.name):
            train(_config(root, tmp_path / "o.safetensors", None, epochs=1, resume=bad))
    (tmp_path / "junk.safetensors").write_bytes(b"\x00" * 64)
    with pytest.raises(InputError, match="not a safetensors checkpoint"):
        resume_model(tmp_path / "junk.safetensors")


def test_dataset_of_another_shape_is_an_input_error(setup, tmp_path):
    root, banks, parent = setup
    other = tmp_path / "other"
    rng = np.random.default_rng(0)
    (other / "data" / "training").mkdir(parents=True)
    for i in range(8):
        np.savez(other / "data" / "training" / f"v{i}.npz", ffeat=rng.normal(size=(T, D + 1)).astype(np.float32),
                 label=np.array(i % 2), toa=np.array(10 if i % 2 else T + 1))
    with pytest.raises(InputError, match=r"features are 13-d but .* expects 12-d"):
        train(_config(other, tmp_path / "o.safetensors", None, epochs=1, resume=parent))


def test_cli_resume_with_a_grown_bank(setup, tmp_path, capsys):
    root, banks, parent = setup
    out = tmp_path / "cli.safetensors"
    args = ["train", "--dataset", f"paper:{root / 'data'}", "--epochs", "1", "--val-fraction", "0.25",
            "--batch-size", "6", "--resume", str(parent), "--out", str(out)]
    assert main(args + ["--text-bank", str(banks["grown"])]) == 0
    assert "resumed from" in capsys.readouterr().out
    assert read_metadata(out)["resume"]["text_bank_swapped"] is True
    assert main(args + ["--text-bank", str(banks["wide"])]) == 2
    assert "wide.npz: text_bank:" in capsys.readouterr().err


def test_with_text_embeddings_is_exact_for_the_shared_rows():
    """Swapping in a bank that keeps the old rows and adds one leaves the old rows' similarities unchanged."""
    torch.manual_seed(0)
    model = DualBranchModel(DualBranchConfig(input_dim=D, hidden_dim=16, num_heads=2, window=4, text_dim=E,
                                             dropout=0.0), torch.randn(2, E)).eval()
    grown = model.with_text_embeddings(torch.cat([model.text_embeddings, torch.randn(1, E)])).eval()
    x = torch.randn(1, T, D)
    with torch.no_grad():
        a, b = model(x), grown(x)
    torch.testing.assert_close(b.probs, a.probs)
    torch.testing.assert_close(b.similarities[..., 0], a.similarities[..., 0])
    torch.testing.assert_close(b.similarities[..., 1], a.similarities[..., 1])
