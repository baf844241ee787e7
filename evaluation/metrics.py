"""Evaluation metrics of the paper (Sec. VII, Appendix I-A): pure functions over arrays.

Every function takes a batch of trials as flat arrays:

``qualities : (N,) float64``
    The planner's predicted probability of success of the grasp it chose. ``NaN`` marks a trial
    in which the planner returned no grasp (or no quality).
``successes : (N,) bool``
    The judge's outcome.
``attempted : (N,) bool``
    Whether a grasp was executed. A trial without a grasp is never attempted.

Conventions for "no grasp" trials (documented once here and used by every function):

* they are **failures** in the success rate (the planner failed to pick the object);
* in the average precision, the precision-recall curve, the Spearman correlation and the
  classification accuracy they count as failures **with predicted quality 0** (the planner
  effectively predicted that nothing can be picked);
* in the success-attempt-rate curve they are **not attempted** at any threshold, but they stay in
  the denominator of the attempt rate (the fraction of *all* test cases attempted).
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from suctionkit.errors import SuctionKitError

log = logging.getLogger(__name__)


class MetricsError(SuctionKitError, ValueError):
    """Arrays given to a metric have mismatched lengths or invalid values."""


@dataclass(frozen=True)
class SuccessRate:
    """A success rate with its Wilson score confidence interval.

    Attributes
    ----------
    rate : float
        ``successes / trials`` (``NaN`` when there are no trials).
    low, high : float
        Bounds of the Wilson score interval at ``confidence``.
    successes, trials : int
    confidence : float
    """

    rate: float
    low: float
    high: float
    successes: int
    trials: int
    confidence: float = 0.95

    def to_dict(self) -> dict:
        return {
            "rate": _none_if_nan(self.rate),
            "ci_low": _none_if_nan(self.low),
            "ci_high": _none_if_nan(self.high),
            "successes": self.successes,
            "trials": self.trials,
            "confidence": self.confidence,
        }


@dataclass(frozen=True)
class SuccessAttemptCurve:
    """Success rate vs attempt rate over confidence thresholds (paper Appendix I-A, Fig. 6-7).

    At threshold ``tau`` the system attempts only the grasps with predicted quality ``> tau``.

    Attributes
    ----------
    thresholds : (K,) float64
        Increasing thresholds; the first is ``-inf`` (every planned grasp is attempted).
    attempt_rate : (K,) float64
        Fraction of all trials (grasp or not) attempted at each threshold; non-increasing.
    success_rate : (K,) float64
        Fraction of the attempted trials that succeeded; ``NaN`` where nothing is attempted.
    """

    thresholds: np.ndarray
    attempt_rate: np.ndarray
    success_rate: np.ndarray

    def to_dict(self) -> dict:
        return {
            "thresholds": _finite_or_none(self.thresholds),
            "attempt_rate": self.attempt_rate.tolist(),
            "success_rate": _finite_or_none(self.success_rate),
        }


@dataclass(frozen=True)
class PrecisionRecallCurve:
    """Precision and recall of "predicted quality > threshold" as a classifier of success.

    Attributes
    ----------
    precision, recall : (K,) float64
        As returned by ``sklearn.metrics.precision_recall_curve`` (recall decreasing, the last
        point is ``(precision 1, recall 0)``).
    thresholds : (K - 1,) float64
    """

    precision: np.ndarray
    recall: np.ndarray
    thresholds: np.ndarray

    def to_dict(self) -> dict:
        return {
            "precision": self.precision.tolist(),
            "recall": self.recall.tolist(),
            "thresholds": self.thresholds.tolist(),
        }


def _finite_or_none(values: np.ndarray) -> list:
    """A JSON-safe list: non-finite entries become ``None``."""
    return [float(v) if np.isfinite(v) else None for v in np.asarray(values, dtype=np.float64)]


def _as_arrays(qualities, successes) -> tuple[np.ndarray, np.ndarray]:
    """Validate and convert; no-grasp qualities (``NaN``) become 0."""
    q = np.asarray(qualities, dtype=np.float64).reshape(-1)
    s = np.asarray(successes, dtype=bool).reshape(-1)
    if q.shape != s.shape:
        raise MetricsError(
            f"qualities has {q.shape[0]} entries but successes has {s.shape[0]}; "
            "give one quality (NaN for no grasp) per trial"
        )
    if np.any(np.isinf(q)):
        raise MetricsError("qualities contains +/-inf; qualities must be finite or NaN")
    return np.where(np.isnan(q), 0.0, q), s


def compute_wilson_interval(
    successes: int, trials: int, confidence: float = 0.95
) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion.

    Parameters
    ----------
    successes, trials : int
        ``0 <= successes <= trials``.
    confidence : float
        Two-sided confidence level in (0, 1).

    Returns
    -------
    low, high : float
        ``(nan, nan)`` when ``trials == 0``.

    Examples
    --------
    >>> low, high = compute_wilson_interval(8, 10)
    >>> round(low, 3), round(high, 3)
    (0.49, 0.943)
    """
    from scipy.stats import norm

    if not 0 < confidence < 1:
        raise MetricsError(f"confidence must be in (0, 1), got {confidence!r}")
    if trials < 0 or not 0 <= successes <= trials:
        raise MetricsError(
            f"need 0 <= successes <= trials, got successes={successes}, trials={trials}"
        )
    if trials == 0:
        return float("nan"), float("nan")
    z = float(norm.ppf(0.5 + confidence / 2))
    p = successes / trials
    denom = 1 + z**2 / trials
    centre = (p + z**2 / (2 * trials)) / denom
    half = z * np.sqrt(p * (1 - p) / trials + z**2 / (4 * trials**2)) / denom
    return float(max(centre - half, 0.0)), float(min(centre + half, 1.0))


