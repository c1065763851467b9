"""Per-frontier percolation-cluster estimate (an option beyond the dissertation).

The percolator (eq. 4.12) looks back at the band already swept. This module looks ahead: for a
frontier cell, how likely is the unknown void beyond it part of a large connected free cluster?
Percolation theory (4.1.1) answers for a random site lattice with free density p: the chance
that a given site belongs to the infinite cluster, P_inf(p), is 0 below p_c and grows as
(p - p_c)^beta above it (eq. 4.2, beta = 5/36 in two dimensions). The free density of the
unknown side is estimated from the known cells in a square neighbourhood of the frontier cell
(the rubble around an opening is the best evidence of the rubble behind it), so

    P_cluster(m) = ((p_local(m) - p_c) / (1 - p_c))^beta   for p_local > p_c, else 0,

normalised so an obstacle-free neighbourhood gives 1. The explorer can multiply U_I by
(1 - w + w * P_cluster) to favour openings into open space; the weight w is a parameter and
the option is off by default until measured to help (see the package README's experiment).
"""

from __future__ import annotations

import cv2
import numpy as np

from sar_common.grid import trinary

BETA_2D = 5.0 / 36.0  # order-parameter exponent of 2-D percolation


def local_free_density(occ: np.ndarray, radius_cells: int, free_below: int = 25,
                       occupied_from: int = 65) -> np.ndarray:
    """Share of known cells that are free in the (2k+1)^2 square around each cell; NaN where
    no cell of the square is known."""
    tri = trinary(np.asarray(occ), free_below, occupied_from)
    side = 2 * int(radius_cells) + 1
    free = cv2.boxFilter((tri == 0).astype(np.float32), cv2.CV_32F, (side, side),
                         normalize=False, borderType=cv2.BORDER_CONSTANT)
    known = cv2.boxFilter((tri >= 0).astype(np.float32), cv2.CV_32F, (side, side),
                          normalize=False, borderType=cv2.BORDER_CONSTANT)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(known > 0, free / np.maximum(known, 1.0), np.nan)


def cluster_probability(p_local: np.ndarray, p_c: float, beta: float = BETA_2D) -> np.ndarray:
    """P_cluster from the local free density (module docstring); NaN density -> 0.5 (no
    evidence either way)."""
    p = np.asarray(p_local, dtype=float)
    x = np.clip((p - p_c) / (1.0 - p_c), 0.0, 1.0)
    out = np.power(x, beta)
    out[x <= 0] = 0.0
    return np.where(np.isnan(p), 0.5, out)


def cluster_weight_factor(p_cluster: np.ndarray, weight: float) -> np.ndarray:
    """Multiplier (1 - w + w * P_cluster) for U_I, w in [0, 1]."""
    if not 0.0 <= weight <= 1.0:
        raise ValueError(f"cluster weight must be in [0, 1], got {weight}")
    return 1.0 - weight + weight * np.asarray(p_cluster, dtype=float)
