"""The Dual-Branch model: causality, streaming = batch, losses on hand-computed examples, threshold self-calibration."""

import math

import numpy as np
import pytest
import torch

from model.dual_branch import DualBranchConfig, DualBranchModel
from model.losses import LearnedLossWeights, frame_time_loss, mil_loss, video_ce_loss

torch.set_num_threads(1)
CFG = DualBranchConfig(input_dim=24, hidden_dim=32, num_heads=4, window=6, text_dim=12, num_classes=3)


@pytest.fixture()
def model():
    torch.manual_seed(0)
    return DualBranchModel(CFG, torch.randn(3, 12)).eval()


def test_future_frames_do_not_change_past_outputs(model):
    x = torch.randn(2, 20, 24)
    y = x.clone()
    y[:, 9:] = torch.randn(2, 11, 24) * 5  # change every frame from 9 on
    with torch.no_grad():
        a, b = model(x), model(y)
    assert torch.equal(a.probs[:, :9], b.probs[:, :9])
    assert torch.equal(a.similarities[:, :9], b.similarities[:, :9])
    assert not torch.allclose(a.probs[:, 9:], b.probs[:, 9:])


def test_frame_order_matters(model):
    # the paper's attention has no positional information (a permutation permutes the outputs); ALiBi does
    x = torch.randn(1, 6, 24)
    with torch.no_grad():
        fwd = model(x).probs[0, -1]
        rev = model(x.flip(1).roll(1, dims=1)).probs[0, -1]  # same last frame, earlier frames reordered
    assert not torch.isclose(fwd, rev, atol=1e-6)


def test_streaming_equals_batch_beyond_the_window(model):
    x = torch.randn(1, 3 * CFG.window + 2, 24)  # the ring buffer wraps twice
    with torch.no_grad():
        batch = model(x)
    model.reset()
    for t in range(x.shape[1]):
        prob, sims = model.step(x[0, t])
        assert abs(prob - float(batch.probs[0, t])) < 1e-5
        assert torch.allclose(sims, batch.similarities[0, t], atol=1e-5)
        assert model._stream.cache.keys.shape[1] == CFG.window  # O(W·D) memory and work per step
    model.reset()
    assert abs(model.step(x[0, 0])[0] - float(batch.probs[0, 0])) < 1e-5  # reset forgets the past


def test_step_biases_are_minus_slope_times_each_slots_distance():
    # a hand-run ring: after frame n (0-based) the newest is in slot n % W, and slot j holds the frame written last
    # there, n - ((n - j) mod W) back, or nothing yet (infinitely far: -inf)
    attn = DualBranchModel(CFG, torch.randn(3, 12)).attention
    filling, full = attn.step_biases()
    w = CFG.window
    for n in range(3 * w):
        dist = torch.tensor([float((n - j) % w) if j <= n else math.inf for j in range(w)])
        expected = (-attn.slopes[:, None] * dist[None, :])[:, None, :]
        got = filling[n] if n < w else full[n % w]
        assert got.shape == (CFG.num_heads, 1, w) and torch.equal(got, expected)


def test_threshold_is_the_probability_of_tau(model):
    with torch.no_grad():
        model.tau.fill_(1.3)
    assert model.threshold_probability == pytest.approx(1 / (1 + math.exp(-1.3)))
    x = torch.randn(1, 5, 24)
    with torch.no_grad():
        out = model(x)
    decide_logits = out.adjusted_logits[..., 1] > out.adjusted_logits[..., 0]
    decide_prob = out.probs > model.threshold_probability
    assert torch.equal(decide_logits, decide_prob)


def test_video_ce_loss_takes_the_max_margin_before_toa():
    z1 = torch.tensor([[0.5, 2.0, 5.0], [-1.0, 0.3, -2.0]])
    logits = torch.stack([torch.zeros_like(z1), z1], dim=-1)
    loss = video_ce_loss(logits, torch.tensor([1, 0]), torch.tensor([2, 4]), torch.tensor([3, 3]))
    # positive: frames 0,1 (5.0 is at toa) → margin 2.0; negative: all frames → margin 0.3
    expected = (math.log(1 + math.exp(-2.0)) + math.log(1 + math.exp(0.3))) / 2
    assert float(loss) == pytest.approx(expected, rel=1e-6)


