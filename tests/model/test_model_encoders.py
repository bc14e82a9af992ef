"""Frame and text encoders: real loading code on weights the tests create in the real key layouts; MiniLM for real."""

import json

import numpy as np
import pytest
import torch

from envs.errors import InputError
from model.encoders import compute
from model.encoders.crop import CropCNN, CropEncoder
from model.encoders.frame import IMAGENET_MEAN, IMAGENET_STD, SimCNN, SimCNNEncoder, Vgg16Fc7, get_frame_encoder
from model.encoders.text import get_text_encoder
from model.objects import CROP_PX
from model.textbank import DEFAULT_REPORTS, TextBank, build_text_bank

torch.set_num_threads(1)


@pytest.mark.slow
def test_vgg16_loads_torchvision_layout_and_returns_fc7(tmp_path):
    from torchvision.models import vgg16

    with torch.device("meta"):
        shapes = {k: v.shape for k, v in vgg16().state_dict().items()}
    state = {k: torch.zeros(s) for k, s in shapes.items()}
    state["classifier.3.bias"] = torch.arange(4096, dtype=torch.float32)  # fc7 bias; every weight 0
    path = tmp_path / "vgg16-397923af.pth"
    torch.save(state, path)
    enc = get_frame_encoder("vgg16", path)
    frame = np.full((60, 80, 3), 128, np.uint8)
    out = enc.encode(frame)
    # all weights zero: fc7 (before its ReLU) is exactly its bias, whatever the image
    assert out.shape == (1, 4096)
    np.testing.assert_array_equal(out[0], np.arange(4096, dtype=np.float32))


def test_vgg16_preprocessing_resizes_crops_and_normalises():
    enc = Vgg16Fc7.__new__(Vgg16Fc7)  # preprocessing only: no weights needed
    x = enc.preprocess(np.full((300, 400, 3), (0, 128, 255), np.uint8)[None])
    assert tuple(x.shape) == (1, 3, 224, 224)
    expected = (np.array([0, 128, 255]) / 255.0 - IMAGENET_MEAN) / IMAGENET_STD
    np.testing.assert_allclose(x[0, :, 100, 100].numpy(), expected, rtol=1e-5)


def test_vgg16_missing_or_wrong_weights(tmp_path):
    with pytest.raises(InputError, match="VGG-16 weights not found"):
        get_frame_encoder("vgg16", tmp_path / "nope.pth")
    bad = tmp_path / "bad.pth"
    torch.save({"features.0.weight": torch.zeros(3)}, bad)
    with pytest.raises(InputError, match="do not fit VGG"):
        get_frame_encoder("vgg16", bad)


def test_simcnn_is_deterministic_and_sized():
    frames = np.random.default_rng(0).integers(0, 256, (2, 90, 120, 3), dtype=np.uint8)
    a, b = SimCNNEncoder().encode(frames), SimCNNEncoder().encode(frames)
    assert a.shape == (2, 1024) and a.dtype == np.float32
    assert a.tobytes() == b.tobytes()
    assert not np.allclose(a, SimCNNEncoder(seed=1).encode(frames))
    assert not np.allclose(a[0], a[1])


def test_simcnn_weights_roundtrip(tmp_path):
    from safetensors.torch import save_file

    enc = SimCNNEncoder(seed=3)
    save_file(enc.state_dict(), str(tmp_path / "simcnn.safetensors"))
    frame = np.zeros((112, 112, 3), np.uint8)
    loaded = get_frame_encoder("simcnn", tmp_path / "simcnn.safetensors")
    np.testing.assert_array_equal(loaded.encode(frame), enc.encode(frame))


@pytest.fixture(scope="module")
def tiny_clip(tmp_path_factory):
    """A tiny open_clip CLIP config registered under a test name (OpenAI key layout, widths multiple of 64)."""
    import open_clip

    folder = tmp_path_factory.mktemp("clipcfg")
    cfg = {"embed_dim": 32, "quick_gelu": True,
           "vision_cfg": {"image_size": 32, "layers": 1, "width": 64, "patch_size": 16},
           "text_cfg": {"context_length": 77, "vocab_size": 49408, "width": 64, "heads": 1, "layers": 1}}
    (folder / "tiny-test-clip.json").write_text(json.dumps(cfg))
    open_clip.add_model_config(folder / "tiny-test-clip.json")
    return "tiny-test-clip"


