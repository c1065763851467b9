"""Adaptive low-variance resampling keeps N, favours heavy particles, and waits for N_eff."""

import numpy as np
import pytest

from sar_slam.resampling import (
    effective_sample_size,
    low_variance_indices,
    normalized_weights,
    resample_if_needed,
)


def test_keeps_count_and_copies_in_proportion_to_weight():
    w = np.array([0.5, 0.25, 0.125, 0.125, 0.0])
    with np.errstate(divide="ignore"):
        lw = np.log(w)
    idx = low_variance_indices(lw, np.random.default_rng(3))
    assert idx.size == 5 and np.all(np.diff(idx) >= 0)
    counts = np.bincount(idx, minlength=5)
    # Low variance: each particle gets floor(N w) or ceil(N w) copies.
    assert np.all(counts >= np.floor(5 * w)) and np.all(counts <= np.ceil(5 * w))
    assert counts[4] == 0


def test_favours_high_weights_statistically():
    rng = np.random.default_rng(0)
    lw = np.log(np.array([0.7, 0.1, 0.1, 0.1]))
    total = np.zeros(4)
    for _ in range(500):
        total += np.bincount(low_variance_indices(lw, rng), minlength=4)
    assert total[0] / total.sum() == pytest.approx(0.7, abs=0.02)


def test_log_weights_do_not_underflow():
    lw = np.array([-10000.0, -10001.0, -10050.0])
    w = normalized_weights(lw)
    assert w.sum() == pytest.approx(1.0) and w[0] > w[1] > w[2]


def test_adaptive_gate():
    rng = np.random.default_rng(0)
    idx, n_eff = resample_if_needed(np.zeros(10), 0.5, rng)
    assert idx is None and n_eff == pytest.approx(10.0)
    lw = np.array([0.0] + [-20.0] * 9)
    idx, n_eff = resample_if_needed(lw, 0.5, rng)
    assert n_eff == pytest.approx(1.0, abs=1e-6)
    assert idx is not None and np.all(idx == 0)
    assert effective_sample_size(np.log([0.5, 0.5])) == pytest.approx(2.0)


def test_bad_input_raises():
    with pytest.raises(ValueError):
        normalized_weights(np.array([np.nan, 0.0]))
    with pytest.raises(ValueError):
        normalized_weights(np.array([]))
    with pytest.raises(ValueError):
        resample_if_needed(np.zeros(3), 1.5, np.random.default_rng(0))
