"""Adaptive low-variance resampling (lines 5-6 of algorithm 3.2.1; Thrun et al. table 4.4;
Grisetti et al. 2007 for the N_eff gate).

Weights are kept as log weights, so thousands of multiplied likelihoods never underflow.
Resampling draws one random offset and N evenly spaced pointers through the cumulative weight
(low variance: a particle of weight w is copied floor(N w) or ceil(N w) times). It runs only
when the effective sample size N_eff = 1 / sum(w_i^2) drops below threshold * N, so the filter
does not throw away particle diversity on every update.
"""

from __future__ import annotations

import numpy as np


def normalized_weights(log_weights: np.ndarray) -> np.ndarray:
    """Log weights -> weights summing to 1 (eq. 3.1), computed stably (log-sum-exp)."""
    lw = np.asarray(log_weights, dtype=np.float64)
    if lw.size == 0:
        raise ValueError("no particles")
    if not np.all(np.isfinite(lw) | (lw == -np.inf)) or np.all(lw == -np.inf):
        raise ValueError("log weights must be finite or -inf, and not all -inf")
    w = np.exp(lw - lw.max())
    return w / w.sum()


def effective_sample_size(log_weights: np.ndarray) -> float:
    """N_eff = 1 / sum(w_i^2) of the normalised weights (1 .. N)."""
    w = normalized_weights(log_weights)
    return float(1.0 / np.sum(w * w))


def low_variance_indices(log_weights: np.ndarray, rng: np.random.Generator,
                         count: int | None = None) -> np.ndarray:
    """Low-variance (systematic) resampling.

    Args:
        log_weights: (N,) log weights.
        rng: seeded generator (one uniform draw).
        count: particles to draw (default N; more or fewer resizes the set).

    Returns:
        (count,) int indices of the surviving parents, non-decreasing.
    """
    w = normalized_weights(log_weights)
    n = w.size if count is None else int(count)
    pointers = (rng.random() + np.arange(n)) / n
    cdf = np.cumsum(w)
    cdf[-1] = 1.0  # guard against round-off leaving the last pointer past the end
    return np.searchsorted(cdf, pointers, side="right").clip(0, w.size - 1)


def resample_if_needed(log_weights: np.ndarray, threshold: float, rng: np.random.Generator,
                       count: int | None = None) -> tuple[np.ndarray | None, float]:
    """Adaptive resampling decision.

    Args:
        log_weights: (N,) log weights.
        threshold: resample when N_eff < threshold * N (0..1; GMapping uses 0.5).
        rng: seeded generator.
        count: when given, resample now to this many particles (the set is resized).

    Returns:
        (indices or None when no resampling is due, N_eff before resampling).
    """
    if not 0.0 <= threshold <= 1.0:
        raise ValueError(f"threshold must be in [0, 1], got {threshold}")
    n_eff = effective_sample_size(log_weights)
    if count is not None:
        return low_variance_indices(log_weights, rng, count), n_eff
    if n_eff < threshold * len(log_weights):
        return low_variance_indices(log_weights, rng), n_eff
    return None, n_eff
