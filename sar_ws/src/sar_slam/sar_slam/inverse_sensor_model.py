"""Inverse laser sensor model and log-odds cell update (dissertation eqs. 3.14 and 3.15).

Eq. 3.15 assigns every cell m_i, for beam n of scan z_t taken at pose x_t:

* P_prior if z_{t,n} is a maximum-range reading or m_i is not covered by the beam,
* P_free  if the cell lies before the measured range (dist(x_t, m_i) < z_{t,n} - r),
* P_occ   if |z_{t,n} - dist(x_t, m_i)| < r (the cell holding the end point), r = resolution.

Eq. 3.14 (with 3.4-3.6) turns this into the additive update l_t = l_{t-1} + l(P) - l_0 per cell
covered by the scan. Every cell is updated at most once per scan (algorithm 3.4.1 loops over
cells, not beams): a cell crossed by several beams counts once, and "occupied" wins over "free"
when one beam ends in a cell another beam passes through.

Ray traversal is vectorised: the beams are prepared once per scan in the robot's body frame
(``ScanRays``); for a stack of particle poses all beam segments of all particles are
transformed together and traversed cell by cell (Bresenham, 8-connected) by ONE
``cv2.polylines`` call over the stacked windows (one polyline per particle), end-point cells
are scattered with numpy -- no Python loop over beams or particles. Drawing into one image
de-duplicates cells, which come back as lists: the update touches only them.

Option beyond the dissertation (``clear_no_return``, GMapping's ``maxUrange`` behaviour): a beam
with no return proves free space up to the usable range, so it may carve free cells instead of
leaving the prior. Off, the update is exactly eq. 3.15.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class InverseSensorModel:
    """Probabilities of eq. 3.15 and the log-odds clamp.

    Attributes:
        p_free: P_free, occupancy probability of a cell a beam passed through (0 < p < 0.5).
        p_occ: P_occ, occupancy probability of the end-point cell (0.5 < p < 1).
        p_prior: P_prior = p(m_i) of eq. 3.14, 0.5 (no knowledge) by default.
        logodds_min: lower clamp of a cell's log-odds (keeps the map able to change).
        logodds_max: upper clamp.
        clear_no_return: carve free space along no-return beams up to the usable range
            (GMapping); False gives eq. 3.15's "P_prior for a maximum range reading".
    """

    p_free: float = 0.4
    p_occ: float = 0.75
    p_prior: float = 0.5
    logodds_min: float = -4.0
    logodds_max: float = 4.0
    clear_no_return: bool = True

    def __post_init__(self) -> None:
        if not 0.0 < self.p_free < self.p_prior < self.p_occ < 1.0:
            raise ValueError(
                f"need 0 < p_free < p_prior < p_occ < 1, got {self.p_free}, {self.p_prior}, "
                f"{self.p_occ}")
        if not self.logodds_min < 0.0 < self.logodds_max:
            raise ValueError("need logodds_min < 0 < logodds_max")

    @property
    def l0(self) -> float:
        """Log-odds of the prior, eq. 3.4 applied to p(m_i)."""
        return math.log(self.p_prior / (1.0 - self.p_prior))

    @property
    def l_free(self) -> float:
        """Increment l(P_free) - l_0 of eq. 3.14."""
        return math.log(self.p_free / (1.0 - self.p_free)) - self.l0

    @property
    def l_occ(self) -> float:
        """Increment l(P_occ) - l_0 of eq. 3.14."""
        return math.log(self.p_occ / (1.0 - self.p_occ)) - self.l0


@dataclass(frozen=True)
class ScanRays:
    """One scan prepared for map updates and matching, in the robot's body frame (m).

    Attributes:
        origin: (2,) laser position in the body frame.
        hits: (M, 2) end points of beams that returned within the usable range.
        ends: (R, 2) far ends of the free-space segments from the origin: the hit points
            (whose own cell is then marked occupied) and, for beams that carve without a
            hit, the point at the usable range.
    """

    origin: np.ndarray
    hits: np.ndarray
    ends: np.ndarray


def build_scan_rays(ranges: np.ndarray, angles: np.ndarray, valid: np.ndarray,
                    no_return: np.ndarray, laser_pose: tuple[float, float, float],
                    max_range_used: float, clear_no_return: bool = True,
                    hit_offset: float = 0.0) -> ScanRays:
    """Turn a sanitised scan into body-frame end points and free-space segments.

    Args:
        ranges: (B,) ranges (m); entries not `valid` are ignored.
        angles: (B,) beam angles in the laser frame (rad).
        valid: (B,) beams with a finite return.
        no_return: (B,) beams that saw nothing (REP 117 +inf, or >= range_max).
        laser_pose: (x, y, yaw) of the laser in the body frame (m, m, rad).
        max_range_used: returns beyond this (m) are treated as no-return beyond it: they
            prove free space up to it but no obstacle.
        clear_no_return: whether no-return beams carve free space (see module docstring).
        hit_offset: the end point is placed this far (m) beyond the measured range. A
            return marks the obstacle's surface, which lies on a cell boundary as often as
            not, so the cell holding the exact end point is the free cell in front of the
            surface about half the time; half a cell further (within eq. 3.15's occupied
            band |z - dist| < r) is the cell inside the obstacle. The same shifted points are
            used for matching, so map and scan stay consistent and no pose bias arises.

    Returns:
        ScanRays in the body frame.
    """
    ranges = np.asarray(ranges, dtype=np.float64)
    angles = np.asarray(angles, dtype=np.float64)
    valid = np.asarray(valid, dtype=bool)
    no_return = np.asarray(no_return, dtype=bool)
    lx, ly, lyaw = (float(v) for v in laser_pose)
    with np.errstate(invalid="ignore"):
        hit = valid & (ranges < max_range_used)
        beyond = valid & (ranges >= max_range_used)
    carve = (no_return | beyond) if clear_no_return else np.zeros_like(hit)
    a = angles + lyaw
    dirs = np.stack([np.cos(a), np.sin(a)], axis=1)
    origin = np.array([lx, ly])
    hits = origin + dirs[hit] * (ranges[hit, None] + hit_offset)
    ends = np.concatenate([hits, origin + dirs[carve] * float(max_range_used)], axis=0)
    return ScanRays(origin=origin, hits=hits, ends=ends)


def transform_points(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Body-frame points (P, 2) -> map frame for one pose (x, y, theta)."""
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    out = np.empty_like(points)
    out[:, 0] = pose[0] + c * points[:, 0] - s * points[:, 1]
    out[:, 1] = pose[1] + s * points[:, 0] + c * points[:, 1]
    return out


