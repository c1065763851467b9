"""Planar rigid transforms between grid pixels and map frames (eqs. 4.47, 4.48).

Pixel coordinates are (u, v) = (column, row) with cell centres at integers (OpenCV's
convention); the grid frame puts cell (row, col)'s centre at ((col + 0.5) r, (row + 0.5) r),
then rotates by the origin yaw and shifts by the origin (``sar_common.grid.GridMeta``).
Transforms are 3 x 3 homogeneous matrices; (x, y, theta) tuples follow eq. 4.47.
"""

from __future__ import annotations

import numpy as np

from sar_common.grid import GridMeta


def rigid_matrix(x: float, y: float, theta: float) -> np.ndarray:
    """Eq. 4.47: T = [[cos -sin x], [sin cos y], [0 0 1]]."""
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s, x], [s, c, y], [0.0, 0.0, 1.0]])


def matrix_to_xytheta(T: np.ndarray) -> tuple[float, float, float]:
    """(x, y, theta) of a rigid (or similarity) 3 x 3 matrix; theta in [-pi, pi)."""
    theta = float(np.arctan2(T[1, 0], T[0, 0]))
    return float(T[0, 2]), float(T[1, 2]), theta


def pixel_to_frame(meta: GridMeta, resolution: float | None = None) -> np.ndarray:
    """Matrix taking pixel (u, v) of a grid (optionally resampled to ``resolution``) to its
    frame (metres)."""
    r = meta.resolution if resolution is None else resolution
    c, s = np.cos(meta.origin_yaw), np.sin(meta.origin_yaw)
    R = np.array([[c, -s], [s, c]])
    M = np.eye(3)
    M[:2, :2] = R * r
    M[:2, 2] = R @ np.array([0.5 * r, 0.5 * r]) + np.array([meta.origin_x, meta.origin_y])
    return M


def pixel_to_frame_transform(H_pix: np.ndarray, meta_a: GridMeta, meta_b: GridMeta,
                             resolution: float) -> np.ndarray:
    """Convert a rigid pixel transform (pixels of B's working image -> pixels of A's, both at
    ``resolution`` m/cell) to the frame transform p_A = T p_B."""
    Pa = pixel_to_frame(meta_a, resolution)
    Pb = pixel_to_frame(meta_b, resolution)
    return Pa @ H_pix @ np.linalg.inv(Pb)


def frame_to_pixel_transform(T: np.ndarray, meta_a: GridMeta, meta_b: GridMeta,
                             resolution: float) -> np.ndarray:
    """Inverse of :func:`pixel_to_frame_transform`."""
    Pa = pixel_to_frame(meta_a, resolution)
    Pb = pixel_to_frame(meta_b, resolution)
    return np.linalg.inv(Pa) @ T @ Pb


def apply(T: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Apply a 3 x 3 transform to (N, 2) points."""
    pts = np.asarray(pts, dtype=float).reshape(-1, 2)
    return pts @ T[:2, :2].T + T[:2, 2]
