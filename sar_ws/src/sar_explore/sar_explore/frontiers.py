"""Frontier detection (dissertation 4.1.2, fig. 4.9; Yamauchi 1997).

A frontier cell is a known-free cell with at least one unknown 4-neighbour: the border between
explored and unexplored space. Frontier cells are grouped 8-connected; a group whose extent is
shorter than the robot can pass through is dropped ("small length frontier borders through
which a robot cannot pass are eliminated", 4.1.2).

Grids follow ``sar_common.grid``: int8 occupancy, -1 unknown, 0..100, indexed [row, col].
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sar_common.grid import trinary


class FrontierError(ValueError):
    """The grid or a parameter given to frontier detection is unusable."""


@dataclass(frozen=True)
class Frontier:
    """One 8-connected group of frontier cells.

    Attributes:
        label: group index (1..n) in the label image.
        rows, cols: int arrays of the member cells.
        centroid: (row, col) float mean of the member cells (cells).
        extent_m: diagonal of the group's bounding box, (m); the width test uses it.
    """

    label: int
    rows: np.ndarray
    cols: np.ndarray
    centroid: tuple[float, float]
    extent_m: float

    @property
    def size(self) -> int:
        """Number of member cells."""
        return int(self.rows.size)


def _check_grid(occ: np.ndarray) -> np.ndarray:
    occ = np.asarray(occ)
    if occ.ndim != 2:
        raise FrontierError(f"grid must be 2-D, got shape {occ.shape}")
    if not np.issubdtype(occ.dtype, np.integer):
        raise FrontierError(f"grid must hold integer occupancy values, got {occ.dtype}")
    return occ


def frontier_mask(occ: np.ndarray, free_below: int = 25, occupied_from: int = 65) -> np.ndarray:
    """Boolean mask of frontier cells: free cells with an unknown 4-neighbour.

    Cells between the free and occupied thresholds count as unknown (``sar_common.grid.trinary``).
    Cells outside the grid are not unknown: a map border is not a frontier (nothing is known
    to be there and the robot cannot map beyond its grid).

    Args:
        occ: int occupancy grid (-1, 0..100).
        free_below: occupancy below which a cell is free.
        occupied_from: occupancy from which a cell is occupied.
    """
    occ = _check_grid(occ)
    tri = trinary(occ, free_below, occupied_from)
    free = tri == 0
    unknown = (tri < 0).astype(np.uint8)
    # 4-neighbour dilation of the unknown mask: a free cell touching unknown on a side.
    cross = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    near_unknown = cv2.dilate(unknown, cross, borderType=cv2.BORDER_CONSTANT, borderValue=0)
    return free & near_unknown.astype(bool)


def group_frontiers(mask: np.ndarray, resolution: float, min_extent_m: float) -> list[Frontier]:
    """Group frontier cells 8-connected and drop groups shorter than `min_extent_m`.

    Args:
        mask: boolean frontier mask.
        resolution: cell size (m/cell), > 0.
        min_extent_m: smallest bounding-box diagonal (m) a group must span to be kept; use the
            robot's diameter (plus margin) so the robot fits through the opening.

    Returns:
        Kept groups, largest first (ties by label for determinism).
    """
    if not (np.isfinite(resolution) and resolution > 0):
        raise FrontierError(f"resolution must be finite and > 0, got {resolution}")
    if not (np.isfinite(min_extent_m) and min_extent_m >= 0):
        raise FrontierError(f"min_extent_m must be finite and >= 0, got {min_extent_m}")
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        return []
    n, labels, stats, centroids = cv2.connectedComponentsWithStats(
        mask.astype(np.uint8), connectivity=8)
    # Bounding-box diagonal in metres: a diagonal frontier of k cells spans ~k*sqrt(2) cells.
    extents = np.hypot(stats[:, cv2.CC_STAT_WIDTH], stats[:, cv2.CC_STAT_HEIGHT]) * resolution
    keep = [lab for lab in range(1, n) if extents[lab] >= min_extent_m]
    if not keep:
        return []
    # Frontier cells by label, each label's in raster order (sorting only the labelled
    # cells: the background is most of the grid).
    flat = labels.ravel()
    cells = np.flatnonzero(flat)
    by_label = np.argsort(flat[cells], kind="stable")
    order = cells[by_label]
    bounds = np.searchsorted(flat[order], np.arange(n + 1))
    width = labels.shape[1]
    groups = []
    for lab in keep:
        idx = order[bounds[lab]:bounds[lab + 1]]
        rows, cols = np.divmod(idx, width)
        # cv2 centroids are (x=col, y=row).
        groups.append(Frontier(int(lab), rows.astype(np.int64), cols.astype(np.int64),
                               (float(centroids[lab, 1]), float(centroids[lab, 0])),
                               float(extents[lab])))
    groups.sort(key=lambda g: (-g.size, g.label))
    return groups


def detect_frontiers(occ: np.ndarray, resolution: float, min_extent_m: float,
                     free_below: int = 25, occupied_from: int = 65) -> list[Frontier]:
    """Frontier groups of an occupancy grid, width-filtered (4.1.2). See `frontier_mask` and
    `group_frontiers` for the arguments."""
    return group_frontiers(frontier_mask(occ, free_below, occupied_from), resolution,
                           min_extent_m)


def frontier_cells(groups: list[Frontier]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Concatenate the member cells of `groups`: (rows, cols, group index into `groups`)."""
    if not groups:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty.copy(), empty.copy()
    rows = np.concatenate([g.rows for g in groups])
    cols = np.concatenate([g.cols for g in groups])
    gidx = np.concatenate([np.full(g.size, i, dtype=np.int64) for i, g in enumerate(groups)])
    return rows, cols, gidx
