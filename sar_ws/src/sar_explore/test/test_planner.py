"""Planner on the inflated grid (Nav2 style: a lethal island in a 100 x 100 grid)."""

import numpy as np
import pytest

from sar_common.grid import GridMeta
from sar_common.map_io import load_map
from sar_explore.path_cost import (
    CostConfig,
    PathCostError,
    _graph_with_source,
    build_cost_grid,
    manhattan_cost,
    wavefront,
)
from sar_explore.planner import (
    PlanningError,
    extract_path,
    line_of_sight,
    lines_of_sight,
    plan_path,
)

META = GridMeta(0.1)
CFG = CostConfig(robot_radius=0.2, inflation_margin=0.05)


def densify(points, step=0.02):
    out = [points[0]]
    for a, b in zip(points[:-1], points[1:], strict=True):
        n = max(2, int(np.ceil(np.hypot(*(b - a)) / step)) + 1)
        out.append(np.linspace(a, b, n)[1:])
    return np.vstack([np.atleast_2d(o) for o in out])


def island_grid():
    occ = np.zeros((100, 100), dtype=np.int8)
    occ[30:70, 30:70] = 100            # lethal island 4 m x 4 m in the middle
    return occ


def assert_path_clear(occ, meta, path, cfg):
    grid = build_cost_grid(occ, meta.resolution, cfg)
    pts = densify(path)
    r, c = meta.world_to_cell(pts[:, 0], pts[:, 1])
    assert grid.traversable[r, c].all()
    # Every sampled point keeps the robot's radius from every obstacle cell edge.
    assert (grid.obstacle_distance[r, c] - 0.5 * meta.resolution >= cfg.robot_radius).all()


def test_path_around_lethal_island():
    occ = island_grid()
    path = plan_path(occ, META, (1.05, 5.05), (9.05, 5.05), CFG)
    assert path is not None
    assert path[0] == pytest.approx([1.05, 5.05]) and path[-1] == pytest.approx([9.05, 5.05])
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    # Straight line is 8 m; around a 4 m island (plus inflation) it is longer but bounded.
    assert 8.5 < length < 12.0
    assert_path_clear(occ, META, path, CFG)


def test_unpruned_path_is_8_connected_and_free():
    occ = island_grid()
    grid = build_cost_grid(occ, 0.1, CFG)
    field = wavefront(grid, (10, 10))
    cells = extract_path(field, (90, 90))
    assert cells is not None
    steps = np.abs(np.diff(cells, axis=0))
    assert steps.max() == 1 and (steps.sum(axis=1) >= 1).all()
    assert grid.traversable[cells[:, 0], cells[:, 1]].all()
    # Cost field: cost to the goal equals the sum of its edge costs (>= Euclidean length).
    assert field.cost[90, 90] >= np.hypot(80, 80) * 0.1 - 1e-9


def test_no_path_when_goal_enclosed_or_in_obstacle():
    occ = island_grid()
    assert plan_path(occ, META, (1.0, 1.0), (5.0, 5.0), CFG) is None      # inside island
    ring = np.zeros((100, 100), dtype=np.int8)
    ring[60:80, 60] = ring[60:80, 79] = ring[60, 60:80] = ring[79, 60:80] = 100
    assert plan_path(ring, META, (1.0, 1.0), (7.0, 7.0), CFG) is None     # walled off
    # A blocked goal with tolerance snaps to the nearest free cell outside the inflation.
    snapped = plan_path(occ, META, (1.0, 1.0), (2.95, 5.0), CFG, goal_tolerance_m=0.6)
    assert snapped is not None and snapped[-1][0] < 2.95


def test_unknown_cells_treatment():
    occ = np.zeros((50, 50), dtype=np.int8)
    occ[:, 20:30] = -1                # unknown band splitting the grid
    start, goal = (0.5, 2.5), (4.5, 2.5)
    assert plan_path(occ, META, start, goal, CFG) is None                  # lethal (default)
    free = plan_path(occ, META, start, goal, CostConfig(unknown_mode="free"))
    assert free is not None
    costed = CostConfig(unknown_mode="cost", unknown_cost_factor=3.0)
    grid = build_cost_grid(occ, 0.1, costed)
    field = wavefront(grid, (25, 5))
    assert field.cost[25, 45] == pytest.approx(4.0 + 2 * 1.0, abs=0.05)   # 1 m unknown x 3


def test_start_inside_inflation_escapes():
    occ = np.zeros((50, 50), dtype=np.int8)
    occ[25, 25] = 100
    # 0.15 m from the obstacle centre: inside the lethal zone, but the nearest free cell seeds.
    path = plan_path(occ, META, (2.55, 2.70), (0.5, 0.5), CFG)
    assert path is not None


