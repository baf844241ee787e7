"""Metrics against values computed by hand.

The running example: five trials, the last one without a grasp.

    quality  0.9  0.8  0.7  0.6  (none -> 0)
    outcome   S    F    S    F    F

Average precision (rank by quality, precision at each success times its recall step of 1/2):
    0.9 S -> precision 1/1;  0.7 S -> precision 2/3;  AP = 1/2 * 1 + 1/2 * 2/3 = 5/6.

Spearman: quality ranks (5, 4, 3, 2, 1); outcome ranks with ties averaged: failures share
ranks 1..3 -> 2, successes share 4..5 -> 4.5, so (4.5, 2, 4.5, 2, 2). Both means are 3;
deviations (2, 1, 0, -1, -2) and (1.5, -1, 1.5, -1, -1): cov = 3 - 1 + 0 + 1 + 2 = 5,
var_q = 10, var_s = 7.5, rho = 5 / sqrt(75) = 1 / sqrt(3).

Success-attempt curve (N = 5 trials, four attempted):
    tau = -inf: attempts {.9 .8 .7 .6}  attempt 4/5  success 2/4
    tau = 0.6 : attempts {.9 .8 .7}     attempt 3/5  success 2/3
    tau = 0.7 : attempts {.9 .8}        attempt 2/5  success 1/2
    tau = 0.8 : attempts {.9}           attempt 1/5  success 1/1
    tau = 0.9 : nothing                 attempt 0    success undefined

Accuracy of "quality > 0.5": predictions (S S S S F) vs (S F S F F) -> 3 of 5 right.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from evaluation.metrics import (
    MetricsError,
    compute_average_precision,
    compute_classification_accuracy,
    compute_metrics,
    compute_precision_recall_curve,
    compute_spearman,
    compute_success_attempt_curve,
    compute_success_rate,
    compute_time_stats,
    compute_wilson_interval,
)

Q = [0.9, 0.8, 0.7, 0.6, np.nan]
S = [True, False, True, False, False]


def test_average_precision_by_hand():
    assert compute_average_precision(Q, S) == pytest.approx(5 / 6)


def test_average_precision_no_grasp_scores_zero():
    # The no-grasp trial is a failure ranked last, so making it a success (impossible in a real
    # trial, but the arithmetic is the test) puts a positive at rank 5: AP = (1 + 2/3 + 3/5) / 3.
    assert compute_average_precision(Q, [True, False, True, False, True]) == pytest.approx(
        (1 + 2 / 3 + 3 / 5) / 3
    )


def test_average_precision_degenerate_cases():
    assert compute_average_precision([0.1, 0.2], [True, True]) == 1.0
    assert compute_average_precision([0.9, np.nan], [False, False]) == 0.0
    assert np.isnan(compute_average_precision([], []))


def test_perfect_ranking_has_unit_ap_and_spearman_positive():
    q = [0.9, 0.8, 0.2, 0.1]
    s = [True, True, False, False]
    assert compute_average_precision(q, s) == pytest.approx(1.0)
    # ranks (4, 3, 2, 1) vs (3.5, 3.5, 1.5, 1.5); deviations (1.5, .5, -.5, -1.5) and
    # (1, 1, -1, -1): cov = 1.5 + .5 + .5 + 1.5 = 4, var_q = 5, var_s = 4, rho = 4 / sqrt(20).
    assert compute_spearman(q, s) == pytest.approx(4 / np.sqrt(20))


def test_spearman_by_hand_and_undefined():
    assert compute_spearman(Q, S) == pytest.approx(1 / np.sqrt(3))
    assert np.isnan(compute_spearman([0.5, 0.5, 0.5], [True, False, True]))
    assert np.isnan(compute_spearman([0.1, 0.5, 0.9], [True, True, True]))


def test_success_attempt_curve_by_hand():
    curve = compute_success_attempt_curve(Q, S)
    np.testing.assert_allclose(curve.thresholds, [-np.inf, 0.6, 0.7, 0.8, 0.9])
    np.testing.assert_allclose(curve.attempt_rate, [4 / 5, 3 / 5, 2 / 5, 1 / 5, 0.0])
    np.testing.assert_allclose(curve.success_rate[:4], [2 / 4, 2 / 3, 1 / 2, 1.0])
    assert np.isnan(curve.success_rate[4])
    d = curve.to_dict()
    assert d["thresholds"][0] is None and d["success_rate"][-1] is None
    json.dumps(d)


def test_success_attempt_curve_ties_and_explicit_attempted():
    # Two trials share quality 0.5: they leave the attempt set together at tau = 0.5.
    # The third has a grasp but no quality: attempted only at tau = -inf.
    curve = compute_success_attempt_curve(
        [0.5, 0.5, np.nan], [True, False, True], attempted=[True, True, True]
    )
    np.testing.assert_allclose(curve.thresholds, [-np.inf, 0.5])
    np.testing.assert_allclose(curve.attempt_rate, [1.0, 0.0])
    np.testing.assert_allclose(curve.success_rate[:1], [2 / 3])


def test_success_attempt_rejects_success_without_attempt():
    with pytest.raises(MetricsError, match="not attempted"):
        compute_success_attempt_curve([np.nan], [True])


def test_precision_recall_by_hand():
    # Thresholds are the distinct scores 0 (the no-grasp trial), .6, .7, .8, .9;
    # "score >= t" keeps 5, 4, 3, 2, 1 trials with 2, 2, 2, 1, 1 successes.
    pr = compute_precision_recall_curve(Q, S)
    np.testing.assert_allclose(pr.thresholds, [0.0, 0.6, 0.7, 0.8, 0.9])
    np.testing.assert_allclose(pr.precision, [2 / 5, 2 / 4, 2 / 3, 1 / 2, 1, 1])
    np.testing.assert_allclose(pr.recall, [1, 1, 1, 1 / 2, 1 / 2, 0])


def test_precision_recall_without_success_is_one_point():
    pr = compute_precision_recall_curve([0.3, 0.4], [False, False])
    np.testing.assert_allclose(pr.precision, [0.0])
    np.testing.assert_allclose(pr.recall, [0.0])


def test_classification_accuracy_by_hand():
    assert compute_classification_accuracy(Q, S) == pytest.approx(3 / 5)
    # > 0.85: predictions (S F F F F) vs (S F S F F): 4 of 5 right.
    assert compute_classification_accuracy(Q, S, threshold=0.85) == pytest.approx(4 / 5)


def test_wilson_interval_by_hand():
    # 8 / 10, z = 1.959964: centre (0.8 + z^2/20) / (1 + z^2/10) = 0.71674,
    # half-width z sqrt(0.016 + z^2/400) / (1 + z^2/10) = 0.22658.
    low, high = compute_wilson_interval(8, 10)
    assert low == pytest.approx(0.71674 - 0.22658, abs=1e-4)
    assert high == pytest.approx(0.71674 + 0.22658, abs=1e-4)
    # 0 / 10: low 0, high z^2/10 / (1 + z^2/10) = 0.27753.
    low, high = compute_wilson_interval(0, 10)
    assert low == 0.0 and high == pytest.approx(0.27753, abs=1e-4)
    assert all(np.isnan(compute_wilson_interval(0, 0)))
    with pytest.raises(MetricsError, match="successes"):
        compute_wilson_interval(3, 2)


def test_success_rate_counts_no_grasp_as_failure():
    rate = compute_success_rate(S)
    assert (rate.successes, rate.trials) == (2, 5)
    assert rate.rate == pytest.approx(0.4)
    assert rate.low < 0.4 < rate.high


def test_time_stats():
    stats = compute_time_stats([1.0, 2.0, 3.0, np.nan])
    assert stats["n"] == 3 and stats["mean"] == pytest.approx(2.0)
    assert stats["median"] == pytest.approx(2.0) and stats["max"] == 3.0
    assert compute_time_stats([])["n"] == 0


def test_mismatched_lengths_are_refused():
    with pytest.raises(MetricsError, match="qualities has 2 entries but successes has 3"):
        compute_average_precision([0.1, 0.2], [True, False, True])


def test_compute_metrics_is_json_ready():
    m = compute_metrics(Q, S, times_s=[0.1, 0.2, 0.3, 0.4, 0.5])
    text = json.dumps(m, allow_nan=False)
    assert m["trials"] == 5 and m["attempts"] == 4
    assert m["ap"] == pytest.approx(5 / 6)
    assert m["planning_time_s"]["mean"] == pytest.approx(0.3)
    assert "NaN" not in text
