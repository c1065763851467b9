"""Grid path planner: Dijkstra on the occupancy grid inflated by the robot radius.

The cost field comes from `path_cost.wavefront` (8-connected, no corner cutting, unknown cells
lethal / free / costed by parameter). One wavefront from the robot serves both the utility's
cost term and the path to whichever frontier wins, so the explorer plans once per decision.
The cell path is then shortened by line-of-sight pruning on the traversable mask, which gives
the path follower long straight segments instead of a staircase.
"""

from __future__ import annotations

import numpy as np

from sar_common.grid import GridMeta
from sar_explore.path_cost import (
    CostConfig,
    CostField,
    CostGrid,
    PathCostError,
    build_cost_grid,
    nearest_traversable,
    wavefront,
)


class PlanningError(ValueError):
    """Bad input to the planner (not: "no path", which is a None result)."""


def extract_path(field: CostField, goal: tuple[int, int]) -> np.ndarray | None:
    """Cells from the wavefront's seed to `goal` as an (K, 2) int array of (row, col), or
    None if the goal is unreachable."""
    h, w = field.cost.shape
    r, c = int(goal[0]), int(goal[1])
    if not (0 <= r < h and 0 <= c < w) or not np.isfinite(field.cost[r, c]):
        return None
    pred = field.predecessors.ravel()
    node = r * w + c
    out = [node]
    # A path never revisits a cell, so h*w bounds the walk even on a corrupt predecessor map.
    for _ in range(h * w):
        nxt = int(pred[node])
        if nxt < 0:
            break
        node = nxt
        out.append(node)
    else:
        return None
    flat = np.array(out[::-1], dtype=np.int64)
    return np.stack(np.divmod(flat, w), axis=1)


def line_of_sight(traversable: np.ndarray, a: tuple[int, int], b: tuple[int, int]) -> bool:
    """Whether every cell the segment between the centres of cells a and b passes through is
    traversable (exact: the cells between consecutive row/column boundary crossings)."""
    (r0, c0), (r1, c1) = (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))
    dr, dc = r1 - r0, c1 - c0
    ts = [np.array([0.0, 1.0])]
    # Cell k spans [k - 0.5, k + 0.5] in index coordinates; boundaries at half-integers.
    if abs(dr) > 1e-12:
        lo, hi = sorted((r0, r1))
        ks = np.arange(np.floor(lo + 0.5), np.ceil(hi + 0.5)) + 0.5
        ts.append((ks - r0) / dr)
    if abs(dc) > 1e-12:
        lo, hi = sorted((c0, c1))
        ks = np.arange(np.floor(lo + 0.5), np.ceil(hi + 0.5)) + 0.5
        ts.append((ks - c0) / dc)
    t = np.unique(np.clip(np.concatenate(ts), 0.0, 1.0))
    mid = 0.5 * (t[:-1] + t[1:]) if t.size > 1 else t
    rr = np.floor(r0 + mid * dr + 0.5).astype(np.int64)
    cc = np.floor(c0 + mid * dc + 0.5).astype(np.int64)
    return bool(traversable[rr, cc].all())


def lines_of_sight(traversable: np.ndarray, a: tuple[int, int], bs: np.ndarray
                   ) -> np.ndarray:
    """`line_of_sight(traversable, a, b)` for every row b of `bs` ((K, 2) cells) at once.

    The same crossings in the same floating-point operations: each segment's boundary
    crossings come from one shared range of boundaries, those outside the segment clip to
    t = 0 or 1 and, like repeated crossings (a corner), give empty intervals that test
    nothing -- so each answer equals the scalar function's.
    """
    bs = np.asarray(bs, dtype=np.float64).reshape(-1, 2)
    if bs.shape[0] == 0:
        return np.zeros(0, dtype=bool)
    r0, c0 = float(a[0]), float(a[1])
    dr, dc = bs[:, 0] - r0, bs[:, 1] - c0
    parts = [np.zeros((bs.shape[0], 1)), np.ones((bs.shape[0], 1))]
    for start, d, ends in ((r0, dr, bs[:, 0]), (c0, dc, bs[:, 1])):
        lo = min(start, float(ends.min()))
        hi = max(start, float(ends.max()))
        ks = np.arange(np.floor(lo + 0.5), np.ceil(hi + 0.5)) + 0.5
        moving = np.abs(d) > 1e-12
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (ks[None, :] - start) / d[:, None]
        parts.append(np.where(moving[:, None], t, 0.0))
    t = np.sort(np.clip(np.concatenate(parts, axis=1), 0.0, 1.0), axis=1)
    mid = 0.5 * (t[:, :-1] + t[:, 1:])
    rr = np.floor(r0 + mid * dr[:, None] + 0.5).astype(np.int64)
    cc = np.floor(c0 + mid * dc[:, None] + 0.5).astype(np.int64)
    h, w = traversable.shape
    np.clip(rr, 0, h - 1, out=rr)   # only empty intervals can fall outside the grid
    np.clip(cc, 0, w - 1, out=cc)
    return (traversable[rr, cc] | ~(t[:, 1:] > t[:, :-1])).all(axis=1)