def test_frame_time_loss_weights_each_video_by_its_own_toa():
    logits = torch.zeros(3, 3, 2)  # CE = log 2 everywhere
    labels, toas, lengths = torch.tensor([1, 1, 0]), torch.tensor([1, 3, 4]), torch.tensor([3, 3, 3])
    loss = frame_time_loss(logits, labels, toas, lengths, fps=1.0)
    # toa 1: weights 1,1,1; toa 3: e^-2, e^-1, 1; negative: 1,1,1 — over 9 frames
    expected = math.log(2) * (3 + math.exp(-2) + math.exp(-1) + 1 + 3) / 9
    assert float(loss) == pytest.approx(expected, rel=1e-6)


def test_frame_time_loss_ignores_padding():
    logits = torch.zeros(1, 4, 2)
    logits[0, 3] = torch.tensor([5.0, -5.0])  # padding frame with a huge loss
    loss = frame_time_loss(logits, torch.tensor([0]), torch.tensor([4]), torch.tensor([3]), fps=10.0)
    assert float(loss) == pytest.approx(math.log(2), rel=1e-6)


def test_mil_loss_top_k_mean_and_accident_rows():
    sims = torch.tensor([[[1.0, 0.0], [2.0, 4.0], [3.0, 2.0]]])  # T=3, C=2; top-2 means: 2.5 and 3.0
    loss = mil_loss(sims, torch.tensor([1]), torch.tensor([3]), k=2)
    assert float(loss) == pytest.approx(math.log(1 + math.exp(-0.5)), rel=1e-6)
    sims3 = torch.tensor([[[1.0, 0.0, 2.0]]])  # T=1 → k=1; positive = any accident row (1 or 2)
    loss3 = mil_loss(sims3, torch.tensor([1]), torch.tensor([1]), k=20)
    expected = -math.log((math.exp(0.0) + math.exp(2.0)) / (math.exp(1.0) + math.exp(0.0) + math.exp(2.0)))
    assert float(loss3) == pytest.approx(expected, rel=1e-6)


def test_threshold_gradient_self_calibrates(model):
    x = torch.randn(4, 8, 24)
    model.train()
    model.dropout.p = 0.0
    # all negatives: dL/dτ = mean(0 - p) < 0, so gradient descent raises τ (over-confident → higher threshold)
    out = model(x)
    frame_time_loss(out.adjusted_logits, torch.zeros(4), torch.full((4,), 9), torch.full((4,), 8), 10.0).backward()
    p = torch.sigmoid(out.adjusted_logits[..., 1] - out.adjusted_logits[..., 0]).detach()
    assert float(model.tau.grad) == pytest.approx(-float(p.mean()), rel=1e-5)
    assert float(model.tau.grad) < 0
    # all positives past their accident (weight 1): dL/dτ = mean(1 - p) > 0, so τ falls (under-confident)
    model.zero_grad()
    out = model(x)
    frame_time_loss(out.adjusted_logits, torch.ones(4), torch.zeros(4), torch.full((4,), 8), 10.0).backward()
    assert float(model.tau.grad) > 0


@pytest.mark.slow
def test_loss_weights_start_equal_and_do_not_collapse():
    w = LearnedLossWeights()
    assert torch.equal(w.weights(), torch.ones(3))
    losses = torch.tensor([0.5, 2.0, 0.25])
    assert float(w(losses).detach()) == pytest.approx(2.75)
    opt = torch.optim.Adam(w.parameters(), lr=0.05)
    for _ in range(600):
        opt.zero_grad()
        w(losses).backward()
        opt.step()
    # optimum of exp(-s)·L + s is s = log L: every weight 1/L > 0
    assert torch.allclose(w.weights(), 1 / losses, rtol=0.02)


# ------------------------------------------------------------------------------------------------ object slots

F = 7  # object slot size (channel 0 = present)


def slots(batch: int, frames: int, k: int, present: int, seed: int = 0) -> torch.Tensor:
    """B×T×K×F slots: the first ``present`` filled (channel 0 = 1), the rest zero rows."""
    g = torch.Generator().manual_seed(seed)
    out = torch.zeros(batch, frames, k, F)
    out[:, :, :present] = torch.randn(batch, frames, present, F, generator=g)
    out[:, :, :present, 0] = 1.0
    return out


def object_model(input_dim: int, aux_dim: int = 0, kinematics: bool = False) -> DualBranchModel:
    torch.manual_seed(1)
    cfg = DualBranchConfig(input_dim=input_dim, hidden_dim=32, num_heads=4, window=6, text_dim=12, num_classes=3,
                           object_dim=F, aux_dim=aux_dim, kinematics=kinematics)
    return DualBranchModel(cfg, torch.randn(3, 12)).eval()


