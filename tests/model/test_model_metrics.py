"""model.metrics against the worked example of datasets.md §3.3 and hand-computed edge cases."""

import math

import numpy as np
import pytest

from envs.errors import InputError
from model.metrics import MODES, evaluate, tta_at_far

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


# The worked example's numbers in every mode (datasets.md §3.3; paper with the deterministic top-group pick).
WORKED = {
    "ustring": {"ap": 0.847222, "mtta": 0.763889, "tta_r80": 0.791667, "p_r80": 0.75},
    "paper": {"ap": 0.847222, "mtta": 0.585648, "tta_r80": 0.606944, "p_r80": 0.75},
    "seconds": {"ap": 0.805556, "mtta": (0.4 + 0.55 + 2.3 / 3) / 3, "tta_r80": 2.3 / 3, "p_r80": 0.75},
}


@pytest.mark.parametrize("mode", MODES)
@pytest.mark.parametrize("pad", [0.0, 0.99])
def test_padding_changes_nothing_in_any_mode(mode, pad):
    # 10 extra columns (zeros, or high scores) beyond lengths: the nominal clip length stays 10 frames, so ustring's
    # T/fps stays 1.0 s (it was the array width: 2.0 s, mTTA 0.764 -> 1.528 s) and paper's toa <= T filter is unchanged
    padded = np.hstack([SCORES, np.full((4, 10), pad)])
    base = evaluate(SCORES, LABELS, TOAS, 10, mode)
    got = evaluate(padded, LABELS, TOAS, 10, mode, lengths=[10] * 4)
    assert got == base
    for key, value in WORKED[mode].items():
        assert got[key] == pytest.approx(value, abs=1e-6), key


def test_paper_scale_counts_toas_within_the_nominal_length():
    # E's accident after the clip end (toa 12 > T = 10): paper's scale is the mean toa of the positives with toa <= T,
    # (8 + 6)/2/10 = 0.7 s, also when the array is 20 wide (toa 12 <= 20 must not join it); same groups as ustring
    toas = [8, 6, 12, 11]
    padded = np.hstack([SCORES, np.zeros((4, 10))])
    u = evaluate(SCORES, LABELS, toas, 10, "ustring")
    for scores, lengths in ((SCORES, None), (padded, [10] * 4)):
        p = evaluate(scores, LABELS, toas, 10, "paper", lengths=lengths)
        assert p["mtta"] == pytest.approx(u["mtta"] * 0.7) and p["tta_r80"] == pytest.approx(u["tta_r80"] * 0.7)


def test_nominal_length_is_the_longest_clip():
    # C (the negative) is cut to 5 frames and the array padded to 15: T = max(lengths) = 10, not 15 nor 5.
    # C's max over its first 5 frames is still .5185, so every operating point is that of the worked example.
    padded = np.hstack([SCORES, np.zeros((4, 5))])
    m = evaluate(padded, LABELS, TOAS, 10, "ustring", lengths=[10, 10, 10, 5])
    assert m["mtta"] == pytest.approx(0.763889, abs=1e-6) and m["tta_r80"] == pytest.approx(0.791667, abs=1e-6)


# Two recall levels whose best precision and best TTA come from different thresholds (fps 1):
#   P (pos, toa 2): .6 .8    Q (pos, toa 2): .5 .5    N (neg): .7 .7
#   th .8: P@1 (1 s)            P 1    R .5
#   th .7: P@1 (1 s), N         P .5   R .5
#   th .6: P@0 (2 s), N         P .5   R .5
#   th .5: P@0, Q@0 (2 s), N    P 2/3  R 1
# seconds reads both at one threshold: R .5 -> th .8 (P 1, TTA 1 s); R 1 -> th .5 (P 2/3, TTA 2 s).
# Max-and-max would pair P 1 with TTA 2 s (th .6): mTTA 2.0 instead of 1.5.
SPLIT = np.array([[.6, .8], [.5, .5], [.7, .7]])


