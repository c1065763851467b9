"""Search coverage: where this robot's victim sensor has looked.

The laser maps out to its maximum range (6 m in sar_sim), the victim sensor only sees a
victim within its own, shorter range (3 m) and in line of sight. Frontiers of the occupancy
map alone are used up once the laser has seen a region, so a robot can "explore" a pocket
from afar and never come close enough to find the victim in it (measured: runs that ended
with 80-88 % of the free area mapped and the victim not yet seen). The explorer therefore
keeps, next to the map, the set of cells its victim sensor has covered -- the scan's
visibility polygon clipped to `search_range` at each pose -- and also aims at free cells of
its own map not yet covered. Planning still uses the occupancy map: mapped free space is free
to drive through.

Team mates' maps (the merged map) are taken as searched where the robot's own map does not
reach (unless `search_team_map`): each robot searches what its own laser has mapped, so the
union is searched without every robot going over the others' ground.

Candidates are the laser frontiers and the edges of the covered area; a free cell not yet
covered adds `search_weight` bits to U_I (an unknown cell adds 1 bit), so laser frontiers come
first and a pocket the victim sensor missed is looked into when the robot is near it.

Measured (`./sar bench explore-slam --same-world`, 25 m, density 0.3, SLAM, seeds 0-9,
`sar_explore/results/session3_*.json`): one robot 9/10 either way, mean path 87.4 m with
search_range 3 m and search_weight 0.3 against 107.2 m with plain occupancy frontiers; three
robots lost their 530 m tail (seed 7: the victim sat in a pocket all three had mapped from
afar). Treating uncovered cells as fully unknown (weight 1, goals only on the covered edge)
was worse than plain frontiers: 118.4 m for one robot.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from sar_common.grid import GridMeta
from sar_common.validation import CleanScan


class SearchCoverageError(ValueError):
    """Bad search range or input to the search-coverage layer."""


class SearchCoverage:
    """Covered cells on a growing grid in the robot's map frame.

    The grid is anchored at the first map's origin and resolution; maps whose origin is a
    whole number of cells away (every SLAM map and merged map of this robot's frame) read it
    through `mask_for`.
    """

    def __init__(self, search_range: float) -> None:
        if not (math.isfinite(search_range) and search_range > 0):
            raise SearchCoverageError(f"search_range must be > 0, got {search_range}")
        self.search_range = float(search_range)
        self._res: float | None = None
        self._ox = self._oy = 0.0
        self._covered = np.zeros((0, 0), dtype=bool)
        self._r0 = self._c0 = 0  # anchor-grid index of self._covered[0, 0]

    @property
    def covered_cells(self) -> int:
        return int(self._covered.sum())

    def _anchor(self, meta: GridMeta) -> None:
        if self._res is None:
            self._res, self._ox, self._oy = float(meta.resolution), meta.origin_x, \
                meta.origin_y

    def _offset(self, meta: GridMeta) -> tuple[int, int] | None:
        """Anchor-grid index of `meta`'s cell (0, 0), or None if the grids do not share
        cells (other resolution, rotated origin, fractional offset)."""
        if self._res is None or abs(meta.resolution - self._res) > 1e-9 or \
                abs(meta.origin_yaw) > 1e-9:
            return None
        dc = (meta.origin_x - self._ox) / self._res
        dr = (meta.origin_y - self._oy) / self._res
        if abs(dc - round(dc)) > 1e-3 or abs(dr - round(dr)) > 1e-3:
            return None
        return int(round(dr)), int(round(dc))

    def _grow(self, r_lo: int, c_lo: int, r_hi: int, c_hi: int) -> None:
        """Make the covered grid span anchor rows [r_lo, r_hi) and columns [c_lo, c_hi)."""
        h, w = self._covered.shape
        if h and self._r0 <= r_lo and self._c0 <= c_lo and r_hi <= self._r0 + h and \
                c_hi <= self._c0 + w:
            return
        if h:
            r_lo, c_lo = min(r_lo, self._r0), min(c_lo, self._c0)
            r_hi, c_hi = max(r_hi, self._r0 + h), max(c_hi, self._c0 + w)
        # Grow in 2 m steps so a moving robot does not copy the grid at every view.
        pad = int(round(2.0 / self._res))
        r_lo, c_lo, r_hi, c_hi = r_lo - pad, c_lo - pad, r_hi + pad, c_hi + pad
        out = np.zeros((r_hi - r_lo, c_hi - c_lo), dtype=bool)
        if h:
            out[self._r0 - r_lo:self._r0 - r_lo + h, self._c0 - c_lo:self._c0 - c_lo + w] = \
                self._covered
        self._covered, self._r0, self._c0 = out, r_lo, c_lo

    def add_view(self, pose: np.ndarray, scan: CleanScan, meta: GridMeta) -> None:
        """Mark what the victim sensor sees from `pose` (x, y, theta in the map frame of
        `meta`): the scan's beams clipped to the search range (beams without a return reach
        the full range, invalid beams are left out), as one polygon."""
        x, y, th = (float(v) for v in np.asarray(pose, dtype=float).reshape(3))
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(th)):
            raise SearchCoverageError("pose is not finite")
        self._anchor(meta)
        if self._offset(meta) is None:
            return
        rng = np.where(scan.max_range, self.search_range,
                       np.minimum(np.nan_to_num(scan.ranges, nan=0.0), self.search_range))
        use = scan.valid | scan.max_range
        if not use.any():
            return
        ang = scan.angles[use].astype(float) + th
        px = x + rng[use] * np.cos(ang)
        py = y + rng[use] * np.sin(ang)
        span = float(np.ptp(scan.angles[use])) if use.sum() > 1 else 0.0
        if span < 2 * math.pi - 0.2:  # not all round: the polygon closes at the sensor
            px, py = np.append(px, x), np.append(py, y)
        self._fill(px, py)

    def add_visible(self, xy: tuple[float, float], occ: np.ndarray, meta: GridMeta,
                    free_below: int) -> None:
        """Mark what a victim sensor at `xy` (a team mate's announced position, in the map
        frame of `meta`) would see on the map `occ`: the free cells within the search range in
        line of sight (`visible_polygon`). Nothing when `meta`'s grid does not share cells
        with the coverage grid or `xy` is not on a free cell of `occ`."""
        self._anchor(meta)
        if self._offset(meta) is None:
            return
        poly = visible_polygon(occ, meta, xy, self.search_range, free_below)
        if poly is not None:
            self._fill(poly[:, 0], poly[:, 1])

    def _fill(self, px: np.ndarray, py: np.ndarray) -> None:
        """Mark the polygon with vertices (px, py) (m, anchor frame) as covered."""
        res = self._res
        cols = np.floor((px - self._ox) / res).astype(np.int64)
        rows = np.floor((py - self._oy) / res).astype(np.int64)
        r_lo, r_hi = int(rows.min()) - 1, int(rows.max()) + 2
        c_lo, c_hi = int(cols.min()) - 1, int(cols.max()) + 2
        self._grow(r_lo, c_lo, r_hi, c_hi)
        patch = np.zeros((r_hi - r_lo, c_hi - c_lo), dtype=np.uint8)
        poly = np.stack([cols - c_lo, rows - r_lo], axis=1).astype(np.int32)
        cv2.fillPoly(patch, [poly.reshape(-1, 1, 2)], 1)
        r0, c0 = r_lo - self._r0, c_lo - self._c0
        self._covered[r0:r0 + patch.shape[0], c0:c0 + patch.shape[1]] |= patch.astype(bool)

    def mask_for(self, meta: GridMeta, shape: tuple[int, int]) -> np.ndarray | None:
        """Covered cells on the grid described by `meta` and `shape`; None if that grid does
        not share cells with the coverage grid."""
        off = self._offset(meta)
        if off is None:
            return None
        h, w = int(shape[0]), int(shape[1])
        out = np.zeros((h, w), dtype=bool)
        ch, cw = self._covered.shape
        # target cell (r, c) is anchor cell (r + dr, c + dc), covered index minus (r0, c0)
        r_a, c_a = off[0] - self._r0, off[1] - self._c0
        r0, c0 = max(0, -r_a), max(0, -c_a)
        r1, c1 = min(h, ch - r_a), min(w, cw - c_a)
        if r0 < r1 and c0 < c1:
            out[r0:r1, c0:c1] = self._covered[r0 + r_a:r1 + r_a, c0 + c_a:c1 + c_a]
        return out


def visible_polygon(occ: np.ndarray, meta: GridMeta, xy: tuple[float, float], radius: float,
                    free_below: int) -> np.ndarray | None:
    """The part of the disc of `radius` around `xy` a sensor there sees on the map `occ`, as
    a polygon (K, 2) of ray ends (m, `meta`'s frame): one ray per cell of arc at the rim,
    each marched in half-cell steps until the first cell that is not free (occupied or
    unknown: what this map cannot show free is not claimed seen) or leaves the grid. None
    when `xy` is off the grid or not on a free cell."""
    occ = np.asarray(occ)
    x, y = float(xy[0]), float(xy[1])
    if not (math.isfinite(x) and math.isfinite(y) and radius > 0):
        return None
    res = float(meta.resolution)
    r0, c0 = meta.world_to_cell(x, y)
    h, w = occ.shape
    if not (0 <= int(r0) < h and 0 <= int(c0) < w) or \
            not 0 <= int(occ[int(r0), int(c0)]) < free_below:
        return None
    n_rays = max(8, int(math.ceil(2 * math.pi * radius / res)))
    ang = np.linspace(0.0, 2 * math.pi, n_rays, endpoint=False)
    steps = np.arange(1, int(math.ceil(radius / (0.5 * res))) + 1) * 0.5 * res
    steps = np.minimum(steps, radius)
    sx = x + steps[None, :] * np.cos(ang)[:, None]
    sy = y + steps[None, :] * np.sin(ang)[:, None]
    rr, cc = meta.world_to_cell(sx, sy)
    rr, cc = np.asarray(rr, dtype=np.int64), np.asarray(cc, dtype=np.int64)
    inside = (rr >= 0) & (rr < h) & (cc >= 0) & (cc < w)
    val = np.full(rr.shape, -1, dtype=np.int64)
    val[inside] = occ[rr[inside], cc[inside]]
    free = (val >= 0) & (val < free_below)
    # index of the first blocked sample per ray; the ray reaches the sample before it
    blocked = ~free
    first = np.where(blocked.any(axis=1), blocked.argmax(axis=1), len(steps))
    reach = np.where(first > 0, steps[np.maximum(first - 1, 0)], 0.0)
    return np.stack([x + reach * np.cos(ang), y + reach * np.sin(ang)], axis=1)


def search_view(occ: np.ndarray, covered: np.ndarray, own_known: np.ndarray,
                free_below: int) -> np.ndarray:
    """The grid goals are chosen on: free cells of the robot's own map that its victim
    sensor has not covered become unknown (-1); everything else is `occ` unchanged."""
    occ = np.asarray(occ)
    if occ.shape != covered.shape or occ.shape != own_known.shape:
        raise SearchCoverageError(f"grid {occ.shape}, covered {covered.shape} and own-known "
                                  f"{own_known.shape} masks differ in shape")
    unsearched = own_known & (occ >= 0) & (occ < free_below) & ~covered
    if not unsearched.any():
        return occ
    out = occ.copy()
    out[unsearched] = -1
    return out
