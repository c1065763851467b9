"""Baseline for comparison: ORB features + RANSAC similarity, as common ROS map-merge
packages do (e.g. m-explore's ``multirobot_map_merge``: ORB on the grid image, matching,
``estimateAffinePartial2D`` with RANSAC, accepted when the match confidence of OpenCV's
stitching pipeline, inliers / (8 + 0.3 * matches), exceeds a threshold).

No map-agreement verification and no ambiguity test: this is the behaviour the hybrid
method is measured against in ``./sar bench merge``.
"""

from __future__ import annotations

import time

import cv2
import numpy as np

from sar_common.grid import GridMeta
from sar_merge.geometry import matrix_to_xytheta, pixel_to_frame_transform
from sar_merge.merger import MergeResult
from sar_merge.render import rescale_grid


def orb_estimate(grid_a: np.ndarray, meta_a: GridMeta, grid_b: np.ndarray, meta_b: GridMeta,
                 n_features: int = 1500, confidence_threshold: float = 1.0,
                 ransac_threshold: float = 3.0) -> MergeResult:
    """Estimate B -> A with ORB + RANSAC similarity (scale estimated, then dropped).

    Args:
        grid_a, grid_b, meta_a, meta_b: as for ``merger.estimate_transform``.
        n_features: ORB keypoints per map.
        confidence_threshold: accept when inliers / (8 + 0.3 matches) exceeds it.
        ransac_threshold: RANSAC reprojection threshold [pixels].
    """
    t0 = time.perf_counter()
    res = max(meta_a.resolution, meta_b.resolution)
    ga = rescale_grid(np.asarray(grid_a), meta_a.resolution / res)
    gb = rescale_grid(np.asarray(grid_b), meta_b.resolution / res)

    def img(g):  # map_merge renders the raw occupancy: unknown grey, free white, walls black
        out = np.full(g.shape, 127, np.uint8)
        k = g >= 0
        out[k] = (255 - np.clip(g[k].astype(np.int32), 0, 100) * 255 // 100).astype(np.uint8)
        return out

    orb = cv2.ORB_create(nfeatures=n_features)
    ka, da = orb.detectAndCompute(img(ga), None)
    kb, db = orb.detectAndCompute(img(gb), None)

    def fail(reason: str) -> MergeResult:
        return MergeResult(False, method="orb", reason=reason,
                           seconds=time.perf_counter() - t0)

    if da is None or db is None or len(ka) < 3 or len(kb) < 3:
        return fail("too few ORB features")
    matches = cv2.BFMatcher(cv2.NORM_HAMMING, crossCheck=True).match(db, da)
    if len(matches) < 3:
        return fail("too few ORB matches")
    pb = np.float32([kb[m.queryIdx].pt for m in matches])
    pa = np.float32([ka[m.trainIdx].pt for m in matches])
    M, inl = cv2.estimateAffinePartial2D(pb, pa, method=cv2.RANSAC,
                                         ransacReprojThreshold=ransac_threshold)
    if M is None:
        return fail("RANSAC failed")
    n_inl = int(inl.sum())
    conf = n_inl / (8.0 + 0.3 * len(matches))
    s = float(np.hypot(M[0, 0], M[1, 0]))
    H = np.eye(3)
    H[:2] = M
    H[:2, :2] /= max(s, 1e-9)  # rigid part of the similarity
    x, y, th = matrix_to_xytheta(pixel_to_frame_transform(H, meta_a, meta_b, res))
    ok = conf > confidence_threshold
    return MergeResult(ok, x, y, th, float(min(conf / (1.0 + conf), 1.0)), n_inl, "orb",
                       "" if ok else f"match confidence {conf:.2f} <= {confidence_threshold}",
                       time.perf_counter() - t0, {"scale": s})
