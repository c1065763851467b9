"""The maps the explorer decides on: checking an incoming grid, and pasting the robot's own map
over the merged one (`overlay_maps`)."""

from __future__ import annotations

import numpy as np

from sar_common.grid import GridMeta
from sar_explore.explorer_config import ExplorerError


def check_grid(occ: np.ndarray, meta: GridMeta) -> np.ndarray:
    """`occ` as int8 occupancy; ExplorerError if it is not a non-empty 2-D integer grid with a
    positive resolution."""
    occ = np.asarray(occ)
    if occ.ndim != 2:
        raise ExplorerError(f"map must be 2-D, got shape {occ.shape}")
    if occ.size == 0:
        raise ExplorerError("map is empty (0 cells)")
    if not np.issubdtype(occ.dtype, np.integer):
        raise ExplorerError(f"map must hold integer occupancy, got {occ.dtype}")
    if not (np.isfinite(meta.resolution) and meta.resolution > 0):
        raise ExplorerError(f"map resolution must be > 0, got {meta.resolution}")
    return occ.astype(np.int8, copy=False)


def overlay_maps(base: np.ndarray, base_meta: GridMeta, top: np.ndarray, top_meta: GridMeta
                 ) -> np.ndarray | None:
    """Paste the known cells of `top` over `base` where the two grids share resolution and
    orientation and are offset by whole cells; None if they are not aligned that way.

    Used to decide on the merged map while keeping the robot's own, freshest view of its
    surroundings authoritative.
    """
    if (abs(base_meta.resolution - top_meta.resolution) > 1e-9 or
            abs(base_meta.origin_yaw) > 1e-9 or abs(top_meta.origin_yaw) > 1e-9):
        return None
    res = base_meta.resolution
    dc = (top_meta.origin_x - base_meta.origin_x) / res
    dr = (top_meta.origin_y - base_meta.origin_y) / res
    if abs(dc - round(dc)) > 1e-3 or abs(dr - round(dr)) > 1e-3:
        return None
    dr, dc = int(round(dr)), int(round(dc))
    out = base.copy()
    h, w = base.shape
    th, tw = top.shape
    r0, c0 = max(0, dr), max(0, dc)
    r1, c1 = min(h, dr + th), min(w, dc + tw)
    if r0 >= r1 or c0 >= c1:
        return out
    sub = top[r0 - dr:r1 - dr, c0 - dc:c1 - dc]
    known = sub >= 0
    out[r0:r1, c0:c1][known] = sub[known]
    return out