def compute_success_rate(successes, confidence: float = 0.95) -> SuccessRate:
    """Fraction of successful trials with a Wilson confidence interval.

    Parameters
    ----------
    successes : (N,) bool
        One outcome per trial; no-grasp trials are failures.
    """
    s = np.asarray(successes, dtype=bool).reshape(-1)
    k, n = int(s.sum()), int(s.size)
    low, high = compute_wilson_interval(k, n, confidence)
    rate = k / n if n else float("nan")
    return SuccessRate(rate, low, high, k, n, confidence)


def compute_average_precision(qualities, successes) -> float:
    """Average precision of predicted quality as a score for success.

    ``sklearn.metrics.average_precision_score`` (the step-wise area under the precision-recall
    curve), with the degenerate cases defined as:

    * no trials: ``NaN``;
    * every trial succeeded: ``1.0`` (precision is 1 at every threshold);
    * every trial failed: ``0.0`` (precision is 0 at every threshold; recall is undefined).

    Parameters
    ----------
    qualities : (N,) float64
        Predicted quality, ``NaN`` for no grasp (scored as 0).
    successes : (N,) bool
    """
    from sklearn.metrics import average_precision_score

    q, s = _as_arrays(qualities, successes)
    if s.size == 0:
        return float("nan")
    if s.all():
        return 1.0
    if not s.any():
        return 0.0
    return float(average_precision_score(s, q))


def compute_precision_recall_curve(qualities, successes) -> PrecisionRecallCurve:
    """Precision-recall curve of predicted quality against outcome (paper Fig. 8).

    No-grasp trials are failures with quality 0. Without any success the curve is the single
    point (precision 0, recall 0), and without any trial it is empty.
    """
    from sklearn.metrics import precision_recall_curve

    q, s = _as_arrays(qualities, successes)
    if s.size == 0:
        return PrecisionRecallCurve(np.zeros(0), np.zeros(0), np.zeros(0))
    if not s.any():
        return PrecisionRecallCurve(np.zeros(1), np.zeros(1), np.zeros(0))
    precision, recall, thresholds = precision_recall_curve(s, q)
    return PrecisionRecallCurve(
        precision.astype(np.float64), recall.astype(np.float64), thresholds.astype(np.float64)
    )


