"""Vectorised exact ray casting on an occupancy grid (all beams of all robots in one call).

Method: the grid-traversal of Amanatides & Woo (1987, "A fast voxel traversal algorithm"),
unrolled so that no per-ray loop remains. A ray from p in direction (c, s) enters a new
column at each vertical cell boundary it crosses, at t_i = t_0 + i / |c| (i = 0, 1, ...), and
a new row at each horizontal boundary, at t_j = t_0' + j / |s|. The cells entered at those
crossings are exactly the cells the ray traverses, so evaluating all of them at once (two
(rays x crossings) gathers) and taking the first occupied one gives the exact distance to the
rasterised obstacle boundary. The grid is padded with occupied cells as wide as the maximum
range, so the area outside the map behaves as a wall and no index needs clipping.

Other robots can be added as discs (exact ray-circle intersection); a ray ignores the disc
of its own robot.
"""

from __future__ import annotations

import math

import numpy as np

from sar_common.distance import euclidean_distance
from sar_common.grid import GridMeta


class GridRaycaster:
    """Precomputed padded grid for repeated ray casting.

    Rays advance in two alternating moves, both exact:
    1. a free-space skip by the Euclidean distance transform (EDT) at the current point: no
       occupied cell square lies within D - sqrt(2) cells of a point whose cell centre is D
       cells from the nearest occupied cell centre, so the ray jumps by D - 1.5 cells;
    2. a traversal window: every boundary crossing in it is evaluated at once (one gather),
       rays that hit something stop, the rest skip again.
    Windows follow `windows` (cells; 0 = the rest of the range): a short first window settles
    most rays of a cluttered world cheaply, then the few left go to the end in one pass, so a
    cast costs a handful of numpy passes whatever the geometry.

    Args:
        occupied: (H, W) bool obstacles (grid convention, row along +y).
        meta: resolution (m/cell) and origin (m); origin_yaw must be 0.
        max_range: the longest ray that will be cast (m).
        windows: travel per window (cells), the last one repeating; 0 = to the range end.
    """

    def __init__(self, occupied: np.ndarray, meta: GridMeta, max_range: float,
                 windows: tuple[int, ...] = (12,)) -> None:
        if meta.origin_yaw != 0.0:
            raise ValueError("ray casting needs an axis-aligned grid (origin_yaw 0)")
        if not (math.isfinite(max_range) and max_range > 0):
            raise ValueError(f"max_range must be finite and > 0, got {max_range}")
        occupied = np.asarray(occupied, dtype=bool)
        if occupied.ndim != 2:
            raise ValueError(f"occupied must be 2-D, got shape {occupied.shape}")
        self.meta = meta
        self.res = float(meta.resolution)
        self.max_range = float(max_range)
        range_cells = int(math.ceil(self.max_range / self.res)) + 1
        if not windows or any(int(w) < 0 for w in windows):
            raise ValueError(f"windows must be cell counts >= 0, got {windows}")
        self.windows = tuple(int(w) if int(w) > 0 else range_cells for w in windows)
        # Crossing indices run up to one window past the ray's range: pad for both.
        self.pad = range_cells + max(self.windows) + 3
        h, w = occupied.shape
        padded = np.ones((h + 2 * self.pad, w + 2 * self.pad), dtype=bool)
        padded[self.pad:self.pad + h, self.pad:self.pad + w] = occupied
        self.width = padded.shape[1]
        self.flat = padded.ravel()
        self.height = padded.shape[0]
        edt = euclidean_distance(~padded)
        # Safe skip (cells) from any point of a cell: D - 1.5 (see the class docstring).
        self.skip = np.maximum(edt - 1.5, 0.0).astype(np.float64).ravel()
        # Crossings of one axis inside a window of w cells: at most w + 1.
        self._steps = np.arange(max(self.windows) + 1, dtype=np.float64)[:, None]

    def _window_hits(self, n_steps: int, t_start: np.ndarray, t_end: np.ndarray,
                     t0: np.ndarray, dt: np.ndarray, f: np.ndarray, st: np.ndarray,
                     g_across: np.ndarray, d_across: np.ndarray,
                     w_across: np.ndarray) -> np.ndarray:
        """First hit (cells of travel) among one axis' boundary crossings with
        t_start <= t < t_end, inf if none. One column per (ray, axis): crossing i happens at
        t0 + i * dt and enters the cell with flat index f + i * st + floor(g_across + t *
        d_across) * w_across (so rays crossing x boundaries step columns, the others rows).
        Arrays are laid out (crossing, ray) so numpy's inner loops run over the many rays."""
        i0 = np.maximum(np.ceil((t_start - t0) / dt), 0.0)             # (R,)
        i = self._steps[:n_steps] + i0                                   # (M, R)
        t = i * dt + t0
        valid = t < t_end
        np.minimum(t, t_end, out=t)                                      # keep indices in pad
        flat = np.floor(t * d_across + g_across)
        flat *= w_across
        flat += f
        flat += i * st
        hit = self.flat[flat.astype(np.intp)]
        hit &= valid
        return np.where(hit, t, np.inf).min(axis=0)

    def cast(self, origins: np.ndarray, angles: np.ndarray,
             max_range: np.ndarray | float | None = None) -> np.ndarray:
        """Exact distances from `origins` along `angles` to the first obstacle cell.

        Args:
            origins: (R, 2) ray origins in the grid's frame (m).
            angles: (R,) ray directions in that frame (rad).
            max_range: per-ray or common limit (m), at most the caster's max_range.

        Returns:
            (R,) float64 distances (m); +inf where nothing is hit within range; 0 when the
            origin lies in an occupied cell.
        """
        origins = np.asarray(origins, dtype=np.float64).reshape(-1, 2)
        angles = np.asarray(angles, dtype=np.float64).ravel()
        if origins.shape[0] != angles.shape[0]:
            raise ValueError(f"{origins.shape[0]} origins for {angles.shape[0]} angles")
        n = angles.shape[0]
        if max_range is None:
            max_range = self.max_range
        r_all = np.broadcast_to(np.asarray(max_range, dtype=np.float64), (n,)) / self.res
        if np.any(r_all > self.max_range / self.res + 1e-9):
            raise ValueError(f"max_range above the caster's limit {self.max_range}")
        gx = (origins[:, 0] - self.meta.origin_x) / self.res + self.pad
        gy = (origins[:, 1] - self.meta.origin_y) / self.res + self.pad
        if not (np.all(np.isfinite(gx)) and np.all(np.isfinite(gy))
                and np.all(np.isfinite(angles))):
            raise ValueError("ray origins and angles must be finite")
        c, s = np.cos(angles), np.sin(angles)
        out = np.full(n, np.inf)
        inside = (gx >= 0) & (gx < self.width) & (gy >= 0) & (gy < self.height)
        start_occ = np.ones(n, dtype=bool)
        start_occ[inside] = self.flat[np.floor(gy[inside]).astype(np.intp) * self.width
                                      + np.floor(gx[inside]).astype(np.intp)]
        out[start_occ] = 0.0
        # Rows 0..n-1: crossings of x boundaries (new columns); rows n..2n-1: y boundaries.
        g_along = np.concatenate([gx, gy])
        d_along = np.concatenate([c, s])
        pos = d_along > 0
        safe = np.where(np.abs(d_along) < 1e-12, np.where(pos, 1e-12, -1e-12), d_along)
        cell0 = np.floor(g_along)
        b0 = np.where(pos, cell0 + 1.0, cell0)           # first boundary ahead
        sign = np.where(pos, 1.0, -1.0)
        w_along = np.concatenate([np.ones(n), np.full(n, float(self.width))])
        w_across = np.concatenate([np.full(n, float(self.width)), np.ones(n)])
        fam = [((b0 - g_along) / safe).astype(np.float64),
               (1.0 / np.abs(safe)).astype(np.float64),
               ((cell0 + sign) * w_along).astype(np.float64),
               (sign * w_along).astype(np.float64),
               np.concatenate([gy, gx]).astype(np.float64),
               np.concatenate([s, c]).astype(np.float64),
               w_across.astype(np.float64)]
        active = np.nonzero(~start_occ)[0]
        t_lo = np.zeros(n)
        it = 0
        while active.size:
            window = self.windows[min(it, len(self.windows) - 1)]
            it += 1
            r = r_all[active]
            tl = t_lo[active]
            # 1. skip free space by the distance transform at the current point.
            px = gx[active] + tl * c[active]
            py = gy[active] + tl * s[active]
            tl = tl + self.skip[np.floor(py).astype(np.intp) * self.width
                                + np.floor(px).astype(np.intp)]
            keep = tl < r
            active, tl, r = active[keep], tl[keep], r[keep]
            if not active.size:
                break
            # 2. exact traversal of the next window, both axes' crossings in one batch.
            t_hi = np.minimum(tl + window, r)
            m = active.size
            rows = np.concatenate([active, active + n])
            h2 = self._window_hits(window + 1, np.concatenate([tl, tl]),
                                   np.concatenate([t_hi, t_hi]), *(a[rows] for a in fam))
            h = np.minimum(h2[:m], h2[m:])
            done = np.isfinite(h)
            out[active[done]] = h[done] * self.res
            t_lo[active] = t_hi
            active = active[~done & (t_hi < r)]
        return out


