"""Cost of reaching candidate cells: a wavefront over the inflated grid, or Manhattan distance.

The dissertation's cost term U_C (eq. 4.11) is the Manhattan distance from the robot to the
candidate. In rubble that underestimates badly (walls between robot and goal are ignored), so
the default here is the true travel cost: Dijkstra's wavefront from the robot over the
8-connected grid whose occupied cells are inflated by the robot radius plus a margin. Both are
in metres. Eq. 4.11 stays selectable to reproduce the dissertation's figures.

The wavefront is one call into scipy.sparse.csgraph (compiled Dijkstra) on a graph built with
vectorised numpy, so a 250 x 250 grid takes tens of milliseconds.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from sar_common.distance import euclidean_distance
from sar_common.grid import trinary

UNKNOWN_MODES = ("lethal", "free", "cost")

# 8-neighbour moves (drow, dcol) and their lengths in cells.
_MOVES = ((0, 1), (1, 0), (1, 1), (1, -1))


class PathCostError(ValueError):
    """Bad grid, configuration or start cell for the cost computation."""


@dataclass(frozen=True)
class CostConfig:
    """How the grid is turned into travel costs.

    Attributes:
        robot_radius: robot footprint radius (m).
        inflation_margin: extra clearance added to the radius for the lethal zone (m).
        unknown_mode: "lethal" (unknown cells are not traversable), "free" (traversable at
            free cost) or "cost" (traversable, each metre multiplied by `unknown_cost_factor`).
        unknown_cost_factor: cost multiplier for unknown cells in "cost" mode (>= 1).
        clearance_radius: beyond the lethal zone, cells closer than this to an obstacle cost
            extra, so paths keep away from walls (m); <= lethal radius disables it.
        clearance_weight: extra cost factor at the lethal edge, falling linearly to 0 at
            `clearance_radius` (dimensionless).
        narrow_cost: cells whose obstacle clearance lies between the bare robot radius and
            the lethal radius (radius + margin) -- passages the robot fits through but the
            margin closes -- are traversable with this extra cost factor (each metre there
            costs 1 + clearance weight + narrow_cost metres); 0 keeps them lethal. The world
            generator guarantees the victim only a route for the bare radius, and the
            mapped obstacles are a cell thicker than the true ones, so on many worlds the
            only way on is such a passage; the cost keeps the wide route preferred.
        free_below, occupied_from: occupancy thresholds (see sar_common.grid.trinary).
    """

    robot_radius: float = 0.2
    inflation_margin: float = 0.05
    unknown_mode: str = "lethal"
    unknown_cost_factor: float = 2.0
    clearance_radius: float = 0.6
    clearance_weight: float = 4.0
    narrow_cost: float = 5.0
    free_below: int = 25
    occupied_from: int = 65

    def __post_init__(self) -> None:
        for name in ("robot_radius", "inflation_margin", "clearance_radius",
                     "clearance_weight", "narrow_cost"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise PathCostError(f"{name} must be finite and >= 0, got {v}")
        if self.unknown_mode not in UNKNOWN_MODES:
            raise PathCostError(f"unknown_mode must be one of {UNKNOWN_MODES}, got "
                                f"{self.unknown_mode!r}")
        if not (np.isfinite(self.unknown_cost_factor) and self.unknown_cost_factor >= 1):
            raise PathCostError(f"unknown_cost_factor must be >= 1, got "
                                f"{self.unknown_cost_factor}")

    @property
    def lethal_radius(self) -> float:
        """Distance to an obstacle below which the robot centre may not go (m)."""
        return self.robot_radius + self.inflation_margin


@dataclass(frozen=True)
class CostGrid:
    """A grid ready for the wavefront.

    Attributes:
        traversable: bool mask of cells the robot centre may occupy.
        factor: float cost multiplier per cell (>= 1 where traversable).
        obstacle_distance: distance of each cell centre to the nearest occupied cell (m).
        resolution: cell size (m).
        narrow: bool mask of the traversable cells inside radius + margin (see
            `CostConfig.narrow_cost`), or None.
    """

    traversable: np.ndarray
    factor: np.ndarray
    obstacle_distance: np.ndarray
    resolution: float
    narrow: np.ndarray | None = None

    @property
    def shape(self) -> tuple[int, int]:
        return self.traversable.shape


@dataclass(frozen=True)
class CostField:
    """Result of the wavefront from one start cell.

    Attributes:
        cost: travel cost (m, weighted) from the start to each cell; inf where unreachable.
        predecessors: flat index of each cell's predecessor on its cheapest path (-9999 none).
        start: (row, col) the wavefront was seeded from (may differ from the requested cell
            when that one was not traversable, see `wavefront`).
    """

    cost: np.ndarray
    predecessors: np.ndarray
    start: tuple[int, int]


def obstacle_distance(occ: np.ndarray, resolution: float, occupied_from: int = 65) -> np.ndarray:
    """Euclidean distance (m) from each cell centre to the nearest occupied cell centre."""
    occupied = np.asarray(occ) >= occupied_from
    if not occupied.any():
        return np.full(occupied.shape, np.inf, dtype=np.float32)
    d = euclidean_distance(~occupied)   # measures to the nearest zero (occupied) cell
    return d.astype(np.float32) * float(resolution)


def build_cost_grid(occ: np.ndarray, resolution: float, cfg: CostConfig) -> CostGrid:
    """Inflate obstacles by `cfg.lethal_radius` and assign per-cell cost factors.

    Raises:
        PathCostError: if the grid is not 2-D integer or the resolution is not positive.
    """
    occ = np.asarray(occ)
    if occ.ndim != 2 or not np.issubdtype(occ.dtype, np.integer):
        raise PathCostError(f"grid must be a 2-D integer array, got {occ.dtype} {occ.shape}")
    if not (np.isfinite(resolution) and resolution > 0):
        raise PathCostError(f"resolution must be finite and > 0, got {resolution}")
    tri = trinary(occ, cfg.free_below, cfg.occupied_from)
    dist = obstacle_distance(occ, resolution, cfg.occupied_from)
    # The footprint may not reach the obstacle cell's edge, half a cell from its centre.
    traversable = dist - 0.5 * resolution >= cfg.lethal_radius
    narrow = None
    if cfg.narrow_cost > 0 and cfg.inflation_margin > 0:
        narrow = ~traversable & (dist - 0.5 * resolution >= cfg.robot_radius)
        traversable = traversable | narrow
    unknown = tri < 0
    if cfg.unknown_mode == "lethal":
        traversable &= ~unknown
    factor = np.ones(occ.shape, dtype=np.float32)
    if cfg.unknown_mode == "cost":
        factor[unknown] = cfg.unknown_cost_factor
    if cfg.clearance_radius > cfg.lethal_radius and cfg.clearance_weight > 0:
        band = cfg.clearance_radius - cfg.lethal_radius
        edge = dist - 0.5 * resolution
        closeness = np.clip((cfg.clearance_radius - edge) / band, 0.0, 1.0)
        factor += (cfg.clearance_weight * closeness).astype(np.float32)
    if narrow is not None:
        factor[narrow] += np.float32(cfg.narrow_cost)
    return CostGrid(traversable, factor, dist, float(resolution), narrow)


# The 8 neighbours in increasing flat-index order, so each CSR row comes out sorted.
_NEIGHBOURS = ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1))


class _CellGraph(NamedTuple):
    """The 8-connected graph over a cost grid's traversable cells, in CSR parts (the
    source row is added per wavefront)."""

    cells: np.ndarray      # flat grid index of each node
    node: np.ndarray       # padded grid index -> node (-1: not traversable)
    indptr: np.ndarray     # (m + 1,)
    indices: np.ndarray
    data: np.ndarray


# Recent cell graphs by grid content: the explorer plans on the same map several times
# (successive steps before the next map: 38 of a robot's 184 wavefronts in a 3-robot 60 s
# mission, half the traversable cells, each time on the grid of its previous wavefront), and
# the graph costs about as much as the Dijkstra itself. Keyed by the exact bytes, so a hit
# is the same graph. Two are kept (a large one is a few MB).
_GRAPHS: OrderedDict[tuple, _CellGraph] = OrderedDict()
_GRAPHS_KEPT = 2


def _cell_graph(grid: CostGrid) -> _CellGraph:
    """The grid's cell graph (built by _build_cell_graph, or the cached one)."""
    key = (grid.shape, grid.resolution, grid.factor.dtype.str,
           np.ascontiguousarray(grid.traversable).tobytes(),
           np.ascontiguousarray(grid.factor).tobytes())
    graph = _GRAPHS.get(key)
    if graph is None:
        graph = _build_cell_graph(grid)
        _GRAPHS[key] = graph
        while len(_GRAPHS) > _GRAPHS_KEPT:
            _GRAPHS.popitem(last=False)
    else:
        _GRAPHS.move_to_end(key)
    return graph