def compute_success_attempt_curve(qualities, successes, attempted=None) -> SuccessAttemptCurve:
    """Success rate vs attempt rate over confidence thresholds (paper Appendix I-A).

    For each threshold ``tau`` the system attempts only planned grasps with quality ``> tau``:
    ``attempt_rate(tau) = #{attempted and q > tau} / N`` over all ``N`` trials, and
    ``success_rate(tau) = #{successful and attempted and q > tau} / #{attempted and q > tau}``.
    The thresholds are ``-inf`` and every distinct quality of an attempted trial, so the curve has
    one point per distinct attempt set.

    Parameters
    ----------
    qualities : (N,) float64
        Predicted quality; ``NaN`` for no grasp.
    successes : (N,) bool
    attempted : (N,) bool, optional
        Whether a grasp was executed; defaults to ``~isnan(qualities)``. A trial with a grasp but
        no quality is attempted at ``tau = -inf`` only.
    """
    q = np.asarray(qualities, dtype=np.float64).reshape(-1)
    s = np.asarray(successes, dtype=bool).reshape(-1)
    a = ~np.isnan(q) if attempted is None else np.asarray(attempted, dtype=bool).reshape(-1)
    if not q.shape == s.shape == a.shape:
        raise MetricsError(
            f"qualities ({q.size}), successes ({s.size}) and attempted ({a.size}) must have "
            "one entry per trial"
        )
    if np.any(s & ~a):
        raise MetricsError("a trial that was not attempted cannot be a success")
    n = q.size
    q_att = np.where(a & ~np.isnan(q), q, -np.inf)  # -inf: attempted only at tau = -inf
    thresholds = np.concatenate([[-np.inf], np.unique(q_att[np.isfinite(q_att)])])
    # A trial with score x is attempted at tau iff x > tau; searchsorted counts, for each tau,
    # how many sorted scores are <= tau.
    order = np.sort(q_att[a])
    succ_sorted = np.sort(q_att[a & s])
    n_att = order.size - np.searchsorted(order, thresholds, side="right")
    n_att[0] = order.size
    n_succ = succ_sorted.size - np.searchsorted(succ_sorted, thresholds, side="right")
    n_succ[0] = succ_sorted.size
    attempt_rate = n_att / n if n else np.zeros_like(thresholds)
    with np.errstate(invalid="ignore", divide="ignore"):
        success_rate = np.where(n_att > 0, n_succ / np.maximum(n_att, 1), np.nan)
    return SuccessAttemptCurve(thresholds, attempt_rate.astype(np.float64), success_rate)


def compute_spearman(qualities, successes) -> float:
    """Spearman rank correlation between predicted quality and outcome (paper Table IV).

    Ties get average ranks (``scipy.stats.spearmanr``). ``NaN`` when either input is constant
    (the correlation is undefined) or there are fewer than two trials.
    """
    from scipy.stats import spearmanr

    q, s = _as_arrays(qualities, successes)
    if q.size < 2 or np.all(q == q[0]) or np.all(s == s[0]):
        return float("nan")
    return float(spearmanr(q, s.astype(np.float64)).statistic)


def compute_classification_accuracy(qualities, successes, threshold: float = 0.5) -> float:
    """Fraction of trials whose outcome is predicted by ``quality > threshold``.

    ``NaN`` without trials; no-grasp trials are failures predicted with quality 0.
    """
    q, s = _as_arrays(qualities, successes)
    if q.size == 0:
        return float("nan")
    return float(np.mean((q > threshold) == s))


def compute_time_stats(times_s) -> dict:
    """Planning time statistics in seconds: ``n, mean, std, median, p90, max`` (NaN if empty).

    Parameters
    ----------
    times_s : (N,) float64
        Wall time of each call to the planner; non-finite entries are ignored.
    """
    t = np.asarray(times_s, dtype=np.float64).reshape(-1)
    t = t[np.isfinite(t)]
    if t.size == 0:
        nan = float("nan")
        return {"n": 0, "mean": nan, "std": nan, "median": nan, "p90": nan, "max": nan}
    return {
        "n": int(t.size),
        "mean": float(t.mean()),
        "std": float(t.std()),
        "median": float(np.median(t)),
        "p90": float(np.percentile(t, 90)),
        "max": float(t.max()),
    }