def test_bad_input_raises():
    occ = island_grid()
    with pytest.raises(PlanningError):
        plan_path(occ, META, (-1.0, 1.0), (9.0, 9.0), CFG)
    with pytest.raises(PlanningError):
        plan_path(occ, META, (1.0, 1.0), (20.0, 9.0), CFG)
    with pytest.raises(PlanningError):
        plan_path(occ, META, (float("nan"), 1.0), (9.0, 9.0), CFG)
    with pytest.raises(PlanningError):
        plan_path(np.zeros((0, 0), dtype=np.int8), META, (0, 0), (0, 0), CFG)
    with pytest.raises(PlanningError):
        plan_path(occ.astype(float), META, (1.0, 1.0), (9.0, 9.0), CFG)
    with pytest.raises(PathCostError):
        CostConfig(unknown_mode="maybe")
    with pytest.raises(PathCostError):
        CostConfig(robot_radius=-0.1)
    grid = build_cost_grid(occ, 0.1, CFG)
    with pytest.raises(PathCostError):
        wavefront(grid, (100, 5))


def test_manhattan_cost_eq_4_11():
    c = manhattan_cost((10, 10), np.array([10, 13, 7]), np.array([14, 10, 6]), 0.1)
    np.testing.assert_allclose(c, [0.4, 0.3, 0.7])


@pytest.mark.parametrize("name", ["nav2_depot/depot.yaml", "nav2_warehouse/warehouse.yaml",
                                  "nav2_tb3_sandbox/tb3_sandbox.yaml"])
def test_planner_on_real_maps(shared_maps, name):
    occ, meta = load_map(shared_maps / name)
    cfg = CostConfig(robot_radius=0.2, inflation_margin=0.05)
    grid = build_cost_grid(occ, meta.resolution, cfg)
    rows, cols = np.nonzero(grid.traversable)
    assert rows.size > 0
    # Start at the traversable cell with the most clearance; goal = the cell of the same
    # connected free region farthest from it (so a path must exist).
    import cv2

    best = int(np.argmax(grid.obstacle_distance[rows, cols]))
    start = (int(rows[best]), int(cols[best]))
    _, labels = cv2.connectedComponents(grid.traversable.astype(np.uint8), connectivity=4)
    rr, cc = np.nonzero(labels == labels[start])
    far_i = int(np.argmax((rr - start[0]) ** 2 + (cc - start[1]) ** 2))
    far = (int(rr[far_i]), int(cc[far_i]))
    sx, sy = meta.cell_to_world(*start)
    gx, gy = meta.cell_to_world(*far)
    path = plan_path(occ, meta, (sx, sy), (gx, gy), cfg)
    assert path is not None and len(path) >= 2
    assert_path_clear(occ, meta, path, cfg)
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    assert length >= np.hypot(gx - sx, gy - sy) - 1e-6


def test_start_in_a_pocket_of_the_inflated_grid_escapes():
    occ = np.zeros((40, 40), dtype=np.int8)
    occ[18:23, 15] = occ[18:23, 25] = 100      # two posts close to the start cell
    occ[15, 18:23] = 100
    grid = build_cost_grid(occ, 0.1, CFG)
    start = (20, 20)
    assert grid.traversable[start]
    field = wavefront(grid, start, escape_radius_m=0.6, occupied=occ >= 65)
    # The whole free area is reachable (from the start or a seed in sight of it).
    free = grid.traversable & (occ < 65)
    assert np.isfinite(field.cost[free]).mean() > 0.95
    cells = extract_path(field, (2, 2))
    assert cells is not None and grid.traversable[cells[:, 0], cells[:, 1]].all()


def test_near_cost_reaches_frontier_beside_obstacle():
    from sar_explore.path_cost import near_cost

    occ = np.zeros((30, 30), dtype=np.int8)
    occ[:, 20] = 100
    grid = build_cost_grid(occ, 0.1, CFG)
    field = wavefront(grid, (15, 5))
    assert not np.isfinite(field.cost[15, 19])          # beside the wall: blocked
    reach = near_cost(field, 0.5, 0.1)
    assert np.isfinite(reach[15, 19]) and reach[15, 19] < field.cost[15, 5] + 2.0


def test_pruned_path_keeps_clearance_through_a_door():
    occ = np.zeros((60, 60), dtype=np.int8)
    occ[:, 30] = 100
    occ[40:48, 30] = 0                          # 0.8 m door
    cfg = CostConfig()
    path = plan_path(occ, META, (1.0, 1.0), (5.0, 1.0), cfg)
    assert path is not None
    pts = densify(path)
    grid = build_cost_grid(occ, 0.1, cfg)
    r, c = META.world_to_cell(pts[:, 0], pts[:, 1])
    at_door = np.abs(pts[:, 0] - 3.05) < 0.06
    # Through the door the path keeps more than the bare lethal distance from the jambs.
    assert (grid.obstacle_distance[r[at_door], c[at_door]] - 0.05 > cfg.lethal_radius + 0.05).all()


