"""Expected information gain of a candidate cell (dissertation eqs. 4.9-4.10).

Each cell's occupancy probability p gives its binary entropy H(p) in bits (eq. 4.10): 0 for a
cell known to be free (p = 0) or occupied (p = 1), 1 bit for an unknown cell (p = 0.5). The
expected information gain of a candidate m is the entropy summed over a square region R around
it (eq. 4.9, the squares of fig. 4.10). The sum is taken for every cell at once with an
unnormalised box filter (an integral image), so scoring thousands of frontier cells is one
vectorised pass.
"""

from __future__ import annotations

import cv2
import numpy as np

from sar_common.grid import occupancy_to_probability


class InformationGainError(ValueError):
    """Bad grid or region size for the information-gain computation."""


def cell_entropy(p: np.ndarray | float) -> np.ndarray:
    """Binary entropy H(p) = -p log2 p - (1 - p) log2 (1 - p), eq. 4.10, in bits.

    Uses the limit 0 log 0 = 0, so H(0) = H(1) = 0; p is clipped to [0, 1]; NaN -> 1 bit (an
    unknown cell has p = 0.5).
    """
    p = np.asarray(p, dtype=np.float64)
    p = np.where(np.isnan(p), 0.5, np.clip(p, 0.0, 1.0))
    q = 1.0 - p
    with np.errstate(divide="ignore", invalid="ignore"):
        h = -np.where(p > 0, p * np.log2(p), 0.0) - np.where(q > 0, q * np.log2(q), 0.0)
    return h


def _entropy_of(occ: np.ndarray) -> np.ndarray:
    return cell_entropy(occupancy_to_probability(occ, unknown=0.5)).astype(np.float32)


# Every int8 value's entropy, indexed by its uint8 bit pattern: an int8 grid has at most 256
# values, so a lookup gives the same floats as computing each cell (and costs a gather).
_INT8_ENTROPY = _entropy_of(np.arange(256, dtype=np.uint8).view(np.int8))


def entropy_map(occ: np.ndarray) -> np.ndarray:
    """Per-cell entropy (bits, float32) of an int8 occupancy grid; unknown (-1) -> p = 0.5."""
    occ = np.asarray(occ)
    if occ.ndim != 2:
        raise InformationGainError(f"grid must be 2-D, got shape {occ.shape}")
    if occ.dtype == np.int8:
        return _INT8_ENTROPY[occ.view(np.uint8)]
    return _entropy_of(occ)


def observable_unknown(occ: np.ndarray, reach_cells: int, free_below: int) -> np.ndarray:
    """Unknown cells within `reach_cells` 8-connected steps, through unknown cells, of a
    known-free cell: what a sensor on the free side could still observe. Unknown cells walled
    off by mapped obstacles -- the inside of a block, the far side of the field's outer wall
    -- are not, and stay unknown however the robot searches.

    Returns:
        bool mask of `occ`'s shape.
    """
    occ = np.asarray(occ)
    unknown = occ < 0
    reached = ((occ >= 0) & (occ < free_below)).astype(np.uint8)
    passable = (unknown | (reached > 0)).astype(np.uint8)   # occupied cells block
    kernel = np.ones((3, 3), dtype=np.uint8)
    for _ in range(max(0, int(reach_cells))):
        grown = cv2.dilate(reached, kernel) & passable
        if np.array_equal(grown, reached):
            break
        reached = grown
    return unknown & (reached > 0)


def opening_area(occ: np.ndarray, observable: np.ndarray | None = None) -> np.ndarray:
    """Per cell, the size (cells) of the largest unknown region among its 8 neighbours: what a
    frontier there opens onto. An unknown region is an 8-connected set of unknown cells (of
    those in `observable`, if given); one that touches the grid's edge may go on beyond it and
    counts as unbounded (+inf), as does a cell with no unknown neighbour.

    A pocket that mapped obstacles and free cells enclose -- the shadow behind a rubble block
    -- cannot give more bits than it has cells, whatever else lies in the square R of eq. 4.9
    (`pocket_gain` caps U_I by it; issue 17: pocket frontiers along a team mate's path drew
    robots after it).

    Returns:
        float32 array of the grid's shape.
    """
    occ = np.asarray(occ)
    if occ.ndim != 2:
        raise InformationGainError(f"grid must be 2-D, got shape {occ.shape}")
    unknown = occ < 0
    if observable is not None:
        if observable.shape != occ.shape:
            raise InformationGainError(f"observable mask {observable.shape} differs from the "
                                       f"grid {occ.shape}")
        unknown &= observable
    if not unknown.any():
        return np.full(occ.shape, np.inf, dtype=np.float32)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(unknown.astype(np.uint8),
                                                           connectivity=8)
    area = stats[:, cv2.CC_STAT_AREA].astype(np.float32)
    area[0] = 0.0                       # label 0: the known cells
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    area[edge[edge > 0]] = np.inf
    around = cv2.dilate(area[labels], np.ones((3, 3), np.uint8))
    around[around == 0] = np.inf
    return around


def information_gain_map(occ: np.ndarray, region_radius_cells: int,
                         observable: np.ndarray | None = None) -> np.ndarray:
    """U_I for every cell (eq. 4.9): entropy summed over the (2k+1) x (2k+1) square R around it.

    Cells of R outside the grid contribute 0 bits: the robot's grid is all it can map into.

    Args:
        occ: int8 occupancy grid.
        region_radius_cells: k, half the side of R in cells (>= 0).
        observable: optional bool mask; unknown cells outside it count 0 bits (eq. 4.9 sums
            every cell of R; `observable_unknown` leaves out what cannot be observed).

    Returns:
        float32 array of the grid's shape, bits.
    """
    k = int(region_radius_cells)
    if k < 0 or k != region_radius_cells:
        raise InformationGainError(f"region radius must be a whole number >= 0, got "
                                   f"{region_radius_cells}")
    h = entropy_map(occ)
    if h.size == 0:
        return h
    if observable is not None:
        if observable.shape != h.shape:
            raise InformationGainError(f"observable mask {observable.shape} differs from the "
                                       f"grid {h.shape}")
        h = np.where((np.asarray(occ) < 0) & ~observable, np.float32(0.0), h)
    side = 2 * k + 1
    return cv2.boxFilter(h, cv2.CV_32F, (side, side), normalize=False,
                         borderType=cv2.BORDER_CONSTANT)


def information_gain_at(occ: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                        region_radius_cells: int) -> np.ndarray:
    """U_I (bits) at the given cells; see `information_gain_map`."""
    gain = information_gain_map(occ, region_radius_cells)
    return gain[np.asarray(rows, dtype=np.int64), np.asarray(cols, dtype=np.int64)]