def compute_metrics(
    qualities, successes, attempted=None, times_s=None, threshold: float = 0.5
) -> dict:
    """Every metric of one group of trials (a planner on one object class), JSON-ready.

    Returns
    -------
    dict
        ``trials, attempts, success_rate`` (:class:`SuccessRate` dict), ``ap``, ``spearman``,
        ``accuracy`` (at ``threshold``), ``planning_time_s`` (:func:`compute_time_stats`),
        ``success_attempt`` and ``precision_recall`` curves. Undefined values are ``None``.
    """
    q = np.asarray(qualities, dtype=np.float64).reshape(-1)
    s = np.asarray(successes, dtype=bool).reshape(-1)
    a = ~np.isnan(q) if attempted is None else np.asarray(attempted, dtype=bool).reshape(-1)
    times = np.full(q.size, np.nan) if times_s is None else times_s
    return {
        "trials": int(q.size),
        "attempts": int(a.sum()),
        "success_rate": compute_success_rate(s).to_dict(),
        "ap": _none_if_nan(compute_average_precision(q, s)),
        "spearman": _none_if_nan(compute_spearman(q, s)),
        "accuracy": _none_if_nan(compute_classification_accuracy(q, s, threshold)),
        "accuracy_threshold": threshold,
        "planning_time_s": {k: _none_if_nan(v) for k, v in compute_time_stats(times).items()},
        "success_attempt": compute_success_attempt_curve(q, s, a).to_dict(),
        "precision_recall": compute_precision_recall_curve(q, s).to_dict(),
    }


def _none_if_nan(value):
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


NOT_EXECUTED_REASONS = ("no_grasp", "planner_error", "setup_error")
"""Bin picks in which the robot did not move: they cost planning time but no robot cycle."""


def compute_bin_metrics(records: list[dict], cycle_time_s: float) -> dict:
    """The bin protocol's metrics of one planner's pick records, JSON-ready.

    Parameters
    ----------
    records : list of dict
        Bin pick records (``evaluation.protocols.bin``), any number of bins.
    cycle_time_s : float
        Robot time per executed pick besides planning.

    Returns
    -------
    dict
        ``bins``, ``objects`` (put in the bins), ``picks``, ``successes``,
        ``cleared_fraction`` (objects picked out successfully over objects put in),
        ``bins_cleared`` (bins emptied by successful picks alone), ``picks_per_hour``
        (successes per hour of planning time, as measured, plus ``cycle_time_s`` per executed
        pick; None without picks), ``time_s`` (that total), ``cycle_time_s``, ``stop_reasons``
        (``{reason: bins}``) and ``picks_over_time`` (cumulative ``time_s`` and ``successes``
        after each pick, bins in order).
    """
    bins = {}
    for r in records:
        bins.setdefault(r["bin"], []).append(r)
    objects = successes = picks = cleared = 0
    time_s = 0.0
    stops: dict[str, int] = {}
    curve_t, curve_s = [], []
    for b in sorted(bins):
        rows = sorted(bins[b], key=lambda r: r["pick"])
        n_objects = len(rows[0].get("bin_objects") or [])
        objects += n_objects
        won = 0
        for r in rows:
            picks += 1
            won += bool(r["success"])
            time_s += float(r.get("planning_time_s") or 0.0)
            if r["reason"] not in NOT_EXECUTED_REASONS:
                time_s += cycle_time_s
            curve_t.append(time_s)
            curve_s.append(successes + won)
        successes += won
        cleared += n_objects > 0 and won == n_objects
        stop = rows[-1].get("stop_reason") or "unfinished"
        stops[stop] = stops.get(stop, 0) + 1
    return {
        "bins": len(bins),
        "objects": objects,
        "picks": picks,
        "successes": successes,
        "cleared_fraction": successes / objects if objects else None,
        "bins_cleared": int(cleared),
        "picks_per_hour": 3600.0 * successes / time_s if time_s > 0 else None,
        "time_s": time_s,
        "cycle_time_s": float(cycle_time_s),
        "stop_reasons": dict(sorted(stops.items())),
        "picks_over_time": {"time_s": curve_t, "successes": curve_s},
    }