def test_narrow_passage_traversable_only_at_its_cost():
    """A 0.45 m gap at 0.05 m cells: the robot (0.4 m) fits, radius + margin (0.5 m) does not."""
    occ = np.zeros((40, 60), dtype=np.int8)
    occ[:, 30] = 100
    occ[16:25, 30] = 0                          # rows 16-24: 9 cells = 0.45 m
    closed = build_cost_grid(occ, 0.05, CostConfig(narrow_cost=0.0))
    assert not np.isfinite(wavefront(closed, (20, 10)).cost[20, 50])
    grid = build_cost_grid(occ, 0.05, CostConfig(narrow_cost=5.0))
    assert grid.narrow is not None and grid.narrow[20, 30] and not grid.narrow[18, 30]
    assert not grid.traversable[18, 30]         # closer than the bare radius: still lethal
    cost = wavefront(grid, (20, 10)).cost[20, 50]
    # through: 2 m of path, of which the narrow cells cost 1 + 4 + 5 per metre at least
    assert np.isfinite(cost) and cost > 2.0 + 9.0 * grid.narrow[20].sum() * 0.05 - 1e-6


def test_batched_line_of_sight_equals_the_scalar_test():
    rng = np.random.default_rng(1)
    for _ in range(150):
        h, w = (int(v) for v in rng.integers(5, 50, 2))
        trav = rng.random((h, w)) < rng.uniform(0.5, 0.98)
        a = (int(rng.integers(h)), int(rng.integers(w)))
        bs = np.stack([rng.integers(0, h, 30), rng.integers(0, w, 30)], axis=1)
        d = min(h - 1 - a[0], w - 1 - a[1])
        bs[:3] = [[a[0], bs[0, 1]], [bs[1, 0], a[1]], [a[0] + d, a[1] + d]]  # axis, diagonal
        bs = bs[(bs[:, 0] != a[0]) | (bs[:, 1] != a[1])]
        want = [line_of_sight(trav, a, (int(r), int(c))) for r, c in bs]
        assert lines_of_sight(trav, a, bs).tolist() == want


def _reference_graph(grid):
    """The 8-connected grid graph assembled from COO triplets (the slow, obvious way)."""
    from scipy.sparse import csr_matrix

    h, w = grid.shape
    src, dst, wt = [], [], []
    for r in range(h):
        for c in range(w):
            if not grid.traversable[r, c]:
                continue
            for dr, dc in ((-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0),
                           (1, 1)):
                rr, cc = r + dr, c + dc
                if not (0 <= rr < h and 0 <= cc < w and grid.traversable[rr, cc]):
                    continue
                if dr and dc and not (grid.traversable[rr, c] and grid.traversable[r, cc]):
                    continue
                src.append(r * w + c)
                dst.append(rr * w + cc)
                wt.append(np.hypot(dr, dc) * grid.resolution * 0.5
                          * (grid.factor[r, c] + grid.factor[rr, cc]))
    return csr_matrix((wt, (src, dst)), shape=(h * w + 1, h * w + 1))


def test_csr_graph_equals_the_coo_assembly():
    rng = np.random.default_rng(2)
    occ = np.where(rng.random((30, 40)) < 0.01, 100, 0).astype(np.int8)
    occ[rng.random(occ.shape) < 0.1] = -1
    grid = build_cost_grid(occ, 0.05, CostConfig(unknown_mode="cost"))
    assert 100 < grid.traversable.sum() < grid.traversable.size   # blocked and free cells
    free = np.flatnonzero(grid.traversable)
    seeds = np.array([free[len(free) // 2], free[3]])
    got, cells = _graph_with_source(grid, seeds, np.array([0.0, 0.3]))
    assert cells.tolist() == np.flatnonzero(grid.traversable).tolist()
    # The graph's nodes are the traversable cells (and the source, last).
    want = _reference_graph(grid)[cells][:, cells]
    assert got.has_sorted_indices
    diff = got[:-1, :-1] - want
    assert diff.nnz == 0 or abs(diff).max() < 1e-6
    assert (got[:-1] != 0).nnz == want.nnz
    assert cells[got[-1].indices].tolist() == sorted(seeds.tolist())
    assert np.allclose(got[-1].data, [0.3, 1e-9])
    with pytest.raises(PathCostError, match="traversable"):
        _graph_with_source(grid, np.flatnonzero(~grid.traversable)[:1], np.array([0.0]))


def test_wavefront_on_a_repeated_grid_reuses_the_same_graph():
    occ = np.zeros((40, 50), dtype=np.int8)
    occ[15:22, 8:14] = 100
    grid = build_cost_grid(occ, 0.05, CostConfig())
    start = (20, 3)
    first = wavefront(grid, start)
    again = wavefront(build_cost_grid(occ.copy(), 0.05, CostConfig()), start)
    assert np.array_equal(first.cost, again.cost)
    assert np.array_equal(first.predecessors, again.predecessors)
    # A changed map is a different graph: a wall across the grid cuts the far side off.
    walled = occ.copy()
    walled[:, 25] = 100
    cut = wavefront(build_cost_grid(walled, 0.05, CostConfig()), start)
    assert np.isinf(cut.cost[:, 30:]).all() and np.isfinite(first.cost[:, 30:]).any()
