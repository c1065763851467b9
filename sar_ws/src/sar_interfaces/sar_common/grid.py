"""Occupancy values, probabilities and log-odds on numpy grids.

Array convention used by the whole project: a grid is a 2-D array indexed ``[row, col]`` with
``row`` along +y and ``col`` along +x of the grid frame, row 0 at the origin -- the memory
order of nav_msgs/OccupancyGrid ``data``. Images (PGM, PNG) have row 0 at the top, so file
readers/writers flip rows; nothing else does.

Occupancy values follow nav_msgs/OccupancyGrid: -1 unknown, 0 free .. 100 occupied (int8).
Log-odds follow the dissertation's eqs. 3.4-3.6: l = log(p / (1 - p)), p = 1 - 1/(1 + exp(l)).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

UNKNOWN = -1
FREE = 0
OCCUPIED = 100


@dataclass(frozen=True)
class GridMeta:
    """Where a grid sits in its frame.

    Attributes:
        resolution: cell edge length (m/cell), finite and > 0.
        origin_x: x of the outer corner of cell (0, 0) in the frame (m).
        origin_y: y of that corner (m).
        origin_yaw: rotation of the grid about that corner (rad); map_server maps use 0.
        frame_id: the frame the grid is expressed in, e.g. "r1/map".
    """

    resolution: float
    origin_x: float = 0.0
    origin_y: float = 0.0
    origin_yaw: float = 0.0
    frame_id: str = ""

    def world_to_cell(self, x: np.ndarray | float, y: np.ndarray | float) -> tuple:
        """Frame coordinates (m) -> (row, col) integer cell indices (may be out of bounds)."""
        dx = np.asarray(x, dtype=float) - self.origin_x
        dy = np.asarray(y, dtype=float) - self.origin_y
        if self.origin_yaw != 0.0:
            c, s = np.cos(self.origin_yaw), np.sin(self.origin_yaw)
            dx, dy = c * dx + s * dy, -s * dx + c * dy
        col = np.floor(dx / self.resolution).astype(np.int64)
        row = np.floor(dy / self.resolution).astype(np.int64)
        return row, col

    def cell_to_world(self, row: np.ndarray | int, col: np.ndarray | int) -> tuple:
        """(row, col) -> frame coordinates (m) of the cell centre."""
        gx = (np.asarray(col, dtype=float) + 0.5) * self.resolution
        gy = (np.asarray(row, dtype=float) + 0.5) * self.resolution
        if self.origin_yaw != 0.0:
            c, s = np.cos(self.origin_yaw), np.sin(self.origin_yaw)
            gx, gy = c * gx - s * gy, s * gx + c * gy
        return gx + self.origin_x, gy + self.origin_y


def occupancy_to_probability(occ: np.ndarray, unknown: float = np.nan) -> np.ndarray:
    """int8 occupancy (-1, 0..100) -> float32 probability of occupancy; unknown -> `unknown`."""
    occ = np.asarray(occ)
    p = occ.astype(np.float32) / 100.0
    p[occ < 0] = unknown
    return p


def probability_to_occupancy(p: np.ndarray) -> np.ndarray:
    """Probability (NaN = unknown) -> int8 occupancy, rounded to whole percent."""
    p = np.asarray(p, dtype=np.float32)
    occ = np.full(p.shape, UNKNOWN, dtype=np.int8)
    known = np.isfinite(p)
    occ[known] = np.clip(np.rint(p[known] * 100.0), 0, 100).astype(np.int8)
    return occ


def logodds_to_probability(logodds: np.ndarray) -> np.ndarray:
    """Eq. 3.6: p = 1 - 1 / (1 + exp(l)), computed stably."""
    return (1.0 / (1.0 + np.exp(-np.asarray(logodds, dtype=np.float32)))).astype(np.float32)


def probability_to_logodds(p: np.ndarray, eps: float = 1e-4) -> np.ndarray:
    """Eq. 3.4: l = log(p / (1 - p)), p clipped to [eps, 1 - eps]."""
    p = np.clip(np.asarray(p, dtype=np.float32), eps, 1.0 - eps)
    return np.log(p / (1.0 - p)).astype(np.float32)


def logodds_to_occupancy(logodds: np.ndarray, observed: np.ndarray | None = None) -> np.ndarray:
    """Log-odds grid -> int8 occupancy.

    Args:
        logodds: log-odds per cell; 0 is the prior (p = 0.5).
        observed: optional boolean mask of cells that were ever updated. Cells outside it are
            unknown (-1). Without a mask, cells at exactly the prior (0.0) are unknown.
    """
    logodds = np.asarray(logodds, dtype=np.float32)
    occ = probability_to_occupancy(logodds_to_probability(logodds))
    unknown = ~observed if observed is not None else (logodds == 0.0)
    occ[unknown] = UNKNOWN
    return occ


def occupancy_to_logodds(occ: np.ndarray) -> np.ndarray:
    """int8 occupancy -> log-odds, unknown -> 0 (the prior)."""
    p = occupancy_to_probability(occ, unknown=0.5)
    return probability_to_logodds(p)


def known_mask(occ: np.ndarray) -> np.ndarray:
    """Boolean mask of cells with a known value."""
    return np.asarray(occ) >= 0


def trinary(occ: np.ndarray, free_below: int = 25, occupied_from: int = 65) -> np.ndarray:
    """Classify occupancy into -1 unknown / 0 free / 100 occupied (cells in between: unknown)."""
    occ = np.asarray(occ)
    out = np.full(occ.shape, UNKNOWN, dtype=np.int8)
    out[(occ >= 0) & (occ < free_below)] = FREE
    out[occ >= occupied_from] = OCCUPIED
    return out