def scan_cell_masks(rays: ScanRays, pose: np.ndarray, resolution: float, row0: int, col0: int,
                    shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Cells of a window that eq. 3.15 classifies free or occupied for one scan and pose.

    Args:
        rays: the scan in the body frame.
        pose: (3,) robot pose in the map frame.
        resolution: cell size (m).
        row0, col0: global cell index of the window's cell (0, 0) (row = floor(y / r)).
        shape: (H, W) of the window.

    Returns:
        (free, occupied) boolean (H, W) masks, disjoint (occupied wins); the window must
        contain the scan (points outside are clipped to its edge).
    """
    h, w = shape
    free, occ = batch_cell_masks(rays, np.asarray(pose, float)[None, :],
                                 np.array([[row0, col0]]), (1, h, w), resolution)
    return free.reshape(h, w), occ.reshape(h, w)


def covered_logodds(values: np.ndarray, occupied: np.ndarray | bool,
                    model: InverseSensorModel) -> np.ndarray:
    """Eq. 3.14 for the cells a scan covers: l + l(P) - l_0, clamped, in float32.

    Args:
        values: (K,) float32 log-odds of covered cells (each cell once).
        occupied: (K,) bool, or one bool for all: True where eq. 3.15 says occupied (else
            free).

    Returns:
        (K,) float32 updated log-odds. Exactly 0.0 means "never observed"
        (sar_common.grid), so a covered cell landing on it is set to 1e-6.
    """
    inc = np.where(occupied, np.float32(model.l_occ), np.float32(model.l_free))
    out = np.asarray(values, dtype=np.float32) + inc
    np.clip(out, np.float32(model.logodds_min), np.float32(model.logodds_max), out=out)
    out[out == 0.0] = np.float32(1e-6)
    return out


def update_logodds(window: np.ndarray, free: np.ndarray, occupied: np.ndarray,
                   model: InverseSensorModel) -> None:
    """Eq. 3.14 in place on the cells of two disjoint boolean masks of `window`'s shape
    (covered_logodds on them; other cells untouched). `window` is float32, any layout
    (e.g. a view into a larger grid)."""
    if window.dtype != np.float32:
        raise ValueError("window must be float32")
    free = np.asarray(free, dtype=bool)
    occupied = np.asarray(occupied, dtype=bool)
    covered = free | occupied
    window[covered] = covered_logodds(window[covered], occupied[covered], model)


def update_logodds_cells(flat: np.ndarray, free: np.ndarray, occupied: np.ndarray,
                         model: InverseSensorModel) -> None:
    """Eq. 3.14 in place on a flat float32 array at disjoint index lists of free and
    occupied cells (batch_cells, mapped to the array's cells), each index once."""
    if flat.dtype != np.float32 or flat.ndim != 1:
        raise ValueError("flat must be a 1-D float32 array")
    flat[free] = covered_logodds(flat[free], False, model)
    flat[occupied] = covered_logodds(flat[occupied], True, model)


def window_cells(points: np.ndarray, poses: np.ndarray, origins: np.ndarray,
                 shape: tuple[int, int, int], resolution: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Body-frame points (M, 2) as (row, col) (N, M) int32 cells of each particle's window
    (`batch_cells`' windows), clipped to the window edge."""
    _, h, w = shape
    inv = 1.0 / resolution
    c = np.cos(poses[:, 2])[:, None]
    s = np.sin(poses[:, 2])[:, None]
    ox = (poses[:, 0] * inv - origins[:, 1])[:, None]
    oy = (poses[:, 1] * inv - origins[:, 0])[:, None]
    px, py = points[:, 0] * inv, points[:, 1] * inv
    col = np.floor(ox + c * px - s * py).astype(np.int32)
    row = np.floor(oy + s * px + c * py).astype(np.int32)
    np.clip(col, 0, w - 1, out=col)
    np.clip(row, 0, h - 1, out=row)
    return row, col


def batch_cells(rays: ScanRays, poses: np.ndarray, origins: np.ndarray,
                shape: tuple[int, int, int], resolution: float
                ) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 3.15's free and occupied cells for N particles at once on a stack of windows.

    The windows (N, H, W) are stacked vertically into one (N*H, W) image; every beam segment
    of every particle, from the laser cell to the end cell, is traversed (8-connected
    Bresenham) by a single cv2.polylines call, end-point cells are scattered with numpy.
    Each particle's segments are drawn as ONE polyline laser -> end 1 -> laser -> end 2 ...:
    OpenCV draws every segment left to right, so end -> laser covers the same cells as
    laser -> end, and one polyline per particle instead of one per beam saves the per-line
    overhead (about two thirds of the call; the cells are identical). The caller sizes the
    windows so every segment of every pose lies inside its own window (scan extent plus a
    margin the poses stay within); coordinates are clipped to the window edge as a guard, so
    nothing ever reaches a neighbouring particle's window.

    A scan covers a few per cent of its footprint, so the cells come back as lists
    (cv2.findNonZero reads the drawn image once) rather than as masks: the update then
    touches those cells alone (update_logodds_cells).

    Args:
        rays: the scan in the body frame.
        poses: (N, 3) poses in the map frame.
        origins: (N, 2) int global (row0, col0) of each window.
        shape: (N, H, W) of the window stack.
        resolution: cell size (m).

    Returns:
        (free, occupied): (K, 2) int32 (row, col) in the (N*H, W) stack (particle i's
        window holds rows i*H to i*H + H - 1), each in row-major order without repeats,
        disjoint (occupied wins).
    """
    n, h, w = shape

    def cells(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return window_cells(points, poses, origins, shape, resolution)

    stack_row = (np.arange(n, dtype=np.int32) * h)[:, None]
    none = np.zeros((0, 2), dtype=np.int32)
    occ = none
    if rays.hits.shape[0]:
        hr, hc = cells(rays.hits)
        # Sorted unique by sort + neighbour test: np.unique (hash-based in numpy 2.4) took
        # ~5 ms on these ~10 000 indices, this ~0.3 ms; the same array.
        flat = np.sort(((hr + stack_row).astype(np.int64) * w + hc).ravel())
        flat = flat[np.concatenate(([True], flat[1:] != flat[:-1]))]
        occ = np.column_stack(np.divmod(flat, w)).astype(np.int32)
    if not rays.ends.shape[0]:
        return none, occ
    free_img = np.zeros((n * h, w), dtype=np.uint8)
    er, ec = cells(rays.ends)
    orr, occ_ = cells(rays.origin[None, :])
    b = rays.ends.shape[0]
    zigzag = np.empty((n, 2 * b + 1, 2), dtype=np.int32)   # (x, y) = (col, stack row)
    zigzag[:, 0:-1:2, 0] = occ_
    zigzag[:, 0:-1:2, 1] = orr + stack_row
    zigzag[:, 1::2, 0] = ec
    zigzag[:, 1::2, 1] = er + stack_row
    zigzag[:, -1] = zigzag[:, 0]
    cv2.polylines(free_img, zigzag, False, 1, 1, cv2.LINE_8)
    free_img[occ[:, 0], occ[:, 1]] = 0
    pts = cv2.findNonZero(free_img)   # (K, 1, 2) (x, y) in row-major order, or None
    if pts is None:
        return none, occ
    return pts.reshape(-1, 2)[:, ::-1], occ


def batch_cell_masks(rays: ScanRays, poses: np.ndarray, origins: np.ndarray,
                     shape: tuple[int, int, int], resolution: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """batch_cells as (free, occupied) flat boolean masks over the N*H*W stack."""
    free_rc, occ_rc = batch_cells(rays, poses, origins, shape, resolution)
    n, h, w = shape
    free = np.zeros((n * h, w), dtype=bool)
    occ = np.zeros((n * h, w), dtype=bool)
    free[free_rc[:, 0], free_rc[:, 1]] = True
    occ[occ_rc[:, 0], occ_rc[:, 1]] = True
    return free.reshape(-1), occ.reshape(-1)


def ray_extent(rays: ScanRays) -> float:
    """Largest distance (m) of any ray point from the body origin."""
    ext = 0.0
    for pts in (rays.hits, rays.ends):
        if pts.shape[0]:
            ext = max(ext, float(np.sqrt((pts ** 2).sum(axis=1).max())))
    return ext