def test_seconds_reports_one_operating_point_per_recall_level():
    m = evaluate(SPLIT, [1, 1, 0], [2, 2, 3], 1, "seconds")
    assert m["ap"] == pytest.approx(0.5 * 1 + 0.5 * 2 / 3)
    assert m["mtta"] == pytest.approx((1.0 + 2.0) / 2)
    assert m["tta_r80"] == pytest.approx(2.0) and m["p_r80"] == pytest.approx(2 / 3)


def test_seconds_breaks_precision_ties_at_the_lowest_threshold():
    # one positive (toa 3), no negative: every threshold has P 1, R 1; the lowest (.2) alarms first: TTA 3 s
    m = evaluate(np.array([[.2, .7, .9, .95]]), [1], [3], 1, "seconds")
    assert m["mtta"] == pytest.approx(3.0) and m["tta_r80"] == pytest.approx(3.0)


def test_ustring_keeps_the_published_max_per_group():
    # ustring reproduces UString: per group max P and max rel (rel .5 at th .6 on the R .5 level, 1 - 0/2)
    m = evaluate(SPLIT, [1, 1, 0], [2, 2, 3], 1, "ustring")
    # R .5: P 1, rel max(1 - 1/2, 1 - 0/2) = 1;  top group R 1 at its lowest threshold (.5): P 2/3, rel 1
    assert m["ap"] == pytest.approx(0.5 * 1 + (1 + 2 / 3) / 2 * 0.5)
    assert m["mtta"] == pytest.approx(1.0 * 2 / 1)


# --- the fixed-false-alarm view -------------------------------------------------------------------------------------

def test_far_on_the_worked_example():
    # one negative (C, max .5185): at 5 % no negative may alarm; the lowest threshold above .5185 is .5205 (A's):
    # A alarms at frame 4 -> (8 - 4)/10 = 0.4 s; B (max .5155) and E (.5075) stay silent
    f = tta_at_far(SCORES, LABELS, TOAS, 10)
    assert f["threshold"] == pytest.approx(.5205) and f["far"] == 0.0
    assert f["recall"] == pytest.approx(1 / 3) and f["n_alarmed"] == 1
    assert f["tta_s"] == pytest.approx(0.4 / 3) and f["tta_alarmed_s"] == pytest.approx(0.4)
    # rate 1: the lowest scored value (.5000): every clip alarms at frame 0: (0.8 + 0.6 + 0.9)/3
    g = tta_at_far(SCORES, LABELS, TOAS, 10, rate=1.0)
    assert g["threshold"] == .5 and g["far"] == 1.0 and g["recall"] == 1.0
    assert g["tta_s"] == pytest.approx(2.3 / 3) and g["tta_alarmed_s"] == pytest.approx(2.3 / 3)
    # the same dict in every mode of evaluate, at the default 5 %
    for mode in MODES:
        assert evaluate(SCORES, LABELS, TOAS, 10, mode)["far"] == f


