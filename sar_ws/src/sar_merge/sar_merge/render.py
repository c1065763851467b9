"""Rendering an occupancy grid as images for keypoint extraction (dissertation 4.2.1, 4.2.2).

SIFT (4.2.1) works on a grey-level image; connected-component analysis (4.2.2) on a binary
one. How unknown cells are drawn matters for SIFT: drawn as their own grey level they create
edges along the explored/unexplored boundary, which differs between two robots' maps and
produces keypoints that match nothing. Drawn like free space, only obstacles carry texture.
Both choices are available (``unknown_as``) and compared by ``./sar bench merge``.

Images keep the grid convention (row 0 at the origin, row along +y, column along +x), so
pixel coordinates (u = column, v = row) form a right-handed frame with the grid frame's
orientation: a rotation in the image is the same rotation in the map frame.
"""

from __future__ import annotations

import cv2
import numpy as np

#: grey levels of the rendered image
FREE_LEVEL = 255
OCCUPIED_LEVEL = 0
UNKNOWN_GREY = 127
UNKNOWN_MODES = ("free", "grey")


def occupied_mask(occ: np.ndarray, occupied_threshold: int = 65) -> np.ndarray:
    """Binarisation for area keypoints (4.2.2, step 1): True where occupancy >= threshold.

    Args:
        occ: int8 occupancy grid (-1 unknown, 0..100).
        occupied_threshold: occupancy (percent) from which a cell counts as obstacle.
    """
    return np.asarray(occ) >= occupied_threshold


def free_mask(occ: np.ndarray, free_threshold: int = 25) -> np.ndarray:
    """True where the cell is known and occupancy < free_threshold (percent)."""
    occ = np.asarray(occ)
    return (occ >= 0) & (occ < free_threshold)


def render_intensity(occ: np.ndarray, unknown_as: str = "free", blur_sigma: float = 1.0,
                     occupied_threshold: int = 65, free_threshold: int = 25) -> np.ndarray:
    """Grid -> 8-bit grey image for SIFT.

    Occupied cells are black, free white, cells in between get a linear grey, unknown cells
    white (``unknown_as="free"``) or mid-grey 127 (``"grey"``). A small Gaussian blur (sigma in
    cells) turns one-cell-thick walls into blobs with stable difference-of-Gaussian extrema.

    Raises:
        ValueError: for an unknown ``unknown_as``.
    """
    if unknown_as not in UNKNOWN_MODES:
        raise ValueError(f"unknown_as must be one of {UNKNOWN_MODES}, got {unknown_as!r}")
    occ = np.asarray(occ)
    p = np.clip(occ.astype(np.float32), 0.0, 100.0) / 100.0
    img = (FREE_LEVEL * (1.0 - p)).astype(np.float32)
    img[occ >= occupied_threshold] = OCCUPIED_LEVEL
    img[(occ >= 0) & (occ < free_threshold)] = FREE_LEVEL
    img[occ < 0] = FREE_LEVEL if unknown_as == "free" else UNKNOWN_GREY
    if blur_sigma > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur_sigma)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def rescale_grid(occ: np.ndarray, factor: float) -> np.ndarray:
    """Resample a grid by ``factor`` (new cells per old cell), nearest cell centre.

    ``INTER_NEAREST_EXACT`` samples the source cell containing each new cell's centre, so the
    grid frame geometry (corner origin, (i + 0.5) * resolution centres) is preserved.
    """
    if factor == 1.0:
        return np.asarray(occ)
    h, w = occ.shape
    nh, nw = max(1, int(round(h * factor))), max(1, int(round(w * factor)))
    coded = (np.asarray(occ).astype(np.int16) + 1).astype(np.uint8)  # -1..100 -> 0..101
    out = cv2.resize(coded, (nw, nh), interpolation=cv2.INTER_NEAREST_EXACT)
    return (out.astype(np.int16) - 1).astype(np.int8)


BINARISATIONS = ("occupied", "filled")


def obstacle_mask(occ: np.ndarray, mode: str = "filled", occupied_threshold: int = 65,
                  free_threshold: int = 25) -> np.ndarray:
    """Binary obstacle image for connected-component keypoints (4.2.2).

    ``"occupied"`` is the dissertation's thresholding: occupancy >= threshold. ``"filled"``
    also counts the not-free cells an obstacle outline encloses: a robot sees only the
    surface of an obstacle, so its interior stays unknown; every connected region of not-free
    cells (occupied, unknown or uncertain) that is surrounded by free space, i.e. does not
    reach the grid border or the unexplored outside, becomes one solid blob whose area and
    moments no longer depend on which sides were scanned. Regions touching the border are
    the unexplored outside and are left out, except their occupied cells.

    Raises:
        ValueError: for an unknown mode.
    """
    if mode not in BINARISATIONS:
        raise ValueError(f"mode must be one of {BINARISATIONS}, got {mode!r}")
    occ = np.asarray(occ)
    occupied = occ >= occupied_threshold
    if mode == "occupied":
        return occupied
    not_free = ~free_mask(occ, free_threshold)
    n, labels = cv2.connectedComponents(not_free.astype(np.uint8), connectivity=4)
    border = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    outside = np.isin(labels, border[border > 0])
    return (not_free & ~outside) | occupied


def downsample_grid(occ: np.ndarray, factor: float, occupied_threshold: int = 65,
                    free_threshold: int = 25) -> np.ndarray:
    """Shrink a grid by ``factor`` < 1 without losing thin walls (coarse stage of merging).

    Each coarse cell covers 1/factor fine cells (area resampling): it is occupied (100) if any
    covered cell is occupied, else free (0) if free cells outnumber unknown ones, else unknown.
    Nearest-neighbour sampling would drop one-cell walls.
    """
    if factor >= 1.0:
        return np.asarray(occ)
    occ = np.asarray(occ)
    h, w = occ.shape
    size = (max(1, int(round(w * factor))), max(1, int(round(h * factor))))
    o = cv2.resize((occ >= occupied_threshold).astype(np.float32), size,
                   interpolation=cv2.INTER_AREA)
    f = cv2.resize(((occ >= 0) & (occ < free_threshold)).astype(np.float32), size,
                   interpolation=cv2.INTER_AREA)
    u = cv2.resize((occ < 0).astype(np.float32), size, interpolation=cv2.INTER_AREA)
    out = np.full(o.shape, -1, np.int8)
    out[f > u] = 0
    out[o > 1e-3] = 100
    return out
