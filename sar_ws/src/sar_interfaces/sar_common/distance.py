"""Exact Euclidean distance transform with a reproducible result.

OpenCV's exact transform (``DIST_MASK_PRECISE``, 5.1) returns distances whose last bits
(up to ~5e-7 cells) change from call to call on the same input, and with the number of
OpenCV threads. In a lockstep mission that was enough to flip one pure-pursuit choice of the
explorer's path cost, so the same seed gave different missions (the default mission forked
at r1's command of 58.5 s: w = 0.079827 or 0.087271 rad/s on identical inputs, at random).
The exact transform's squared distances are integers (cells), so `euclidean_distance` rounds
the square to the nearest integer and takes the root again: exact and the same every time
(equal to scipy.ndimage.distance_transform_edt, at a tenth of its cost). Every exact
transform of the project goes through it; the 3x3 and 5x5 masks are deterministic.
"""

from __future__ import annotations

import cv2
import numpy as np


def euclidean_distance(free: np.ndarray) -> np.ndarray:
    """Exact distance (cells, float32) from each nonzero cell to the nearest zero cell.

    Args:
        free: (H, W) uint8 or bool; zero cells are the sources (obstacles).
    """
    src = np.ascontiguousarray(free, dtype=np.uint8)
    d = cv2.distanceTransform(src, cv2.DIST_L2, cv2.DIST_MASK_PRECISE).astype(np.float64)
    return np.sqrt(np.rint(d * d)).astype(np.float32)