def test_far_ties_skip_the_rate_lowest_threshold_below_it():
    # negative maxima .9, .6, .6, .3: the share alarming goes 1 -> .75 -> .25 -> 0, never .5 (the tie at .6);
    # at rate .5 the lowest threshold with FAR <= .5 is the lowest scored value above .6: .65 (P2's), FAR .25
    # P1 (toa 4): .2 .7 .8 .85 | .99 -> first >= .65 at 1: (4 - 1)/2 = 1.5 s;  P2 (toa 2): .65 .65 | -> 0: 1.0 s;
    # P3 (toa 4): .5 .5 .5 .5 never; fps 2
    scores = np.array([[.2, .7, .8, .85, .99], [.65, .65, .1, .1, .1], [.5] * 5,
                       [.1, .9, .1, .1, .1], [.6, .1, .1, .1, .1], [.1, .1, .1, .1, .6], [.3] * 5])
    labels, toas = [1, 1, 1, 0, 0, 0, 0], [4, 2, 4, 6, 6, 6, 6]
    f = tta_at_far(scores, labels, toas, 2, rate=0.5)
    assert f["threshold"] == .65 and f["far"] == .25 and f["n_neg"] == 4
    assert f["recall"] == pytest.approx(2 / 3)
    assert f["tta_s"] == pytest.approx((1.5 + 1.0 + 0.0) / 3) and f["tta_alarmed_s"] == pytest.approx(1.25)
    # exactly on a step (rate .25 = 1 of 4): the same point; a threshold equal to a negative's max alarms it (>=)
    assert tta_at_far(scores, labels, toas, 2, rate=0.25) == {**f, "rate": 0.25}
    # rate .75 (3 of 4 may alarm): any threshold in (.3, .6] gives FAR .75; the lowest scored value there is P3's .5,
    # so P3 warns too: P1 at 1 (1.5 s), P2 at 0 (1.0 s), P3 at 0 (2.0 s)
    h = tta_at_far(scores, labels, toas, 2, rate=0.75)
    assert h["threshold"] == .5 and h["far"] == .75 and h["recall"] == 1.0
    assert h["tta_s"] == pytest.approx(1.5) and h["tta_alarmed_s"] == pytest.approx(1.5)


def test_far_rate_is_not_lost_to_float_rounding():
    # 100 negatives with maxima .001 .. .100; 0.29 * 100 = 28.999999999999996 in floats, yet 29 may alarm:
    # threshold .072 (maxima .072 .. .100), FAR exactly .29; the positive (toa 1, score .5) warns 1/fps = 0.1 s
    scores = np.array([[.5]] + [[k / 1000] for k in range(1, 101)])
    f = tta_at_far(scores, [1] + [0] * 100, [1] + [2] * 100, 10, rate=0.29)
    assert f["threshold"] == pytest.approx(.072) and f["far"] == pytest.approx(.29)
    assert f["recall"] == 1.0 and f["tta_s"] == pytest.approx(0.1)


def test_far_when_no_threshold_is_quiet_enough():
    # the negative holds the highest score: at rate 0 nothing may alarm; threshold inf, recall 0, TTA 0 (unwarned)
    f = tta_at_far(np.array([[.4, .5], [.9, .1]]), [1, 0], [2, 3], 10, rate=0.0)
    assert f["threshold"] == math.inf and f["far"] == 0.0 and f["recall"] == 0.0 and f["tta_s"] == 0.0
    assert math.isnan(f["tta_alarmed_s"])


def test_far_frames_beyond_the_clip_end_do_not_alarm():
    # the negative's 0.95 lies beyond its length (2): it does not alarm at .5, the positive does (frame 1, 0.1 s)
    scores = np.array([[.1, .5, .1], [.2, .3, .95]])
    f = tta_at_far(scores, [1, 0], [2, 3], 10, rate=0.0, lengths=[3, 2])
    assert f["threshold"] == .5 and f["far"] == 0.0 and f["tta_s"] == pytest.approx(0.1)


def test_far_without_negatives_or_positives():
    f = tta_at_far(np.full((2, 3), .5), [1, 1], [2, 2], 10)
    assert f["n_neg"] == 0 and all(math.isnan(f[k]) for k in ("threshold", "far", "recall", "tta_s"))
    g = tta_at_far(np.array([[.2, .4], [.3, .1]]), [0, 0], [3, 3], 10, rate=0.5)
    assert g["threshold"] == .4 and g["far"] == .5 and math.isnan(g["recall"]) and math.isnan(g["tta_s"])


@pytest.mark.parametrize("rate", [-0.1, 1.5, float("nan"), "0.05", True])
def test_far_rate_must_be_a_rate(rate):
    with pytest.raises(InputError) as err:
        tta_at_far(SCORES, LABELS, TOAS, 10, rate=rate)
    assert err.value.field == "far"
    with pytest.raises(InputError):
        evaluate(SCORES, LABELS, TOAS, 10, "seconds", far=rate)
