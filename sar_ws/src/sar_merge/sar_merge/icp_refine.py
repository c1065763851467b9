"""Fine alignment on occupied cells: trimmed point-to-point ICP (after 4.2.3's RANSAC).

Keypoint positions are only good to a cell or two; the occupied cells of both maps (every
wall cell, not just keypoints) pin the transform down further. Each round pairs every occupied
cell of B, moved by the current estimate, with its nearest occupied cell of A, keeps pairs
closer than a trimming distance that shrinks from ``max_distance`` to 1.5 cells, and refits
the rigid transform by least squares (Kabsch). Nearest cells come from a distance transform
of A computed once (constant time per query) instead of a k-d tree.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sar_merge.ransac import kabsch_2d


class NearestOccupied:
    """Nearest occupied cell of a grid for any pixel, from one labelled distance transform."""

    def __init__(self, occupied: np.ndarray, known: np.ndarray | None = None):
        """Args:
            occupied: boolean grid of occupied cells (pixel (u, v) = (column, row)).
            known: optional boolean grid of known cells; queries outside it find nothing.
        """
        occupied = np.asarray(occupied, bool)
        self.shape = occupied.shape
        self.n = int(occupied.sum())
        self.known = None if known is None else np.asarray(known, bool)
        if self.n == 0:
            return
        _, labels = cv2.distanceTransformWithLabels(
            (~occupied).astype(np.uint8), cv2.DIST_L2, 5, labelType=cv2.DIST_LABEL_PIXEL)
        # labels number the zero (occupied) pixels in row-major scan order, from 1
        rows, cols = np.nonzero(occupied)
        self.label_xy = np.zeros((self.n + 1, 2))
        self.label_xy[1:, 0] = cols
        self.label_xy[1:, 1] = rows
        self.labels = labels

    def query(self, pts: np.ndarray, max_distance: float) -> tuple[np.ndarray, np.ndarray]:
        """Nearest occupied cell (pixel coordinates) of each point and a validity mask
        (inside the grid, inside ``known`` if given, and within ``max_distance``)."""
        pts = np.asarray(pts, float)
        out = np.zeros_like(pts)
        if self.n == 0 or len(pts) == 0:
            return out, np.zeros(len(pts), bool)
        u = np.rint(pts[:, 0]).astype(np.int64)
        v = np.rint(pts[:, 1]).astype(np.int64)
        ok = (u >= 0) & (u < self.shape[1]) & (v >= 0) & (v < self.shape[0])
        ui, vi = u[ok], v[ok]
        near = self.label_xy[self.labels[vi, ui]]
        out[ok] = near
        if self.known is not None:
            ok[ok] = self.known[vi, ui]
        d = np.linalg.norm(out - pts, axis=1)
        ok &= d <= max_distance
        return out, ok


@dataclass(frozen=True)
class IcpResult:
    """Attributes:
        H: refined 3 x 3 pixel transform B -> A.
        rmse: root-mean-square distance (pixels) of the kept pairs.
        matched_fraction: share of B's sampled points that found a partner.
        iterations: rounds run.
    """

    H: np.ndarray
    rmse: float
    matched_fraction: float
    iterations: int


def icp_rigid(nearest_a: NearestOccupied, pts_b: np.ndarray, H0: np.ndarray,
              rng: np.random.Generator, max_distance: float = 3.0, iterations: int = 15,
              max_points: int = 4000, min_pairs: int = 10) -> IcpResult:
    """Refine H0 so that R p_B + t lands on A's occupied cells.

    Args:
        nearest_a: nearest-occupied lookup of map A (with A's known cells, so B points that
            land where A knows nothing are left out instead of pulling towards the overlap's
            edge).
        pts_b: (N, 2) pixel coordinates of B's occupied cells.
        H0: initial 3 x 3 pixel transform B -> A.
        rng: seeded generator for subsampling B's points.
        max_distance: initial pair trimming distance [pixels].
        iterations: maximum rounds; stops early when the update is below 0.01 pixel.
        max_points: subsample B's points to at most this many.
        min_pairs: stop (keep the last estimate) when fewer pairs remain.
    """
    H = np.asarray(H0, dtype=float).copy()
    if nearest_a.n < min_pairs or len(pts_b) < min_pairs:
        return IcpResult(H, float("inf"), 0.0, 0)
    if len(pts_b) > max_points:
        pts_b = pts_b[rng.choice(len(pts_b), max_points, replace=False)]
    rmse, frac, it = float("inf"), 0.0, 0
    for it in range(1, iterations + 1):  # noqa: B007 - reported after the loop
        moved = pts_b @ H[:2, :2].T + H[:2, 2]
        dmax = max(1.5, max_distance * (1.0 - (it - 1) / iterations))
        near, ok = nearest_a.query(moved, dmax)
        frac = float(ok.mean())
        if ok.sum() < min_pairs:
            break
        rmse = float(np.sqrt(np.mean(np.sum((near[ok] - moved[ok]) ** 2, axis=1))))
        th, tx, ty = kabsch_2d(pts_b[ok], near[ok])
        c, s = np.cos(th), np.sin(th)
        H_new = np.array([[c, -s, tx], [s, c, ty], [0.0, 0.0, 1.0]])
        delta = np.abs(H_new[:2, 2] - H[:2, 2]).max() + 50.0 * np.abs(H_new[0, 1] - H[0, 1])
        H = H_new
        if delta < 0.01 and dmax <= 1.5:
            break
    return IcpResult(H, rmse, frac, it)
