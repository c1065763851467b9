"""Map fusion (dissertation 4.2.4): warp each map into a common frame and combine.

Each map is moved into the target frame with its rigid transform (eq. 4.47) and resampled
with nearest neighbour (eq. 4.48; occupancy values are never interpolated). The target grid is
axis-aligned with the first (reference) map and snapped to its cell lattice, so the reference's
cells are copied exactly, and it bounds every map. Cells are combined by eq. 4.49: a cell known
in only one map keeps that value; a cell known in several gets the weighted mean of their
probabilities with weights alpha, beta, ... (normalised over the maps that know the cell), set
from each robot's reliability (inverse variance of its range noise, :func:`reliability_weights`).
``mode="logodds"`` instead sums the maps' log-odds (independent evidence, eq. 3.5 style).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sar_common.grid import (
    GridMeta,
    logodds_to_probability,
    occupancy_to_probability,
    probability_to_logodds,
    probability_to_occupancy,
)
from sar_merge.geometry import pixel_to_frame, rigid_matrix
from sar_merge.verification import decode, encode

FUSION_MODES = ("weighted", "logodds")


class FusionError(ValueError):
    """The maps cannot be fused (bad weights, or the fused grid would be too large)."""


@dataclass(frozen=True)
class PlacedGrid:
    """A grid and where it goes.

    Attributes:
        occ: int8 occupancy grid.
        meta: its GridMeta (resolution, origin in its own frame).
        T: 3 x 3 rigid transform from the grid's frame into the target frame.
        weight: reliability weight (> 0), eq. 4.49's alpha / beta.
    """

    occ: np.ndarray
    meta: GridMeta
    T: np.ndarray
    weight: float = 1.0


def reliability_weights(noise_sigmas: list[float] | np.ndarray) -> np.ndarray:
    """Eq. 4.49's alpha, beta, ... from each robot's range-noise level (any common unit):
    inverse-variance weights, normalised to sum to 1 (alpha + beta = 1 for two robots).

    Raises:
        FusionError: for a negative or non-finite noise level.
    """
    s = np.asarray(noise_sigmas, dtype=float)
    if s.size == 0 or not np.all(np.isfinite(s)) or np.any(s < 0):
        raise FusionError(f"noise levels must be finite and >= 0, got {s.tolist()}")
    inv = 1.0 / np.maximum(s, 1e-6) ** 2
    return inv / inv.sum()


def _corners(occ: np.ndarray, meta: GridMeta, T: np.ndarray) -> np.ndarray:
    h, w = occ.shape
    P = T @ pixel_to_frame(meta)
    c = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [-0.5, h - 0.5], [w - 0.5, h - 0.5]])
    return c @ P[:2, :2].T + P[:2, 2]


def fuse(grids: list[PlacedGrid], resolution: float | None = None, frame_id: str = "",
         mode: str = "weighted", max_cells: int = 40_000_000, crop: bool = True
         ) -> tuple[np.ndarray, GridMeta]:
    """Fuse grids into one target-frame grid (eqs. 4.47-4.49).

    Args:
        grids: maps with their transforms; the first is the reference whose lattice and
            orientation the output uses.
        resolution: output resolution (m/cell); default the reference's.
        frame_id: the output's frame (default the reference's frame_id).
        mode: "weighted" (eq. 4.49) or "logodds".
        max_cells: refuse to build a larger output grid.
        crop: shrink the output to the bounding box of the known cells.

    Returns:
        (int8 occupancy, GridMeta) bounding all grids (their known cells if ``crop``).

    Raises:
        FusionError: no grids, bad mode or weights, or an oversized output.
    """
    if not grids:
        raise FusionError("nothing to fuse")
    if mode not in FUSION_MODES:
        raise FusionError(f"mode must be one of {FUSION_MODES}, got {mode!r}")
    for g in grids:
        if not (np.isfinite(g.weight) and g.weight > 0):
            raise FusionError(f"weights must be finite and > 0, got {g.weight}")
    ref = grids[0]
    res = float(resolution or ref.meta.resolution)
    # Output lattice: the reference grid's axes, reference origin shifted by whole cells.
    ref_frame = ref.T @ rigid_matrix(ref.meta.origin_x, ref.meta.origin_y, ref.meta.origin_yaw)
    to_lattice = np.linalg.inv(ref_frame)
    pts = np.vstack([_corners(g.occ, g.meta, g.T) for g in grids])
    loc = pts @ to_lattice[:2, :2].T + to_lattice[:2, 2]
    lo = np.floor(loc.min(axis=0) / res + 1e-6)
    hi = np.ceil(loc.max(axis=0) / res - 1e-6)
    w, h = int(hi[0] - lo[0]), int(hi[1] - lo[1])
    if w <= 0 or h <= 0:
        raise FusionError("fused grid would be empty")
    if w * h > max_cells:
        raise FusionError(f"fused grid {w} x {h} exceeds the limit of {max_cells} cells")
    ox, oy = ref_frame[:2, :2] @ (lo * res) + ref_frame[:2, 2]
    out_meta = GridMeta(res, float(ox), float(oy), float(np.arctan2(ref_frame[1, 0],
                                                                    ref_frame[0, 0])),
                        frame_id or ref.meta.frame_id)
    P_out_inv = np.linalg.inv(pixel_to_frame(out_meta))
    acc = np.zeros((h, w), np.float32)
    wsum = np.zeros((h, w), np.float32)
    for g in grids:
        H = P_out_inv @ g.T @ pixel_to_frame(g.meta)
        code = cv2.warpAffine(encode(g.occ), H[:2], (w, h), flags=cv2.INTER_NEAREST,
                              borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        occ = decode(code)
        known = occ >= 0
        p = occupancy_to_probability(occ, unknown=0.5)
        if mode == "weighted":
            acc[known] += g.weight * p[known]
            wsum[known] += g.weight
        else:
            acc[known] += probability_to_logodds(p[known])
            wsum[known] += 1.0
    known = wsum > 0
    if crop and known.any():
        # shrink to the known cells' bounding box (grids carry unknown margins)
        rows, cols = np.nonzero(known.any(axis=1))[0], np.nonzero(known.any(axis=0))[0]
        r0, r1, c0, c1 = rows[0], rows[-1] + 1, cols[0], cols[-1] + 1
        acc, wsum, known = acc[r0:r1, c0:c1], wsum[r0:r1, c0:c1], known[r0:r1, c0:c1]
        h, w = known.shape
        ox, oy = out_meta.cell_to_world(r0, c0)
        shift = np.array([ox, oy]) - ref_frame[:2, :2] @ np.array([0.5 * res, 0.5 * res])
        out_meta = GridMeta(res, float(shift[0]), float(shift[1]), out_meta.origin_yaw,
                            out_meta.frame_id)
    prob = np.full((h, w), np.nan, np.float32)
    if mode == "weighted":
        prob[known] = acc[known] / wsum[known]
    else:
        prob[known] = logodds_to_probability(np.clip(acc[known], -20.0, 20.0))
    return probability_to_occupancy(prob), out_meta


def fuse_pair(occ_a: np.ndarray, meta_a: GridMeta, occ_b: np.ndarray, meta_b: GridMeta,
              x: float, y: float, theta: float, alpha: float = 0.5, mode: str = "weighted",
              max_cells: int = 40_000_000) -> tuple[np.ndarray, GridMeta]:
    """Eq. 4.49 for two maps: B enters A's frame by p_A = R(theta) p_B + (x, y); overlapping
    cells get alpha * M1 + (1 - alpha) * M2'.

    Raises:
        FusionError: alpha outside (0, 1) or an oversized output.
    """
    if not 0.0 < alpha < 1.0:
        raise FusionError(f"alpha must be in (0, 1), got {alpha}")
    return fuse([PlacedGrid(occ_a, meta_a, np.eye(3), alpha),
                 PlacedGrid(occ_b, meta_b, rigid_matrix(x, y, theta), 1.0 - alpha)],
                mode=mode, max_cells=max_cells)
