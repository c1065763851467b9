"""The shared validator rejects malformed grids and scans with a clear message."""

import math

import numpy as np
import pytest

from sar_common.validation import (
    GridValidationError,
    ScanValidationError,
    sanitize_scan,
    validate_grid_fields,
    validate_grid_values,
    validate_scan,
)


def test_grid_data_length_mismatch():
    with pytest.raises(GridValidationError, match=r"data length 11 != width x height = 3 x 4"):
        validate_grid_fields(3, 4, 0.05, 11)


def test_huge_grid_rejected_before_allocation():
    with pytest.raises(GridValidationError, match="exceeds the limit"):
        validate_grid_fields(100_000, 100_000, 0.05, 0)


def test_too_many_cells_rejected():
    with pytest.raises(GridValidationError, match="cells exceeds the limit"):
        validate_grid_fields(5000, 5000, 0.05, 25_000_000, max_dim=8192, max_cells=1_000_000)


@pytest.mark.parametrize("res", [math.nan, math.inf, 0.0, -0.1])
def test_bad_resolution(res):
    with pytest.raises(GridValidationError, match="resolution must be finite and > 0"):
        validate_grid_fields(2, 2, res, 4)


def test_nonfinite_origin():
    with pytest.raises(GridValidationError, match="origin must be finite"):
        validate_grid_fields(2, 2, 0.1, 4, origin=(math.nan, 0.0))


def test_good_grid_passes():
    validate_grid_fields(250, 250, 0.1, 62500)
    validate_grid_values(np.array([-1, 0, 50, 100], dtype=np.int8))


def test_grid_values_out_of_range():
    with pytest.raises(GridValidationError, match="outside -1..100"):
        validate_grid_values(np.array([0, 101], dtype=np.int16))


def test_scan_with_nan_and_negative_rejected():
    r = np.array([1.0, np.nan, -2.0, 3.0], dtype=np.float32)
    with pytest.raises(ScanValidationError, match="1 NaN and 1 negative"):
        validate_scan(r, 0.0, 3 * 0.1, 0.1, 0.05, 10.0)


def test_scan_length_contradicts_angles():
    with pytest.raises(ScanValidationError, match="contradict the angle fields"):
        validate_scan(np.ones(10), -math.pi, math.pi, math.radians(1.0), 0.05, 10.0)


def test_scan_zero_increment():
    with pytest.raises(ScanValidationError, match="angle_increment is 0"):
        validate_scan(np.ones(10), 0.0, 1.0, 0.0, 0.05, 10.0)


def test_sanitize_classifies_per_rep117():
    r = np.array([1.0, np.nan, -1.0, np.inf, 12.0, 0.01, -np.inf], dtype=np.float32)
    clean = sanitize_scan(r, 0.0, 0.1, 0.05, 10.0)
    assert clean.valid.tolist() == [True, False, False, False, False, False, False]
    assert clean.max_range.tolist() == [False, False, False, True, True, False, False]
    assert clean.n_invalid == 4
    assert np.isnan(clean.ranges[[1, 2, 5, 6]]).all()
    assert np.isposinf(clean.ranges[[3, 4]]).all()
    np.testing.assert_allclose(clean.angles[:3], [0.0, 0.1, 0.2], atol=1e-6)


@pytest.mark.parametrize("limits", [(0.05, 10.0), (0.0, 6.0), (5.0, 2.0), (0.1, np.inf),
                                    (-np.inf, 3.0), (np.nan, 3.0), (0.1, np.nan)])
def test_sanitize_equals_the_rep117_tests_beam_by_beam(limits):
    """Random ranges with NaN, +-inf, negatives and values at the limits, finite limits (the
    two-comparison path, also with range_min > range_max) and non-finite ones: the classes
    of the per-class tests of REP 117 written out."""
    rng = np.random.default_rng(7)
    lo, hi = limits
    for _ in range(30):
        r = rng.uniform(-2, 12, 500).astype(np.float32)
        pick = rng.random(500)
        r[pick < 0.05] = np.nan
        r[(pick >= 0.05) & (pick < 0.1)] = np.inf
        r[(pick >= 0.1) & (pick < 0.15)] = -np.inf
        for v in (lo, hi):
            if np.isfinite(v):
                r[(pick >= 0.15) & (pick < 0.2)] = v
        clean = sanitize_scan(r, -3.0, 0.0125, lo, hi)
        with np.errstate(invalid="ignore"):
            no_return = np.isposinf(r) | (np.isfinite(r) & (r >= hi))
            invalid = np.isnan(r) | np.isneginf(r) | (np.isfinite(r) & (r < lo))
        want = r.copy()
        want[invalid] = np.nan
        want[no_return] = np.inf
        assert clean.max_range.tolist() == no_return.tolist()
        assert clean.valid.tolist() == (~(invalid | no_return)).tolist()
        assert clean.n_invalid == int(invalid.sum())
        assert clean.ranges.tobytes() == want.tobytes()