@pytest.mark.parametrize(("input_dim", "kinematics"), [(24, False), (0, False), (0, True)])
def test_object_model_streaming_equals_batch(input_dim, kinematics):
    """Frame + objects, an objects-only model, and one whose slots also feed their kinematic features."""
    model = object_model(input_dim, aux_dim=3, kinematics=kinematics)
    x = torch.randn(1, 3 * 6 + 2, input_dim) if input_dim else None
    obj = slots(1, 3 * 6 + 2, 19, 4)
    obj[0, 5:9, 2:] = 0.0  # objects leave and come back
    obj[0, 11] = 0.0  # a frame without any object
    with torch.no_grad():
        batch = model(x, obj)
    assert batch.aux.shape == (1, 20, 3)
    model.reset()
    for t in range(obj.shape[1]):
        prob, sims = model.step(x[0, t] if input_dim else None, obj[0, t])
        assert abs(prob - float(batch.probs[0, t])) < 1e-5
        assert torch.allclose(sims, batch.similarities[0, t], atol=1e-5)
    with pytest.raises(ValueError, match="object slots"):
        model(x, None)


def test_look_ahead_readouts_stream_as_in_batch():
    """Each "contact within h s" read-out after a step is σ of the auxiliary head on the batch pass's frame."""
    from model.dual_branch import AUX_HORIZONS_S, READOUTS

    model = object_model(0, aux_dim=len(AUX_HORIZONS_S))
    obj = slots(1, 14, 19, 3)
    with torch.no_grad():
        aux = torch.sigmoid(model(None, obj).aux[0])
    model.reset()
    for t in range(obj.shape[1]):
        model.step(None, obj[0, t])
        got = [model.readout_probability(r) for r in READOUTS[1:]]
        np.testing.assert_allclose(got, aux[t].numpy(), atol=1e-5)
    with pytest.raises(ValueError, match="auxiliary"):
        object_model(0).readout_probability("within_2s")
    with torch.no_grad():  # the batch output's read-outs: the same σ of the head, and P(accident) itself
        out = model(None, obj)
        no_aux = object_model(0)(None, obj)
    for i, r in enumerate(READOUTS[1:]):
        torch.testing.assert_close(out.readout(r), aux[None, :, i])
    assert out.readout(READOUTS[0]) is out.probs
    with pytest.raises(ValueError, match="auxiliary"):
        no_aux.readout("within_2s")


def test_objects_only_model_has_no_frame_projection():
    model = object_model(0)
    assert model.projection is None and model.objects is not None
    with pytest.raises(ValueError):
        DualBranchConfig(input_dim=0, object_dim=0)
    with torch.no_grad():
        a = model(None, slots(2, 5, 19, 3, seed=1)).probs
        b = model(None, slots(2, 5, 19, 3, seed=2)).probs
    assert a.shape == (2, 5) and not torch.allclose(a, b)  # the output reads the objects


@pytest.mark.parametrize("input_dim", [24, 0])
def test_future_objects_do_not_change_past_outputs(input_dim):
    model = object_model(input_dim)
    x = torch.randn(2, 16, input_dim) if input_dim else None
    obj = slots(2, 16, 19, 5)
    later = obj.clone()
    later[:, 9:] = slots(2, 7, 19, 8, seed=3) * 5  # other, more and bigger objects from frame 9 on
    with torch.no_grad():
        a, b = model(x, obj), model(x, later)
    assert torch.equal(a.probs[:, :9], b.probs[:, :9])
    assert torch.equal(a.similarities[:, :9], b.similarities[:, :9])
    assert not torch.allclose(a.probs[:, 9:], b.probs[:, 9:])


def test_empty_slots_change_nothing():
    model = object_model(24)
    x = torch.randn(2, 8, 24)
    few = slots(2, 8, 3, 3)
    few[:, 4, 1:] = 0.0  # one object in frame 4
    few[:, 6] = 0.0  # none in frame 6
    many = torch.zeros(2, 8, 19, F)
    many[:, :, [2, 7, 15]] = few  # the same objects in other slots among empty ones
    with torch.no_grad():
        a, b = model(x, few), model(x, many)
    assert torch.allclose(a.probs, b.probs, atol=1e-6)
    assert torch.allclose(a.similarities, b.similarities, atol=1e-5)
    junk = many.clone()
    junk[:, :, 0, 1:] = 9.0  # garbage in a slot marked empty (channel 0 = 0) is ignored too
    with torch.no_grad():
        assert torch.allclose(model(x, junk).probs, a.probs, atol=1e-6)
    # and an object that is present does change the output
    more = many.clone()
    more[:, :, 0] = slots(2, 8, 1, 1, seed=5)[:, :, 0]
    with torch.no_grad():
        assert not torch.allclose(model(x, more).probs, a.probs, atol=1e-4)


