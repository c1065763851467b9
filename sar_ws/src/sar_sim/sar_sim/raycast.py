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
    The first window is `first_window` cells long; later ones grow as rays finish (about
    `window_budget` crossings per axis, at most the range), so the few long rays of a cast go
    to the end in one or two passes instead of many short ones. The per-ray state lives in
    two stacked arrays compacted once per window, so a window costs ~40 numpy calls.

    The result does not depend on the windows: crossing times t = t0 + i * dt and entered
    cells are computed per crossing index i by the same formulas whatever window holds them,
    and windows plus skips cover the ray without gaps. Grid coordinates are taken in a frame
    padded by range + 15 cells (the padding of the fixed 12-cell windows used before, so
    distances stay bit-identical to theirs). Crossings past a window's end cannot count, so
    their cell indices are clipped instead of computed inside the padding.

    Args:
        occupied: (H, W) bool obstacles (grid convention, row along +y).
        meta: resolution (m/cell) and origin (m); origin_yaw must be 0.
        max_range: the longest ray that will be cast (m).
        first_window: travel of the first window (cells, >= 1).
        window_budget: crossings per axis aimed at in later windows (rays x window length).
    """

    def __init__(self, occupied: np.ndarray, meta: GridMeta, max_range: float,
                 first_window: int = 12, window_budget: int = 4096) -> None:
        if meta.origin_yaw != 0.0:
            raise ValueError("ray casting needs an axis-aligned grid (origin_yaw 0)")
        if not (math.isfinite(max_range) and max_range > 0):
            raise ValueError(f"max_range must be finite and > 0, got {max_range}")
        occupied = np.asarray(occupied, dtype=bool)
        if occupied.ndim != 2:
            raise ValueError(f"occupied must be 2-D, got shape {occupied.shape}")
        if int(first_window) < 1 or int(window_budget) < 1:
            raise ValueError(f"first_window and window_budget must be >= 1, got "
                             f"{first_window}, {window_budget}")
        self.meta = meta
        self.res = float(meta.resolution)
        self.max_range = float(max_range)
        self.range_cells = int(math.ceil(self.max_range / self.res)) + 1
        self.first_window = min(int(first_window), self.range_cells)
        self.window_budget = int(window_budget)
        # Valid crossings lie within the range plus one cell of the origin. The frame is the
        # one of the fixed 12-cell windows used before (range + 12 + 3), which keeps every
        # distance bit-identical to theirs (another offset rounds grid coordinates otherwise).
        self.pad = self.range_cells + 15
        h, w = occupied.shape
        padded = np.ones((h + 2 * self.pad, w + 2 * self.pad), dtype=bool)
        padded[self.pad:self.pad + h, self.pad:self.pad + w] = occupied
        self.width = padded.shape[1]
        self.flat = padded.ravel()
        self.height = padded.shape[0]
        edt = euclidean_distance(~padded)
        # Safe skip (cells) from any point of a cell: D - 1.5 (see the class docstring).
        self.skip = np.maximum(edt - 1.5, 0.0).astype(np.float64).ravel()
        # Added to a crossing's time: 0 where it enters an occupied cell, 1e300 elsewhere.
        self._miss = np.where(self.flat, 0.0, 1e300)
        self._origin = np.array([[meta.origin_x], [meta.origin_y]])
        self._w_along = np.array([[1.0], [float(self.width)]])
        self._w_across = np.array([[float(self.width)], [1.0]])
        self._ray_index = np.arange(4096, dtype=np.float64)
        # Crossings of one axis inside a window of w cells: at most w + 1.
        self._steps = np.arange(self.range_cells + 1, dtype=np.float64)[:, None, None]

    def _cells(self, gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
        """Flat indices of the cells holding frame points (gx, gy) (cells, >= 0: there
        truncation is the floor)."""
        return gy.astype(np.intp) * self.width + gx.astype(np.intp)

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
        # Axis 0 of the per-axis fields: x boundaries (new columns), then y boundaries (rows).
        g_along = np.empty((2, n))
        np.subtract(origins.T, self._origin, out=g_along)
        g_along /= self.res
        g_along += self.pad
        gx, gy = g_along
        if not (np.isfinite(g_along).all() and np.isfinite(angles).all()):
            raise ValueError("ray origins and angles must be finite")
        d_along = np.empty((2, n))
        c, s = d_along
        np.cos(angles, out=c)
        np.sin(angles, out=s)
        out = np.full(n, np.inf)
        lo, hi = g_along.min(axis=1), g_along.max(axis=1)
        if lo[0] >= 0 and lo[1] >= 0 and hi[0] < self.width and hi[1] < self.height:
            start_occ = self.flat.take(self._cells(gx, gy))
        else:
            inside = (gx >= 0) & (gx < self.width) & (gy >= 0) & (gy < self.height)
            start_occ = np.ones(n, dtype=bool)
            start_occ[inside] = self.flat[self._cells(gx[inside], gy[inside])]
        pos = d_along > 0
        tiny = np.abs(d_along) < 1e-12
        safe = d_along
        if tiny.any():
            safe = d_along.copy()
            safe[tiny] = np.where(pos[tiny], 1e-12, -1e-12)
        cell0 = np.floor(g_along)
        b0 = cell0 + pos                                  # first boundary ahead
        sign = np.where(pos, 1.0, -1.0)
        abs_safe = np.abs(safe)
        # Per axis and ray: t0, dt, flat index of the first cell entered (without the across
        # part), flat step per crossing, across coordinate and direction, across stride.
        axis = np.empty((7, 2, n))
        np.subtract(b0, g_along, out=axis[0])
        axis[0] /= safe
        np.divide(1.0, abs_safe, out=axis[1])
        cell0 += sign
        np.multiply(cell0, self._w_along, out=axis[2])
        np.multiply(sign, self._w_along, out=axis[3])
        axis[4] = g_along[::-1]
        axis[5] = d_along[::-1]
        axis[6] = self._w_across
        # A window of w rows per axis spans w / max(|c|, |s|) cells of travel: the major
        # axis crosses at most one boundary per cell of its own, the minor axis fewer
        # (|c|, |s| >= 1e-12 where the guard replaced them, so the maximum is the same).
        ray = np.empty((8, n))
        ray[:2] = g_along
        ray[2:4] = d_along
        ray[4] = r_all
        ray[5] = self._ray_index[:n] if n <= self._ray_index.size else np.arange(n)
        np.maximum(abs_safe[0], abs_safe[1], out=ray[6])
        np.divide(1.0, ray[6], out=ray[6])
        ray[7] = 0.0
        if start_occ.any():
            out[start_occ] = 0.0
            axis, ray = _compact(~start_occ, axis, ray)
        window = self.first_window
        while ray.shape[1]:
            px, py, cx, sy, r, idx, stretch, tl = ray
            # 1. skip free space by the distance transform at the current point.
            tl += self.skip.take(self._cells(px + tl * cx, py + tl * sy))
            keep = tl < r
            if not keep.all():
                axis, ray = _compact(keep, axis, ray)
                px, py, cx, sy, r, idx, stretch, tl = ray
                if not ray.shape[1]:
                    break
            # 2. exact traversal of the next window, both axes' crossings in one batch:
            # crossing i of an axis is at t0 + i * dt and enters the cell with flat index
            # f + i * st + floor(g_across + t * d_across) * w_across.
            t_hi = np.minimum(tl + window * stretch, r)
            t0, dt, f, st, g_across, d_across, w_across_ = axis
            i = np.maximum(np.ceil((tl - t0) / dt), 0.0) + self._steps[:window + 1]
            t = i * dt
            t += t0
            flat = t * d_across
            flat += g_across
            np.floor(flat, out=flat)
            flat *= w_across_
            flat += f
            i *= st
            flat += i
            # Only crossings before t_hi count, and those lie inside the padding; the others'
            # indices are clipped (the cell they read does not matter). Misses get t + 1e300,
            # hits keep t exactly, so the minimum is the first hit when it is below t_hi.
            t += self._miss.take(flat.astype(np.intp), mode="clip")
            h = t.reshape(-1, t.shape[-1]).min(axis=0)
            done = h < t_hi
            out[idx[done].astype(np.intp)] = h[done] * self.res
            ray[7] = t_hi
            axis, ray = _compact(~done & (t_hi < r), axis, ray)
            window = min(self.range_cells,
                         max(self.first_window, self.window_budget // max(ray.shape[1], 1)))
        return out


def _compact(keep: np.ndarray, *arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    """The arrays' columns (last axis) where `keep`, C-contiguous (a boolean index on the last
    axis returns a strided layout that makes every later operation ~3x slower)."""
    idx = np.flatnonzero(keep)
    return tuple(a.take(idx, axis=-1) for a in arrays)


def cast_discs(origins: np.ndarray, angles: np.ndarray, centres: np.ndarray,
               radii: np.ndarray, ray_owner: np.ndarray | None = None,
               candidates: np.ndarray | None = None) -> np.ndarray:
    """Distance along each ray to the nearest disc it enters (exact ray-circle intersection).

    Args:
        origins: (R, 2) ray origins (m).
        angles: (R,) directions (rad).
        centres: (M, 2) disc centres (m).
        radii: (M,) disc radii (m).
        ray_owner: (R,) index of the disc each ray belongs to (ignored), or -1 / None.
        candidates: (R, M) bool, the discs each ray may hit (the others are ignored), or None.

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
    if candidates is not None:
        ok &= candidates
    return np.where(ok, t, np.inf).min(axis=1)
