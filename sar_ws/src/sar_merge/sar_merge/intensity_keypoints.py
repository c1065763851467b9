"""Intensity keypoints: SIFT on the rendered grid and ratio-test matching (dissertation 4.2.1).

OpenCV's SIFT implements what section 4.2.1 describes: difference-of-Gaussian scale space
(eqs. 4.13-4.15), extrema against 26 neighbours, low-contrast rejection, orientation from the
pixel-difference gradients of eqs. 4.16-4.19 and 128-element descriptors. Matching is
nearest neighbour in descriptor space with Lowe's ratio test, which drops keypoints whose best
match is not clearly better than the second best (repetitive structure).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class IntensityFeatures:
    """SIFT keypoints of one image.

    Attributes:
        points: (N, 2) float pixel coordinates (u = column, v = row).
        angles: (N,) keypoint orientation (rad, counter-clockwise in the grid frame).
        sizes: (N,) keypoint diameter (pixels).
        descriptors: (N, 128) float32 descriptors.
    """

    points: np.ndarray
    angles: np.ndarray
    sizes: np.ndarray
    descriptors: np.ndarray

    def __len__(self) -> int:
        return int(self.points.shape[0])


def _empty() -> IntensityFeatures:
    return IntensityFeatures(np.zeros((0, 2)), np.zeros(0), np.zeros(0),
                             np.zeros((0, 128), np.float32))


def detect_sift(image: np.ndarray, mask: np.ndarray | None = None, max_features: int = 1500,
                contrast_threshold: float = 0.02) -> IntensityFeatures:
    """Detect and describe SIFT keypoints.

    Args:
        image: uint8 grey image (``render.render_intensity``).
        mask: optional uint8/bool mask of pixels where keypoints may lie.
        max_features: keep at most this many (strongest) keypoints.
        contrast_threshold: DoG contrast threshold; 0.02 as in 4.2.1 (OpenCV's default 0.04 is
            for photographs; maps have little texture).
    """
    sift = cv2.SIFT_create(nfeatures=max_features, contrastThreshold=contrast_threshold)
    m = None if mask is None else (np.asarray(mask) > 0).astype(np.uint8) * 255
    kps, desc = sift.detectAndCompute(image, m)
    if not kps or desc is None:
        return _empty()
    pts = np.array([k.pt for k in kps], dtype=float)
    # OpenCV's angle is in degrees, measured clockwise in image coordinates with v down;
    # our image has v along +y, so the same number is counter-clockwise in the grid frame.
    angles = np.deg2rad(np.array([k.angle for k in kps], dtype=float))
    sizes = np.array([k.size for k in kps], dtype=float)
    return IntensityFeatures(pts, angles, sizes, desc.astype(np.float32))


def match_ratio(fa: IntensityFeatures, fb: IntensityFeatures, ratio: float = 0.8,
                max_matches: int = 600, second_ratio: float = 0.0
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ratio-test nearest-neighbour matching, B -> A.

    Args:
        fa, fb: features of map A and map B.
        ratio: accept when d1 < ratio * d2 (Lowe's test).
        max_matches: keep the best this many by ratio.
        second_ratio: when > 0, a B keypoint that fails the ratio test still contributes
            both its nearest and second-nearest A keypoints if d1 < second_ratio * d2...
            i.e. always (second_ratio >= 1) in repetitive places (identical pillars, boxes),
            where the ratio test discards exactly the correct matches; RANSAC's geometric
            consistency then picks the right one.

    Returns:
        (idx_a, idx_b, score) arrays of matched indices and a quality in (0, 1]
        (1 - d1/d2), sorted best first.
    """
    if len(fa) < 2 or len(fb) < 1:
        z = np.zeros(0, dtype=int)
        return z, z, np.zeros(0)
    matcher = cv2.BFMatcher(cv2.NORM_L2)
    knn = matcher.knnMatch(fb.descriptors, fa.descriptors, k=2)
    ia, ib, sc = [], [], []
    for pair in knn:
        if len(pair) < 2:
            continue
        m, n = pair
        q = 1.0 - m.distance / max(n.distance, 1e-9)
        if m.distance < ratio * n.distance:
            ia.append(m.trainIdx)
            ib.append(m.queryIdx)
            sc.append(q)
        elif second_ratio > 0 and m.distance < second_ratio * n.distance:
            # ambiguous: keep both candidates, ranked below every unambiguous match
            ia += [m.trainIdx, n.trainIdx]
            ib += [m.queryIdx, n.queryIdx]
            sc += [0.01 * q, 0.005 * q]
    ia_a, ib_a, sc_a = np.array(ia, dtype=int), np.array(ib, dtype=int), np.array(sc)
    order = np.argsort(-sc_a, kind="stable")[:max_matches]
    return ia_a[order], ib_a[order], sc_a[order]
