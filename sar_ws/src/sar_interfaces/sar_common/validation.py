"""Validation of incoming grids and scans, shared by every node and offline tool.

Each check raises a ValueError subclass whose message says exactly what was wrong, so a node
can log it in one line and drop the message, and a command can exit non-zero with it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DEFAULT_MAX_GRID_DIM = 8192          # cells per side accepted from outside
DEFAULT_MAX_GRID_CELLS = 40_000_000  # about 40 MB of int8


class GridValidationError(ValueError):
    """An occupancy grid (message or file) is malformed or too large."""


class ScanValidationError(ValueError):
    """A laser scan is malformed."""


def validate_grid_fields(
    width: int,
    height: int,
    resolution: float,
    data_length: int,
    max_dim: int = DEFAULT_MAX_GRID_DIM,
    max_cells: int = DEFAULT_MAX_GRID_CELLS,
    origin: tuple[float, float] = (0.0, 0.0),
) -> None:
    """Check the header fields of an occupancy grid before its data is touched.

    Raises:
        GridValidationError: with a one-line reason.
    """
    if not (isinstance(resolution, float | int) and math.isfinite(resolution) and resolution > 0):
        raise GridValidationError(f"resolution must be finite and > 0, got {resolution!r}")
    if width < 0 or height < 0:
        raise GridValidationError(f"negative size {width} x {height}")
    if width > max_dim or height > max_dim:
        raise GridValidationError(
            f"grid {width} x {height} exceeds the limit of {max_dim} cells per side")
    if width * height > max_cells:
        raise GridValidationError(
            f"grid {width} x {height} = {width * height} cells exceeds the limit of {max_cells}")
    if data_length != width * height:
        raise GridValidationError(
            f"data length {data_length} != width x height = {width} x {height} = {width * height}")
    if not all(math.isfinite(v) for v in origin):
        raise GridValidationError(f"origin must be finite, got {origin}")


def validate_grid_values(data: np.ndarray) -> None:
    """Occupancy values must be -1 or 0..100."""
    data = np.asarray(data)
    bad = (data < -1) | (data > 100)
    if bad.any():
        raise GridValidationError(
            f"{int(bad.sum())} cells outside -1..100 (first value {int(data[bad].flat[0])})")


@dataclass(frozen=True)
class CleanScan:
    """A scan after sanitising: what the algorithms consume.

    Attributes:
        ranges: float32 ranges; invalid beams are NaN, no-return beams are +inf.
        angles: float32 beam angles (rad) in the sensor frame.
        valid: mask of beams with a usable finite range in [range_min, range_max).
        max_range: mask of beams that reported no return (+inf or >= range_max, REP 117).
        n_invalid: number of beams that were NaN, -inf, negative or below range_min.
    """

    ranges: np.ndarray
    angles: np.ndarray
    valid: np.ndarray
    max_range: np.ndarray
    n_invalid: int


def validate_scan_fields(
    angle_min: float, angle_max: float, angle_increment: float, n_ranges: int,
    range_min: float, range_max: float,
) -> None:
    """Check the geometry fields of a LaserScan.

    Raises:
        ScanValidationError: with a one-line reason.
    """
    for name, v in (("angle_min", angle_min), ("angle_max", angle_max),
                    ("angle_increment", angle_increment), ("range_min", range_min),
                    ("range_max", range_max)):
        if not math.isfinite(v):
            raise ScanValidationError(f"{name} is not finite ({v})")
    if angle_increment == 0.0:
        raise ScanValidationError("angle_increment is 0")
    if n_ranges == 0:
        raise ScanValidationError("scan has no ranges")
    if range_max <= 0 or range_min < 0 or range_min >= range_max:
        raise ScanValidationError(f"bad range limits [{range_min}, {range_max}]")
    expected = (angle_max - angle_min) / angle_increment + 1.0
    # Drivers disagree on whether angle_max is inclusive; allow one beam either way.
    if expected < 0 or abs(expected - n_ranges) > 1.5:
        raise ScanValidationError(
            f"{n_ranges} ranges contradict the angle fields, which imply {expected:.1f}")


def sanitize_scan(
    ranges: np.ndarray, angle_min: float, angle_increment: float,
    range_min: float, range_max: float,
) -> CleanScan:
    """Classify beams per REP 117 without raising on bad values: NaN, -inf, negative or
    too-short ranges become invalid (counted), +inf and >= range_max become no-return."""
    r = np.array(ranges, dtype=np.float32)
    angles = (angle_min + angle_increment * np.arange(r.size)).astype(np.float32)
    with np.errstate(invalid="ignore"):
        if math.isfinite(range_min) and math.isfinite(range_max):
            # NaN compares false, -inf lies below and +inf above finite limits: two
            # comparisons give the classes of the tests below (it runs on every scan twice)
            no_return = r >= range_max
            invalid = ~(r >= range_min)
        else:
            no_return = np.isposinf(r) | (np.isfinite(r) & (r >= range_max))
            invalid = np.isnan(r) | np.isneginf(r) | (np.isfinite(r) & (r < range_min))
    r[invalid] = np.nan
    r[no_return] = np.inf
    valid = ~(invalid | no_return)
    return CleanScan(r, angles, valid, no_return, int(np.count_nonzero(invalid)))


def validate_scan(
    ranges: np.ndarray, angle_min: float, angle_max: float, angle_increment: float,
    range_min: float, range_max: float,
) -> None:
    """Strict check: field geometry, and every range finite and non-negative or +inf.

    Raises:
        ScanValidationError: naming how many beams were NaN or negative.
    """
    r = np.asarray(ranges, dtype=np.float32)
    validate_scan_fields(angle_min, angle_max, angle_increment, r.size, range_min, range_max)
    n_nan = int(np.isnan(r).sum())
    with np.errstate(invalid="ignore"):
        n_neg = int((r < 0).sum())
    if n_nan or n_neg:
        raise ScanValidationError(f"scan has {n_nan} NaN and {n_neg} negative ranges")