@pytest.mark.parametrize("kinematics", [False, True])
def test_frames_without_objects_give_finite_gradients(kinematics):
    model = object_model(0, kinematics=kinematics).train()
    obj = slots(2, 6, 19, 3)
    obj[:, 2:] = 0.0  # four frames with nothing detected
    out = model(None, obj)
    (out.probs.sum() + out.similarities.sum()).backward()
    grads = [p.grad for p in model.parameters() if p.grad is not None]
    assert grads and all(torch.isfinite(g).all() for g in grads)


def test_kinematics_feed_the_slot_embedding_and_need_the_sensor_layout():
    """With ``kinematics`` the slot MLP is wider by the kinematic columns and reads them: with the weights of the raw
    readings (but presence) zeroed, a car closing at 5 m/s and one keeping its distance still give other outputs,
    where the plain model cannot tell them apart. A slot too narrow for the sensor layout is refused."""
    from model.objects import KINEMATIC_DIM

    plain, kin = object_model(0), object_model(0, kinematics=True)
    assert kin.objects.embed[0].in_features == plain.objects.embed[0].in_features + KINEMATIC_DIM
    still = torch.zeros(1, 4, 2, F)
    still[..., 0, 0], still[..., 0, 1] = 1.0, 0.4  # a car 20 m ahead in slot 0, slot 1 empty
    closing = still.clone()
    closing[..., 0, 3] = -0.5  # closing at 5 m/s
    with torch.no_grad():
        for model in (plain, kin):
            model.objects.embed[0].weight[:, 1:F] = 0.0
        assert torch.equal(plain(None, still).probs, plain(None, closing).probs)
        assert not torch.allclose(kin(None, still).probs, kin(None, closing).probs)
    with pytest.raises(ValueError, match="kinematics needs sensor-layout"):
        DualBranchConfig(input_dim=0, object_dim=4, hidden_dim=32, num_heads=4, kinematics=True)


def test_streaming_equals_batch_in_the_paper_configuration():
    """4096 → 512, W = 50, 8 heads, 70 frames (the ring wraps): every step within 1e-5 of the batch forward,
    with the probability-only step, the similarities asked for afterwards and the auxiliary heads agreeing too."""
    cfg = DualBranchConfig(aux_dim=3)
    torch.manual_seed(1)
    model = DualBranchModel(cfg, torch.randn(cfg.num_classes, cfg.text_dim)).eval()
    x = torch.randn(1, 70, cfg.input_dim)
    with torch.no_grad():
        batch = model(x)
    model.reset()
    for t in range(x.shape[1]):
        if t % 2:
            prob, sims = model.step(x[0, t])
        else:
            prob, sims = model.step_probability(x[0, t]), model.last_similarities()
        assert abs(prob - float(batch.probs[0, t])) < 1e-5, t
        assert torch.allclose(sims, batch.similarities[0, t], atol=1e-5, rtol=0), t
        np.testing.assert_allclose(model._stream.aux.numpy(), torch.sigmoid(batch.aux[0, t]).numpy(), atol=1e-5)
    assert not torch.allclose(batch.probs[0, :10], batch.probs[0, -10:])  # the frames matter


def test_similarities_need_a_streamed_frame(model):
    model.reset()
    with pytest.raises(ValueError, match="no frame"):
        model.last_similarities()


def test_the_streamed_probability_is_the_sigmoid_of_the_margin_without_overflow():
    from model.dual_branch import _sigmoid

    for z0, z1 in [(0.0, 0.0), (0.3, -1.2), (-2.0, 5.0), (1e3, -1e3), (-1e3, 1e3)]:
        assert _sigmoid(z0, z1) == pytest.approx(float(torch.sigmoid(torch.tensor(z1 - z0, dtype=torch.float64))),
                                                 abs=1e-15)
    assert _sigmoid(1e3, -1e3) == 0.0 and _sigmoid(-1e3, 1e3) == 1.0
