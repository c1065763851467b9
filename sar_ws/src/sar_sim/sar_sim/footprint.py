"""Exact collision test of circular robot footprints against an occupancy grid.

A disc of radius r centred at p collides when it overlaps any occupied cell square, i.e. when
the distance from p to the closest point of that square is below r; the area outside the map
counts as occupied (the world ends at its map edge). Vectorised over many discs at once.
"""

from __future__ import annotations

import math

import numpy as np

from sar_common.grid import GridMeta


def disc_clearance(occupied: np.ndarray, meta: GridMeta, xy: np.ndarray,
                   search_radius: float) -> np.ndarray:
    """Distance (m) from each point to the nearest occupied cell square, capped at
    `search_radius` (only cells within that radius are examined).

    Args:
        occupied: (H, W) bool grid (grid convention, row along +y).
        meta: its resolution and origin (origin_yaw 0).
        xy: (N, 2) points in the grid's frame (m).
        search_radius: largest distance of interest (m).

    Returns:
        (N,) float64 distances; 0 when the point lies inside an occupied or off-map cell.
    """
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    res = float(meta.resolution)
    h, w = occupied.shape
    k = int(math.ceil(search_radius / res)) + 1
    offs = np.arange(-k, k + 1)
    gx = (xy[:, 0] - meta.origin_x) / res  # continuous cell coordinates
    gy = (xy[:, 1] - meta.origin_y) / res
    c0 = np.floor(gx).astype(np.int64)
    r0 = np.floor(gy).astype(np.int64)
    cols = c0[:, None, None] + offs[None, None, :]   # (N, 1, K)
    rows = r0[:, None, None] + offs[None, :, None]   # (N, K, 1)
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    rr = np.broadcast_to(np.clip(rows, 0, h - 1), inside.shape)
    cc = np.broadcast_to(np.clip(cols, 0, w - 1), inside.shape)
    occ = np.where(inside, occupied[rr, cc], True)
    # Closest point of each cell square [c, c+1] x [r, r+1] to the point, in cells.
    dx = np.maximum(np.maximum(cols - gx[:, None, None], gx[:, None, None] - (cols + 1)), 0.0)
    dy = np.maximum(np.maximum(rows - gy[:, None, None], gy[:, None, None] - (rows + 1)), 0.0)
    d = np.where(occ, np.hypot(dx, dy) * res, np.inf)
    return np.minimum(d.reshape(len(xy), -1).min(axis=1), search_radius)


def discs_collide(occupied: np.ndarray, meta: GridMeta, xy: np.ndarray,
                  radius: np.ndarray | float) -> np.ndarray:
    """Whether discs of `radius` (m) centred at `xy` (N, 2) overlap an obstacle or leave the map.

    Returns:
        (N,) bool.
    """
    radius = np.broadcast_to(np.asarray(radius, dtype=float), (np.atleast_2d(xy).shape[0],))
    if radius.size == 0:
        return np.zeros(0, dtype=bool)
    d = disc_clearance(occupied, meta, xy, float(radius.max()) + meta.resolution)
    return d < radius
