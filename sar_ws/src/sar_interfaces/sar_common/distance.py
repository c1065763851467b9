"""Exact Euclidean distance transform whose result does not depend on the process.

OpenCV's exact transform (``DIST_MASK_PRECISE``) returns values that differ in the last bits
(up to ~1e-6 cells) with the number of OpenCV threads: a node started with one thread and an
experiment runner or benchmark with two decided differently at the same step of the same
mission (a default mission forked at r1's command of 58.5 s this way: the explorer's path
cost flipped a pure-pursuit choice). Every exact transform of the project goes through
`euclidean_distance`, which always computes on one OpenCV thread (the 3x3 and 5x5 masks do
not depend on the thread count).
"""

from __future__ import annotations

import threading

import cv2
import numpy as np

_ONE_THREAD = threading.Lock()   # cv2.setNumThreads is process-wide


def euclidean_distance(free: np.ndarray) -> np.ndarray:
    """Exact distance (cells, float32) from each nonzero cell to the nearest zero cell.

    Args:
        free: (H, W) uint8 or bool; zero cells are the sources (obstacles).
    """
    src = np.ascontiguousarray(free, dtype=np.uint8)
    with _ONE_THREAD:
        n = cv2.getNumThreads()
        if n != 1:
            cv2.setNumThreads(1)
        try:
            return cv2.distanceTransform(src, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
        finally:
            if n != 1:
                cv2.setNumThreads(n)
