"""model.metrics.evaluate against the worked example of datasets.md §3.3 and hand-computed edge cases."""

import math

import numpy as np
import pytest

from envs.errors import InputError
from model.metrics import evaluate

# datasets.md §3.3: 4 videos, T = 10, fps = 10
A = [.5015, .5015, .5105, .5105, .5205, .5205, .5255, .5255, .90, .90]
B = [.5015, .5155, .5155, .5155, .5155, .5155, .90, .90, .90, .90]
E = [.5000] * 6 + [.5075] * 3 + [.90]
C = [.5000] * 3 + [.5185] + [.5000] * 6
SCORES = np.array([A, B, E, C])
LABELS = [1, 1, 1, 0]
TOAS = [8, 6, 9, 11]


def test_worked_example_ustring():
    m = evaluate(SCORES, LABELS, TOAS, 10, "ustring")
    assert m["ap"] == pytest.approx(0.847222, abs=1e-6)
    assert m["mtta"] == pytest.approx(0.763889, abs=1e-6)
    assert m["tta_r80"] == pytest.approx(0.791667, abs=1e-6)
    assert m["p_r80"] == pytest.approx(0.75)


def test_worked_example_paper_scales_by_mean_toa():
    # groups rel (0.5, 0.7917, 1.0) × mean positive toa / fps = (23/3)/10; TTA@R80 = 0.7917 × 0.7667
    m = evaluate(SCORES, LABELS, TOAS, 10, "paper")
    assert m["ap"] == pytest.approx(0.847222, abs=1e-6)
    assert m["mtta"] == pytest.approx((0.5 + 19 / 24 + 1.0) / 3 * 23 / 30, abs=1e-9)
    assert m["tta_r80"] == pytest.approx(19 / 24 * 23 / 30, abs=1e-9)
    assert m["p_r80"] == pytest.approx(0.75)


def test_worked_example_seconds():
    # AP = video-level AP of the max pre-toa scores (.5255, .5155, .5075 vs .5185) = 0.805556 (datasets.md);
    # true TTA per recall level: 0.40 s, 0.55 s, 0.7667 s; R80 point = R 1: TTA 0.7667 s, P 0.75
    m = evaluate(SCORES, LABELS, TOAS, 10, "seconds")
    assert m["ap"] == pytest.approx(0.805556, abs=1e-6)
    assert m["mtta"] == pytest.approx((0.4 + 0.55 + 2.3 / 3) / 3, abs=1e-9)
    assert m["tta_r80"] == pytest.approx(2.3 / 3, abs=1e-9)
    assert m["p_r80"] == pytest.approx(0.75)


def test_frames_after_toa_are_ignored():
    changed = SCORES.copy()
    changed[0, 8:] = 0.0  # A's post-accident frames
    changed[1, 6:] = 1.0
    for mode in ("ustring", "paper", "seconds"):
        assert evaluate(changed, LABELS, TOAS, 10, mode) == evaluate(SCORES, LABELS, TOAS, 10, mode)


def test_zero_scores_never_make_negatives_true_positives():
    # the original's seg*label >= 0 counted negatives as TPs at a threshold of 0 (AP up to N/n_pos)
    scores = np.array([[0.0, 0.9], [0.0, 0.0], [0.0, 0.0]])
    m = evaluate(scores, [1, 0, 0], [2, 3, 3], 1, "ustring")
    # one recall level (R = 1); the top group takes its lowest threshold, 0: all three alarm, P = 1/3
    assert m["ap"] == pytest.approx(1 / 3)


def test_one_video():
    m = evaluate(np.array([[0.2, 0.7, 0.9]]), [1], [2], 1, "seconds")
    # thresholds 0.7 (alarm at 1: TTA 1 s) and 0.2 (alarm at 0: TTA 2 s), both recall 1: top group = lowest threshold
    assert m["ap"] == pytest.approx(1.0) and m["mtta"] == pytest.approx(2.0) and m["p_r80"] == 1.0


def test_no_positives_gives_nan():
    m = evaluate(np.full((2, 4), 0.3), [0, 0], [5, 5], 10, "ustring")
    assert m["n_pos"] == 0 and all(math.isnan(m[k]) for k in ("ap", "mtta", "tta_r80", "p_r80"))


def test_constant_scores_get_positive_rate_and_full_horizon():
    # a constant predictor alarms everything at frame 0: AP = positive rate, mTTA = T/fps (UString), toa/fps (seconds)
    scores = np.full((3, 10), 0.5)
    u = evaluate(scores, [1, 0, 0], [8, 11, 11], 10, "ustring")
    assert u["ap"] == pytest.approx(1 / 3) and u["mtta"] == pytest.approx(1.0)
    s = evaluate(scores, [1, 0, 0], [8, 11, 11], 10, "seconds")
    assert s["ap"] == pytest.approx(1 / 3) and s["mtta"] == pytest.approx(0.8)


@pytest.mark.parametrize("scores, labels, toas, field", [
    (np.full((2, 3), 1.5), [1, 0], [2, 4], "scores"),
    (np.array([[0.1, np.nan, 0.2], [0.1, 0.1, 0.1]]), [1, 0], [2, 4], "scores"),
    (np.full((2, 3), 0.5), [1], [2, 4], "labels"),
    (np.full((2, 3), 0.5), [1, 0], [2], "toas"),
    (np.full((2, 3), 0.5), [2, 0], [2, 4], "labels"),
    (np.full((2, 3), 0.5), [1, 0], [0, 4], "toas"),
    (np.full(3, 0.5), [1], [2], "scores"),
])
def test_bad_inputs_raise_clear_errors(scores, labels, toas, field):
    with pytest.raises(InputError) as err:
        evaluate(scores, labels, toas, 10, "ustring")
    assert err.value.field == field


def test_unknown_mode():
    with pytest.raises(InputError, match="ustring"):
        evaluate(SCORES, LABELS, TOAS, 10, "voc")


def test_lengths_ignore_padding():
    padded = np.hstack([SCORES, np.full((4, 5), 0.99)])
    base = evaluate(SCORES, LABELS, TOAS, 10, "seconds")
    assert evaluate(padded, LABELS, TOAS, 10, "seconds", lengths=[10] * 4) == base
