"""Area keypoints: connected obstacle components and their moments (dissertation 4.2.2).

The grid is binarised (obstacle vs. not), connected components are labelled (OpenCV's
two-pass labelling, as in the text), and for each component the centroid (eqs. 4.20, 4.21),
area (4.22) and the orientation of its axis of least second moment (eqs. 4.23-4.26, 4.43:
tan 2 theta = b / (a - c)) are computed. The axis is defined only up to 180 degrees; the sign
of the third moment along it (the skewness of the mass distribution) picks one direction,
and components whose skewness is too small to tell get ``flip_ambiguous``, so RANSAC tries
both. Components are matched by area and shape (eccentricity and log Hu invariants), which are
invariant to rotation and translation.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class AreaFeatures:
    """Connected obstacle components of one binary grid.

    Attributes:
        centroids: (N, 2) pixel coordinates (u, v) of the centre of mass (eqs. 4.20, 4.21).
        areas: (N,) area in cells (eq. 4.22).
        angles: (N,) orientation of the major axis (rad), eq. 4.23, direction by skewness.
        eccentricity: (N,) 1 - minor/major second-moment ratio, 0 = round (no orientation).
        flip_ambiguous: (N,) True when the 180-degree ambiguity could not be resolved.
        shape: (N, 4) shape descriptor: log Hu moments 1..3 and eccentricity.
    """

    centroids: np.ndarray
    areas: np.ndarray
    angles: np.ndarray
    eccentricity: np.ndarray
    flip_ambiguous: np.ndarray
    shape: np.ndarray

    def __len__(self) -> int:
        return int(self.centroids.shape[0])


def _empty() -> AreaFeatures:
    z = np.zeros(0)
    return AreaFeatures(np.zeros((0, 2)), z, z, z, np.zeros(0, bool), np.zeros((0, 4)))


def component_moments(mask: np.ndarray) -> tuple[float, float, float, float, float, float]:
    """Centroid, area and orientation of one binary component (eqs. 4.20-4.26).

    Returns:
        (x_bar, y_bar, area, theta, eccentricity, skew) with theta the major-axis direction
        (rad), chosen so the third moment along it is >= 0, and skew that normalised third
        moment (0 when the shape is symmetric about its minor axis).
    """
    ys, xs = np.nonzero(mask)
    area = float(xs.size)                                   # eq. 4.22
    if area == 0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    xb, yb = xs.mean(), ys.mean()                           # eqs. 4.20, 4.21
    xp, yp = xs - xb, ys - yb
    a = float((xp * xp).sum())                              # eq. 4.24
    b = 2.0 * float((xp * yp).sum())                        # eq. 4.25
    c = float((yp * yp).sum())                              # eq. 4.26
    theta = 0.5 * np.arctan2(b, a - c)                      # eq. 4.23 / 4.43
    # eigenvalues of the second-moment matrix -> elongation
    half = 0.5 * np.hypot(a - c, b)
    lmax, lmin = 0.5 * (a + c) + half, 0.5 * (a + c) - half
    ecc = 1.0 - np.sqrt(max(lmin, 0.0) / lmax) if lmax > 0 else 0.0
    s = xp * np.cos(theta) + yp * np.sin(theta)             # coordinate along the major axis
    m3 = float((s ** 3).mean())
    sd = float(np.sqrt((s ** 2).mean())) or 1.0
    skew = m3 / sd ** 3
    if skew < 0:
        theta += np.pi
        skew = -skew
    return float(xb), float(yb), area, float(theta), float(ecc), float(skew)


def extract_components(obstacles: np.ndarray, min_area: int = 6, max_area: int | None = None,
                       min_skew: float = 0.15, max_components: int = 400,
                       connectivity: int = 8) -> AreaFeatures:
    """Label connected obstacle components and describe each (4.2.2), vectorised over all
    components (the same quantities as :func:`component_moments`, from per-label sums).

    Args:
        obstacles: boolean grid, True = obstacle (``render.obstacle_mask``).
        min_area: components smaller than this (cells) are noise and dropped.
        max_area: components larger than this (cells) are dropped (a map-wide wall network
            describes the whole map, not a landmark); default: a quarter of the grid.
        min_skew: below this normalised third moment the direction of the axis is ambiguous.
        max_components: keep the largest this many.
        connectivity: 4 or 8.
    """
    b = np.asarray(obstacles, dtype=np.uint8)
    if b.size == 0 or not b.any():
        return _empty()
    if max_area is None:
        max_area = max(min_area + 1, b.size // 4)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(b, connectivity=connectivity)
    areas = stats[:, cv2.CC_STAT_AREA].astype(float)
    keep = np.nonzero((areas >= min_area) & (areas <= max_area))[0]
    keep = keep[keep > 0]
    if keep.size == 0:
        return _empty()
    keep = keep[np.argsort(-areas[keep], kind="stable")][:max_components]
    # map kept labels to 0..K-1, everything else to K (discarded)
    remap = np.full(n, keep.size, np.int64)
    remap[keep] = np.arange(keep.size)
    ys, xs = np.nonzero(b)
    lab = remap[labels[ys, xs]]
    sel = lab < keep.size
    lab, xs, ys = lab[sel], xs[sel].astype(float), ys[sel].astype(float)
    k = keep.size

    def bsum(w):
        return np.bincount(lab, weights=w, minlength=k)

    A = bsum(np.ones_like(xs))                                      # eq. 4.22
    xb, yb = bsum(xs) / A, bsum(ys) / A                             # eqs. 4.20, 4.21
    xp, yp = xs - xb[lab], ys - yb[lab]
    a = bsum(xp * xp)                                               # eq. 4.24
    bb = 2.0 * bsum(xp * yp)                                        # eq. 4.25
    c = bsum(yp * yp)                                               # eq. 4.26
    theta = 0.5 * np.arctan2(bb, a - c)                             # eq. 4.23 / 4.43
    half = 0.5 * np.hypot(a - c, bb)
    lmax, lmin = 0.5 * (a + c) + half, np.maximum(0.5 * (a + c) - half, 0.0)
    ecc = np.where(lmax > 0, 1.0 - np.sqrt(lmin / np.where(lmax > 0, lmax, 1.0)), 0.0)
    sax = xp * np.cos(theta[lab]) + yp * np.sin(theta[lab])         # along the major axis
    m3 = bsum(sax ** 3) / A
    sd = np.sqrt(bsum(sax ** 2) / A)
    skew = m3 / np.where(sd > 0, sd, 1.0) ** 3
    theta = np.where(skew < 0, theta + np.pi, theta)                # 180-degree ambiguity
    skew = np.abs(skew)
    # Hu invariants 1..3 from normalised central moments eta_pq = mu_pq / mu00^(1+(p+q)/2)
    mu20, mu02, mu11 = a, c, bb / 2.0
    mu30, mu03 = bsum(xp ** 3), bsum(yp ** 3)
    mu21, mu12 = bsum(xp * xp * yp), bsum(xp * yp * yp)
    n2, n3 = A ** 2, A ** 2.5
    e20, e02, e11 = mu20 / n2, mu02 / n2, mu11 / n2
    e30, e03, e21, e12 = mu30 / n3, mu03 / n3, mu21 / n3, mu12 / n3
    hu = np.column_stack([e20 + e02, (e20 - e02) ** 2 + 4 * e11 ** 2,
                          (e30 - 3 * e12) ** 2 + (3 * e21 - e03) ** 2])
    loghu = np.clip(-np.log10(np.abs(hu) + 1e-30), 0.0, 12.0)
    shape = np.column_stack([loghu, ecc])
    return AreaFeatures(np.column_stack([xb, yb]), A, theta, ecc, skew < min_skew, shape)


def match_components(fa: AreaFeatures, fb: AreaFeatures, max_area_ratio: float = 1.5,
                     max_shape_distance: float = 1.0, candidates: int = 2
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Match components B -> A by nearest area and shape (4.2.2).

    Each B component is paired with up to ``candidates`` A components whose areas differ by at
    most the factor ``max_area_ratio`` and whose shape descriptors (log Hu 1..3, eccentricity)
    are within ``max_shape_distance`` (Euclidean), closest first. Several candidates per
    component keep repeated obstacle shapes usable; RANSAC sorts them out.

    Returns:
        (idx_a, idx_b, score) with score in (0, 1], higher = more similar.
    """
    if len(fa) == 0 or len(fb) == 0:
        z = np.zeros(0, dtype=int)
        return z, z, np.zeros(0)
    la, lb = np.log(fa.areas), np.log(fb.areas)
    darea = np.abs(lb[:, None] - la[None, :])                       # (Nb, Na) log area ratio
    dshape = np.linalg.norm(fb.shape[:, None, :] - fa.shape[None, :, :], axis=2)
    ok = (darea <= np.log(max_area_ratio)) & (dshape <= max_shape_distance)
    cost = darea / np.log(max_area_ratio) + dshape / max_shape_distance
    cost = np.where(ok, cost, np.inf)
    k = min(candidates, len(fa))
    order = np.argsort(cost, axis=1, kind="stable")[:, :k]
    ib = np.repeat(np.arange(len(fb)), k)
    ia = order.ravel()
    c = cost[ib, ia]
    good = np.isfinite(c)
    ia, ib, c = ia[good], ib[good], c[good]
    score = 1.0 / (1.0 + c)
    srt = np.argsort(-score, kind="stable")
    return ia[srt], ib[srt], score[srt]