@pytest.mark.slow
def test_openclip_file_matches_direct_encoding(tiny_clip, tmp_path):
    import open_clip

    torch.manual_seed(0)
    model = open_clip.create_model(tiny_clip, pretrained=None).eval()
    path = tmp_path / "tiny.pt"
    torch.save(model.state_dict(), path)
    enc = get_text_encoder(f"openclip:{tiny_clip}:{path}")
    text = "the lead car brakes hard in the rain"
    with torch.no_grad():
        direct = torch.nn.functional.normalize(model.encode_text(open_clip.get_tokenizer(tiny_clip)([text])), dim=-1)
    np.testing.assert_allclose(enc.encode([text])[0], direct[0].numpy(), atol=1e-5)
    long_text = " ".join(["the truck ahead slows down suddenly"] * 30)  # > 75 tokens: several chunks, max-pooled
    assert len(enc._chunks(long_text)) == -(-len(enc._tok.encode(long_text)) // 75)
    assert np.linalg.norm(enc.encode([long_text])[0]) == pytest.approx(1.0, abs=1e-5)


def test_longclip_checkpoint_folds_positional_tables(tiny_clip, tmp_path):
    import open_clip

    torch.manual_seed(1)
    model = open_clip.create_model(tiny_clip, pretrained=None, force_context_length=248, force_quick_gelu=True)
    state = model.state_dict()
    pos, res = torch.randn(248, 64), torch.randn(248, 64)
    state["positional_embedding"], state["positional_embedding_res"] = pos, res  # Long-CLIP's two tables
    path = tmp_path / "longclip-tiny.pt"
    torch.save(state, path)
    enc = get_text_encoder(f"longclip:{tiny_clip}:{path}")
    assert enc.context_length == 248
    folded = enc._model.positional_embedding.detach()
    assert torch.equal(folded[:20], pos[:20]) and torch.equal(folded[20:], res[20:])
    words = ["vehicle"] * 150  # 150 tokens: one 248-token chunk; a change at token 120 must matter
    changed = words.copy()
    changed[120] = "pedestrian"
    a, b = enc.encode([" ".join(words), " ".join(changed)])
    assert len(enc._chunks(" ".join(words))) == 1 and not np.allclose(a, b)
    del state["positional_embedding_res"]
    torch.save(state, path)
    with pytest.raises(InputError, match="positional_embedding_res"):
        get_text_encoder.__wrapped__(f"longclip:{tiny_clip}:{path}")


def test_unknown_text_encoder():
    with pytest.raises(InputError, match="unknown text encoder"):
        get_text_encoder("word2vec")


@pytest.fixture(scope="module")
def minilm_bank(tmp_path_factory):
    """The real MiniLM, loaded once for this module (about 6 s)."""
    cache = tmp_path_factory.mktemp("banks")
    return build_text_bank(DEFAULT_REPORTS, "minilm", cache_dir=cache), cache


@pytest.mark.slow
def test_minilm_bank_rows_and_semantics(minilm_bank):
    bank, _ = minilm_bank
    assert bank.embeddings.shape == (2, 384) and bank.class_names == ("non_accident", "accident")
    enc = get_text_encoder("minilm")
    crash = enc.encode(["The car rear-ended the stopped truck at speed."])[0]
    calm = enc.encode(["The car kept a safe distance and drove on calmly."])[0]
    x = bank.embeddings / np.linalg.norm(bank.embeddings, axis=1, keepdims=True)
    assert x[1] @ crash > x[0] @ crash and x[0] @ calm > x[1] @ calm
    long_report = " ".join(DEFAULT_REPORTS["accident"] * 12)  # > 256 tokens: chunked
    assert len(enc._chunks(long_report)) > 1


def test_bank_cache_and_roundtrip(minilm_bank, tmp_path, monkeypatch):
    bank, cache = minilm_bank
    assert (cache / f"{bank.content_hash}.npz").is_file()
    import model.encoders.text as text

    monkeypatch.setattr(text, "get_text_encoder", lambda spec: pytest.fail("cache miss"))
    again = build_text_bank(DEFAULT_REPORTS, "minilm", cache_dir=cache)
    assert again.content_hash == bank.content_hash and np.array_equal(again.embeddings, bank.embeddings)
    loaded = TextBank.load(bank.save(tmp_path / "bank.npz"))
    assert np.array_equal(loaded.embeddings, bank.embeddings) and loaded.class_names == bank.class_names
    assert (loaded.encoder, loaded.content_hash) == ("minilm", bank.content_hash)
    # extra classes follow rows 0 and 1 whatever the dict order; a different corpus gets a different hash
    classes = {"rear_end": ["A rear-end crash."], "accident": ["A crash."], "non_accident": ["Calm driving."]}
    from model.textbank import _validate, content_hash

    assert list(_validate(classes)) == ["non_accident", "accident", "rear_end"]
    assert content_hash(_validate(classes), "minilm") != bank.content_hash


def test_bank_validation(tmp_path):
    with pytest.raises(InputError, match="missing class 'accident'"):
        build_text_bank({"non_accident": ["calm"]})
    with pytest.raises(InputError, match="rows 0 and 1"):
        TextBank(np.zeros((2, 3), np.float32), ("accident", "non_accident"), "minilm", "h")
    (tmp_path / "x.npz").write_bytes(b"junk")
    with pytest.raises(InputError, match="cannot read text bank"):
        TextBank.load(tmp_path / "x.npz")


@pytest.fixture(scope="module")
def vgg16_synthetic(tmp_path_factory):
    """torchvision's seeded VGG-16 initialisation in its real key layout, and two frames to encode."""
    from torchvision.models import vgg16

    torch.manual_seed(0)
    path = tmp_path_factory.mktemp("vgg") / "vgg16-397923af.pth"
    torch.save(vgg16(weights=None).state_dict(), path)
    rng = np.random.default_rng(0)
    frames = np.stack([np.clip(rng.normal(m, 40.0, (180, 240, 3)), 0, 255).astype(np.uint8) for m in (70.0, 160.0)])
    return path, frames


def _eager_fc7(path, frames):
    """The reference, built independently of the encoder: torchvision VGG-16, fp32, NCHW, up to fc7 (pre-ReLU)."""
    from torchvision.models import vgg16

    net = vgg16(weights=None)
    net.load_state_dict(torch.load(path, weights_only=True))
    net.classifier = net.classifier[:4]
    x = Vgg16Fc7.__new__(Vgg16Fc7).preprocess(frames)
    with torch.no_grad():
        return net.eval()(x).numpy()


@pytest.mark.slow
@pytest.mark.parametrize("precision", ["fp32", "bf16"])
def test_vgg16_optimised_matches_eager_fp32(vgg16_synthetic, precision):
    from model.encoders.compute import Compute

    path, frames = vgg16_synthetic
    ref = _eager_fc7(path, frames)
    enc = Vgg16Fc7(path, Compute("cpu", precision, channels_last=True))  # bf16 runs (emulated) on any CPU
    out = enc.encode(frames)
    assert out.dtype == np.float32 and out.shape == (2, 4096)
    cos = (out * ref).sum(1) / (np.linalg.norm(out, axis=1) * np.linalg.norm(ref, axis=1))
    assert cos.min() >= 0.999, cos
    assert not np.allclose(ref[0], ref[1])  # the frames differ: a constant output could not pass by accident
    assert enc.info() == {"encoder": "vgg16", "device": "cpu", "precision": precision, "channels_last": True}


def test_choose_compute_follows_the_hardware_and_the_environment(monkeypatch):
    from model.encoders import compute

    monkeypatch.delenv(compute.PRECISION_ENV, raising=False)
    monkeypatch.delenv(compute.DEVICE_ENV, raising=False)
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    monkeypatch.setattr(compute, "cpu_has_native_bf16", lambda: False)
    assert compute.choose_compute() == compute.Compute("cpu", "fp32", False)  # the eager reference itself
    monkeypatch.setattr(compute, "cpu_has_native_bf16", lambda: True)
    assert compute.choose_compute() == compute.Compute("cpu", "bf16", True)
    monkeypatch.setenv(compute.PRECISION_ENV, "fp32")
    assert compute.choose_compute().precision == "fp32"
    monkeypatch.setenv(compute.PRECISION_ENV, "int4")
    with pytest.raises(InputError, match="unknown precision"):
        compute.choose_compute()
    monkeypatch.delenv(compute.PRECISION_ENV)
    with pytest.raises(InputError, match="no GPU"):
        compute.choose_compute(device="cuda")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    monkeypatch.setattr(torch.cuda, "is_bf16_supported", lambda: False)
    assert compute.choose_compute() == compute.Compute("cuda", "fp16", True)
    assert compute.choose_compute(precision="fp32", device="cpu") == compute.Compute("cpu", "fp32", False)
    assert compute.choose_compute(precision="fp32", device="cuda") == compute.Compute("cuda", "fp32", True)


def test_small_cnns_stay_fp32_whatever_the_machine(monkeypatch):
    """The small CNNs' numbers must not move with the machine: fp32 channels-last, fixed, even where bf16 is native."""
    monkeypatch.setattr(compute, "cpu_has_native_bf16", lambda: True)
    assert SimCNNEncoder().info() == {"encoder": "simcnn", "device": "cpu", "precision": "fp32", "channels_last": True}
    assert compute.SMALL_CNN_COMPUTE == compute.Compute("cpu", "fp32", channels_last=True)


def test_small_cnns_channels_last_equal_the_plain_nchw_network():
    """The channels-last layout changes only the memory order: features equal plain NCHW eager fp32 within 1e-5."""
    rng = np.random.default_rng(3)
    frames = rng.integers(0, 256, (3, 224, 224, 3), dtype=np.uint8)
    enc = SimCNNEncoder(seed=4)
    plain = SimCNN().eval()
    plain.load_state_dict(enc.state_dict())
    with torch.no_grad():
        reference = plain(enc.preprocess(frames)).numpy()
    np.testing.assert_allclose(enc.encode(frames), reference, rtol=1e-5, atol=1e-5)
    crops = rng.integers(0, 256, (5, CROP_PX, CROP_PX, 3), dtype=np.uint8)
    crop_enc = CropEncoder(seed=4)
    plain_crop = CropCNN().eval()
    plain_crop.load_state_dict(crop_enc.state_dict())
    assert all(t.is_contiguous() for t in crop_enc.state_dict().values())  # safetensors needs plain layout
    with torch.no_grad():
        reference = plain_crop(CropEncoder.preprocess(crops)).numpy()
    np.testing.assert_allclose(crop_enc.encode(crops), reference, rtol=1e-5, atol=1e-5)
