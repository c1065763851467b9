"""Paired comparisons of missions that share a world and a victim (same seed): censored times,
paired ratios and the Wilcoxon signed-rank test. Plain numpy/scipy, no ROS.

A mission that does not reach the victim by the time limit is *censored*: its time to the
victim is only known to be at least the limit. Such a time enters every statistic here as the
limit itself (a lower bound), so

* a pair in which both missions timed out carries no information about which is faster: it is
  left out of the ratios and of the test and counted as ``both_censored``;
* a pair with one timeout gives a ratio that is a bound (counted as ``one_censored``): when the
  censored side is the slower one, the true ratio is at least as far from 1 as the one used,
  so the censoring makes the figures conservative, never flattering.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np


def censored_times(times: Sequence[float], reached: Sequence[bool],
                   time_limit: float) -> np.ndarray:
    """Times to the victim with every mission that did not reach it set to ``time_limit``.

    Raises:
        ValueError: lengths differ or the limit is not positive and finite.
    """
    if len(times) != len(reached):
        raise ValueError(f"{len(times)} times but {len(reached)} reached flags")
    if not (math.isfinite(time_limit) and time_limit > 0):
        raise ValueError(f"time_limit must be > 0, got {time_limit}")
    t = np.asarray(times, dtype=float)
    ok = np.asarray(reached, dtype=bool)
    # a success after the limit cannot happen in a run, but a reused row may carry one
    return np.where(ok & np.isfinite(t), np.minimum(t, time_limit), float(time_limit))


def _usable_pairs(a: np.ndarray, b: np.ndarray, a_censored: np.ndarray,
                  b_censored: np.ndarray) -> np.ndarray:
    return ~(a_censored & b_censored) & np.isfinite(a) & np.isfinite(b)


def paired_ratio(a: Sequence[float], b: Sequence[float], a_censored: Sequence[bool],
                 b_censored: Sequence[bool]) -> dict:
    """How many times longer ``a`` takes than ``b``, pair by pair (a_i / b_i).

    With a = times of 1 robot and b = times of 3 robots on the same seeds this is the team's
    speed-up; with a = nearest frontier and b = percolator, the percolator's.

    Returns:
        n (pairs given), n_used, both_censored, one_censored, median_ratio (median of the
        per-pair ratios; NaN when no pair is usable), ratio_of_medians (median a / median b
        over the usable pairs), ratios (per usable pair, in input order).
    """
    a_, b_ = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ac, bc = np.asarray(a_censored, dtype=bool), np.asarray(b_censored, dtype=bool)
    if not (len(a_) == len(b_) == len(ac) == len(bc)):
        raise ValueError("paired samples must have equal lengths")
    use = _usable_pairs(a_, b_, ac, bc) & (b_ > 0)
    ratios = a_[use] / b_[use]
    return {
        "n": int(len(a_)), "n_used": int(use.sum()),
        "both_censored": int((ac & bc).sum()),
        "one_censored": int((use & (ac ^ bc)).sum()),
        "median_ratio": float(np.median(ratios)) if ratios.size else math.nan,
        "ratio_of_medians": (float(np.median(a_[use]) / np.median(b_[use]))
                             if ratios.size and np.median(b_[use]) > 0 else math.nan),
        "ratios": [float(r) for r in ratios],
    }


def paired_wilcoxon(a: Sequence[float], b: Sequence[float], a_censored: Sequence[bool],
                    b_censored: Sequence[bool]) -> dict:
    """Two-sided Wilcoxon signed-rank test of a_i - b_i (scipy.stats.wilcoxon), pairs in
    which both were censored left out, zero differences dropped (Wilcoxon's convention).

    Returns:
        n_used (pairs with a non-zero difference), statistic, p (NaN with fewer than one such
        pair), method ("exact" for up to 50 pairs without ties, else "approx").
    """
    from scipy import stats

    a_, b_ = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    ac, bc = np.asarray(a_censored, dtype=bool), np.asarray(b_censored, dtype=bool)
    if not (len(a_) == len(b_) == len(ac) == len(bc)):
        raise ValueError("paired samples must have equal lengths")
    use = _usable_pairs(a_, b_, ac, bc)
    d = a_[use] - b_[use]
    d = d[d != 0.0]
    if d.size == 0:
        return {"n_used": 0, "statistic": math.nan, "p": math.nan, "method": "none"}
    ties = len(np.unique(np.abs(d))) < d.size
    method = "exact" if d.size <= 50 and not ties else "approx"
    res = stats.wilcoxon(d, zero_method="wilcox", alternative="two-sided", method=method)
    return {"n_used": int(d.size), "statistic": float(res.statistic), "p": float(res.pvalue),
            "method": method}