def prune_path(cells: np.ndarray, traversable: np.ndarray, max_segment_cells: int = 40
               ) -> np.ndarray:
    """Drop intermediate cells while the straight segment stays traversable (greedy LOS)."""
    if len(cells) <= 2:
        return cells
    keep = [0]
    i = 0
    n = len(cells)
    while i < n - 1:
        # Binary search for the farthest visible cell: every kept segment is verified, so
        # the result is always collision-free even where visibility is not monotone. The
        # visibility of every cell the search may probe is computed in one batch.
        lo, hi = i + 1, min(n - 1, i + max_segment_cells)
        visible = lines_of_sight(traversable, tuple(cells[i]), cells[lo:hi + 1])
        first = lo
        while lo < hi:
            mid = (lo + hi + 1) // 2
            if visible[mid - first]:
                lo = mid
            else:
                hi = mid - 1
        keep.append(lo)
        i = lo
    return cells[keep]


def comfortable_mask(grid: CostGrid, cells: np.ndarray) -> np.ndarray:
    """Cells a pruned segment may cross: the planned cells themselves, plus traversable cells
    in the outer half of the clearance band or beyond. Shortcuts may not hug obstacles closer
    than the cost-weighted path chose to (line of sight alone would cut every corner at the
    lethal distance, leaving no room for tracking error). Narrow-passage cells (radius +
    margin closes them) are never shortcuts."""
    extra = grid.factor - 1.0
    wide = grid.traversable if grid.narrow is None else grid.traversable & ~grid.narrow
    limit = 0.5 * float(extra[wide].max()) if wide.any() else 0.0
    mask = wide & (extra <= limit + 1e-9)
    mask[cells[:, 0], cells[:, 1]] = True
    return mask


def cells_to_points(cells: np.ndarray, meta: GridMeta) -> np.ndarray:
    """(K, 2) (row, col) -> (K, 2) (x, y) cell centres in the grid's frame (m)."""
    x, y = meta.cell_to_world(cells[:, 0], cells[:, 1])
    return np.stack([x, y], axis=1)


def _cell_of(meta: GridMeta, shape: tuple[int, int], xy, what: str) -> tuple[int, int]:
    x, y = float(xy[0]), float(xy[1])
    if not (np.isfinite(x) and np.isfinite(y)):
        raise PlanningError(f"{what} ({x}, {y}) is not finite")
    r, c = meta.world_to_cell(x, y)
    r, c = int(r), int(c)
    if not (0 <= r < shape[0] and 0 <= c < shape[1]):
        raise PlanningError(f"{what} ({x:.2f}, {y:.2f}) m is outside the {shape[0]} x "
                            f"{shape[1]} grid")
    return r, c


def plan_on_field(grid: CostGrid, field: CostField, goal_cell: tuple[int, int],
                  goal_tolerance_m: float = 0.0, prune: bool = True) -> np.ndarray | None:
    """Cell path on an existing wavefront to `goal_cell`, or to the nearest reachable
    traversable cell within `goal_tolerance_m` of it when the goal itself is blocked; None if
    there is none."""
    goal = nearest_traversable(grid, goal_cell, goal_tolerance_m,
                               reachable=np.isfinite(field.cost))
    if goal is None:
        return None
    cells = extract_path(field, goal)
    if cells is None:
        return None
    return prune_path(cells, comfortable_mask(grid, cells)) if prune else cells


def plan_path(occ: np.ndarray, meta: GridMeta, start_xy, goal_xy, cfg: CostConfig,
              goal_tolerance_m: float = 0.0, prune: bool = True) -> np.ndarray | None:
    """Plan from `start_xy` to `goal_xy` (m, in the grid's frame) on the inflated grid.

    Args:
        occ: int8 occupancy grid.
        meta: its placement.
        start_xy, goal_xy: (x, y) in metres.
        cfg: inflation and unknown-cell treatment.
        goal_tolerance_m: a blocked goal is replaced by the nearest traversable cell within
            this distance (m).
        prune: shorten the cell path by line-of-sight pruning.

    Returns:
        (K, 2) waypoints (x, y) in metres, first = start cell centre, last = goal cell centre;
        None if no path exists (goal blocked, enclosed, or start enclosed).

    Raises:
        PlanningError: malformed grid or configuration, start/goal not finite or off the grid.
    """
    occ = np.asarray(occ)
    if occ.ndim != 2 or occ.size == 0:
        raise PlanningError(f"grid must be a non-empty 2-D array, got shape {occ.shape}")
    start = _cell_of(meta, occ.shape, start_xy, "start")
    goal = _cell_of(meta, occ.shape, goal_xy, "goal")
    try:
        grid = build_cost_grid(occ, meta.resolution, cfg)
        field = wavefront(grid, start, escape_radius_m=cfg.lethal_radius + meta.resolution,
                          occupied=occ >= cfg.occupied_from)
    except PathCostError as exc:
        if "blocked" in str(exc):
            return None
        raise PlanningError(str(exc)) from exc
    cells = plan_on_field(grid, field, goal, goal_tolerance_m, prune)
    return None if cells is None else cells_to_points(cells, meta)