def cast_discs(origins: np.ndarray, angles: np.ndarray, centres: np.ndarray,
               radii: np.ndarray, ray_owner: np.ndarray | None = None) -> np.ndarray:
    """Distance along each ray to the nearest disc it enters (exact ray-circle intersection).

    Args:
        origins: (R, 2) ray origins (m).
        angles: (R,) directions (rad).
        centres: (M, 2) disc centres (m).
        radii: (M,) disc radii (m).
        ray_owner: (R,) index of the disc each ray belongs to (ignored), or -1 / None.

    Returns:
        (R,) distances (m), +inf when no disc is hit ahead of the origin.
    """
    origins = np.asarray(origins, dtype=float).reshape(-1, 2)
    centres = np.asarray(centres, dtype=float).reshape(-1, 2)
    if centres.shape[0] == 0:
        return np.full(origins.shape[0], np.inf)
    c = np.cos(angles)[:, None]
    s = np.sin(angles)[:, None]
    ocx = centres[None, :, 0] - origins[:, 0:1]                     # (R, M)
    ocy = centres[None, :, 1] - origins[:, 1:2]
    b = ocx * c + ocy * s
    cc = ocx * ocx + ocy * ocy - np.asarray(radii, float)[None, :] ** 2
    disc = b * b - cc
    with np.errstate(invalid="ignore"):
        t = b - np.sqrt(disc)
    ok = (disc >= 0) & (cc > 0) & (t >= 0)
    if ray_owner is not None:
        ok &= np.arange(centres.shape[0])[None, :] != np.asarray(ray_owner)[:, None]
    return np.where(ok, t, np.inf).min(axis=1)