def _build_cell_graph(grid: CostGrid) -> _CellGraph:
    h, w = grid.shape
    wp = w + 2
    cells = np.flatnonzero(grid.traversable)                     # row-major, ascending
    m = cells.size
    # int32 indices when they fit: csgraph works on int32 and would convert int64 arrays.
    itype = np.int32 if m + 1 < 2 ** 31 else np.int64
    trav = np.zeros((h + 2, wp), dtype=bool)
    trav[1:-1, 1:-1] = grid.traversable
    fac = np.zeros((h + 2, wp), dtype=grid.factor.dtype)
    fac[1:-1, 1:-1] = grid.factor
    trav, fac = trav.ravel(), fac.ravel()
    here = (cells // w + 1) * wp + cells % w + 1                  # the same cells, padded
    node = np.full(trav.size, -1, dtype=itype)
    node[here] = np.arange(m, dtype=itype)
    fac_here = fac[here]
    ok = np.empty((m, 8), dtype=bool)
    nbr = np.empty((m, 8), dtype=itype)
    wt = np.empty((m, 8), dtype=np.result_type(fac.dtype, np.float32))
    for k, (dr, dc) in enumerate(_NEIGHBOURS):
        there = here + (dr * wp + dc)
        mk = trav[there]
        if dr and dc:
            mk &= trav[here + dr * wp] & trav[here + dc]
        ok[:, k] = mk
        nbr[:, k] = node[there]
        wt[:, k] = np.hypot(dr, dc) * grid.resolution * 0.5 * (fac_here + fac[there])
    indptr = np.zeros(m + 1, dtype=itype)
    indptr[1:] = ok.sum(axis=1, dtype=itype)
    np.cumsum(indptr, out=indptr)
    return _CellGraph(cells, node, indptr, nbr[ok], wt[ok].astype(np.float64))


def _graph_with_source(grid: CostGrid, seeds: np.ndarray, seed_dist: np.ndarray
                       ) -> tuple[csr_matrix, np.ndarray]:
    """The 8-connected graph over the traversable cells (edge weight = length x mean factor
    of its two cells, no corner cutting: both side cells of a diagonal move must be
    traversable), plus a virtual source node linked to every seed (a traversable cell) at
    its distance.

    Nodes are the traversable cells alone, numbered in row-major order (node k is cell
    `cells[k]`), and the source is node `cells.size`: an inflated map is mostly blocked and
    unknown cells, which need not be nodes (a numbering in the same order gives the same
    search, so the same costs and predecessors). Built straight in CSR form (each row's
    edges in increasing column order): no COO sort, no sparse addition.

    Returns:
        (graph, cells: flat grid index of each node but the source).
    """
    g = _cell_graph(grid)
    h, w = grid.shape
    m = g.cells.size
    order = np.argsort(seeds, kind="stable")
    seed_rows, seed_cols = np.divmod(seeds[order], w)
    seed_nodes = g.node[(seed_rows + 1) * (w + 2) + seed_cols + 1]
    if np.any(seed_nodes < 0):
        raise PathCostError("every wavefront seed must be a traversable cell")
    indices = np.concatenate([g.indices, seed_nodes])
    # csgraph drops explicit zeros, hence the tiny floor on the source's edges.
    data = np.concatenate([g.data, np.maximum(seed_dist[order], 1e-9)])
    indptr = np.append(g.indptr, g.indptr[-1] + seeds.size).astype(g.indptr.dtype)
    return csr_matrix((data, indices, indptr), shape=(m + 1, m + 1)), g.cells


def nearest_traversable(grid: CostGrid, cell: tuple[int, int], max_dist_m: float,
                        reachable: np.ndarray | None = None) -> tuple[int, int] | None:
    """The traversable cell closest to `cell` within `max_dist_m` (ties: lowest flat index),
    restricted to `reachable` (bool mask, e.g. finite wavefront cost) when given."""
    r, c = cell
    h, w = grid.shape
    ok = grid.traversable if reachable is None else (grid.traversable & reachable)
    if 0 <= r < h and 0 <= c < w and ok[r, c]:
        return int(r), int(c)
    k = int(np.ceil(max_dist_m / grid.resolution))
    r0, r1 = max(0, r - k), min(h, r + k + 1)
    c0, c1 = max(0, c - k), min(w, c + k + 1)
    if r0 >= r1 or c0 >= c1:
        return None
    sub = ok[r0:r1, c0:c1]
    if not sub.any():
        return None
    rr, cc = np.nonzero(sub)
    d2 = (rr + r0 - r) ** 2 + (cc + c0 - c) ** 2
    best = int(np.argmin(d2))
    if d2[best] * grid.resolution ** 2 > max_dist_m ** 2:
        return None
    return int(rr[best] + r0), int(cc[best] + c0)


def _seeds(grid: CostGrid, occupied: np.ndarray, cell: tuple[int, int], radius_m: float
           ) -> tuple[np.ndarray, np.ndarray]:
    """Traversable cells within `radius_m` of `cell` that the robot can see in a straight
    line through non-occupied cells, with their distances (m): where the wave may start."""
    r, c = cell
    h, w = grid.shape
    k = int(np.ceil(radius_m / grid.resolution))
    rr, cc = np.mgrid[max(0, r - k):min(h, r + k + 1), max(0, c - k):min(w, c + k + 1)]
    d = np.hypot(rr - r, cc - c) * grid.resolution
    ok = (d <= radius_m) & grid.traversable[rr, cc]
    rr, cc, d = rr[ok], cc[ok], d[ok]
    if rr.size == 0:
        return np.zeros(0, dtype=np.int64), np.zeros(0)
    # Straight-line visibility through free cells, sampled at quarter cells.
    n = 4 * k + 1
    f = np.linspace(0.0, 1.0, n)[None, :]
    sr = np.rint(r + (rr[:, None] - r) * f).astype(np.int64)
    sc = np.rint(c + (cc[:, None] - c) * f).astype(np.int64)
    visible = ~occupied[sr, sc].any(axis=1)
    return (rr[visible] * w + cc[visible]).astype(np.int64), d[visible]


def wavefront(grid: CostGrid, start: tuple[int, int], escape_radius_m: float = 0.5,
              limit_m: float = np.inf, occupied: np.ndarray | None = None) -> CostField:
    """Dijkstra travel cost from `start` to every cell (m, weighted by the cost factors).

    The wave starts from the start cell and from every traversable cell within
    `escape_radius_m` in straight-line sight of it (through non-occupied cells), each at its
    distance. So a robot whose cell is inside the inflated zone, or in a pocket of the
    traversable set cut off by the inflation (SLAM noise, a corner cut by the controller),
    can still plan its way out -- as Nav2 planners do for a start in the inflation.

    Args:
        occupied: bool mask of occupied cells for the sight test (default: cells with no
            traversable neighbourhood are not tested -- every seed is trusted).

    Raises:
        PathCostError: start outside the grid, or no traversable cell within the escape radius.
    """
    h, w = grid.shape
    r, c = int(start[0]), int(start[1])
    if not (0 <= r < h and 0 <= c < w):
        raise PathCostError(f"start cell {start} is outside the {h} x {w} grid")
    occ = occupied if occupied is not None else np.zeros(grid.shape, dtype=bool)
    seeds, dist0 = _seeds(grid, occ, (r, c), escape_radius_m)
    if grid.traversable[r, c]:
        # A usable start cell: the other seeds only matter when it sits in a pocket, so
        # they cost more than the grid moves to them would (paths start at the start).
        dist0 = np.where(seeds == r * w + c, 0.0, 2.0 * dist0 + 0.2)
        if not np.any(seeds == r * w + c):
            seeds, dist0 = np.append(seeds, r * w + c), np.append(dist0, 0.0)
    if seeds.size == 0:
        raise PathCostError(f"start cell {start} is blocked and no traversable cell lies "
                            f"within {escape_radius_m} m")
    graph, cells = _graph_with_source(grid, seeds, dist0)
    m = cells.size
    dist_c, pred_c = dijkstra(graph, directed=True, indices=m, return_predecessors=True,
                              limit=limit_m)
    dist = np.full(h * w, np.inf)
    dist[cells] = dist_c[:m]
    pred_c = pred_c[:m]
    # Back to flat grid indices: seeds start their paths (-1), no predecessor stays -9999.
    pred = np.full(h * w, -9999, dtype=pred_c.dtype)
    pred[cells] = np.where(pred_c == m, -1,
                           np.where(pred_c >= 0, cells[np.clip(pred_c, 0, max(m - 1, 0))],
                                    pred_c))
    return CostField(dist.reshape(h, w), pred.reshape(h, w), (r, c))


def near_cost(field: CostField, radius_m: float, resolution: float) -> np.ndarray:
    """Least wavefront cost within `radius_m` of each cell (a min filter over a disc): the
    cost of getting close to a cell that itself is blocked, e.g. a frontier cell beside an
    obstacle or in a gap narrower than the robot, from which the sensor still sees beyond."""
    k = int(np.ceil(radius_m / resolution))
    if k <= 0:
        return field.cost
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * k + 1, 2 * k + 1))
    cost = np.where(np.isfinite(field.cost), field.cost, np.float32(3e38)).astype(np.float32)
    out = cv2.erode(cost, kernel, borderType=cv2.BORDER_CONSTANT, borderValue=3e38)
    return np.where(out >= 3e38, np.inf, out.astype(np.float64))


def manhattan_cost(start_cell: tuple[int, int], rows: np.ndarray, cols: np.ndarray,
                   resolution: float) -> np.ndarray:
    """Eq. 4.11: U_C = |x_i - x_f| + |y_i - y_f| (m) from the start cell to each cell."""
    return (np.abs(np.asarray(rows) - start_cell[0]) +
            np.abs(np.asarray(cols) - start_cell[1])).astype(np.float64) * resolution
