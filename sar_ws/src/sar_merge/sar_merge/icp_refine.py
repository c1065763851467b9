"""Fine alignment on occupied cells: trimmed point-to-point ICP (after 4.2.3's RANSAC).

Keypoint positions are only good to a cell or two; the occupied cells of both maps (every
wall cell, not just keypoints) pin the transform down further. Each round pairs every occupied
cell of B, moved by the current estimate, with its nearest occupied cell of A (k-d tree), keeps
pairs closer than ``max_distance`` and refits the rigid transform by least squares (Kabsch).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from sar_merge.ransac import kabsch_2d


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


def icp_rigid(pts_a: np.ndarray, pts_b: np.ndarray, H0: np.ndarray, rng: np.random.Generator,
              max_distance: float = 3.0, iterations: int = 15, max_points: int = 4000,
              tree_a: cKDTree | None = None, min_pairs: int = 10,
              known_a: np.ndarray | None = None) -> IcpResult:
    """Refine H0 so that R p_B + t lands on A's occupied cells.

    Args:
        pts_a, pts_b: (N, 2) pixel coordinates of occupied cells.
        H0: initial 3 x 3 pixel transform B -> A.
        rng: seeded generator for subsampling B's points.
        max_distance: pairs farther apart (pixels) are dropped (trimming).
        iterations: maximum rounds; stops early when the update is below 0.01 pixel.
        max_points: subsample B's points to at most this many.
        tree_a: optional prebuilt k-d tree over pts_a.
        min_pairs: stop (keep the last estimate) when fewer pairs remain.
        known_a: optional boolean grid of A's known cells; B points landing outside it have
            no counterpart to find and are left out (they would pull towards the nearest
            wall of the overlap's edge).
    """
    H = np.asarray(H0, dtype=float).copy()
    if len(pts_a) < min_pairs or len(pts_b) < min_pairs:
        return IcpResult(H, float("inf"), 0.0, 0)
    if len(pts_b) > max_points:
        pts_b = pts_b[rng.choice(len(pts_b), max_points, replace=False)]
    tree = tree_a if tree_a is not None else cKDTree(pts_a)
    rmse, frac, it = float("inf"), 0.0, 0
    for it in range(1, iterations + 1):  # noqa: B007 - reported after the loop
        moved = pts_b @ H[:2, :2].T + H[:2, 2]
        # shrink the trimming distance as the estimate settles (coarse to fine)
        dmax = max(1.5, max_distance * (1.0 - (it - 1) / iterations))
        d, idx = tree.query(moved, distance_upper_bound=dmax)
        ok = np.isfinite(d)
        if known_a is not None:
            u = np.rint(moved[:, 0]).astype(np.int64)
            v = np.rint(moved[:, 1]).astype(np.int64)
            inside = (u >= 0) & (u < known_a.shape[1]) & (v >= 0) & (v < known_a.shape[0])
            ok_known = np.zeros(len(moved), bool)
            ok_known[inside] = known_a[v[inside], u[inside]]
            ok &= ok_known
        frac = float(ok.mean())
        if ok.sum() < min_pairs:
            break
        rmse = float(np.sqrt(np.mean(d[ok] ** 2)))
        th, tx, ty = kabsch_2d(pts_b[ok], pts_a[idx[ok]])
        c, s = np.cos(th), np.sin(th)
        H_new = np.array([[c, -s, tx], [s, c, ty], [0.0, 0.0, 1.0]])
        delta = np.abs(H_new[:2, 2] - H[:2, 2]).max() + 50.0 * np.abs(H_new[0, 1] - H[0, 1])
        H = H_new
        if delta < 0.01:
            break
    return IcpResult(H, rmse, frac, it)
