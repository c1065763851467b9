"""Frontier detection and the width filter on hand-made grids (dissertation 4.1.2)."""

import numpy as np
import pytest

from sar_common.map_io import load_map
from sar_explore.frontiers import (
    FrontierError,
    detect_frontiers,
    frontier_cells,
    frontier_mask,
    group_frontiers,
)


def test_border_between_free_and_unknown_is_one_group():
    occ = np.full((20, 20), -1, dtype=np.int8)
    occ[:, :10] = 0
    groups = detect_frontiers(occ, 0.1, 0.5)
    assert len(groups) == 1
    g = groups[0]
    assert g.size == 20
    assert set(g.cols.tolist()) == {9}
    assert g.centroid == pytest.approx((9.5, 9.0))
    assert g.extent_m == pytest.approx(np.hypot(1, 20) * 0.1)


def test_occupied_and_unknown_neighbours_classified():
    occ = np.array([[0, 0, 100, -1],
                    [0, 0, 0, -1],
                    [0, 50, 0, 0]], dtype=np.int8)
    m = frontier_mask(occ)
    # (1, 2) touches unknown at (1, 3); (2, 2) touches the in-between 50 at (2, 1) (unknown
    # per trinary) ; (0, 2) is occupied, never a frontier; (2, 3) touches (1, 3).
    expected = np.zeros_like(m)
    expected[1, 2] = expected[2, 2] = expected[2, 3] = True
    expected[1, 1] = True   # touches the 50 below it
    expected[2, 0] = True   # touches the 50 to its right
    np.testing.assert_array_equal(m, expected)


def test_diagonal_only_contact_is_not_a_frontier():
    occ = np.zeros((3, 3), dtype=np.int8)
    occ[0, 0] = -1
    m = frontier_mask(occ)
    assert not m[1, 1]
    assert m[0, 1] and m[1, 0]


def test_narrow_group_dropped_wide_group_kept():
    occ = np.zeros((30, 30), dtype=np.int8)
    occ[:, 20:] = -1            # long border at col 19
    occ[10, 5] = -1             # a one-cell pocket: ring of 4 frontier cells, 3x3 box
    kept = detect_frontiers(occ, 0.1, 0.5)
    assert len(kept) == 1 and set(kept[0].cols.tolist()) == {19}
    everything = detect_frontiers(occ, 0.1, 0.0)
    assert len(everything) == 2
    pocket = min(everything, key=lambda g: g.size)
    assert pocket.size == 4
    assert pocket.extent_m == pytest.approx(np.hypot(3, 3) * 0.1)


def test_eight_connected_grouping_and_order():
    mask = np.zeros((10, 10), dtype=bool)
    mask[[0, 1, 2], [0, 1, 2]] = True       # diagonal chain: one 8-connected group
    mask[7, 3:9] = True                     # a larger separate group
    groups = group_frontiers(mask, 0.1, 0.0)
    assert [g.size for g in groups] == [6, 3]
    rows, cols, gidx = frontier_cells(groups)
    assert rows.size == 9 and np.all(gidx[:6] == 0) and np.all(gidx[6:] == 1)


def test_groups_hold_their_label_image_cells_in_raster_order():
    """Each kept group is exactly the cells of its 8-connected component, row-major."""
    import cv2

    rng = np.random.default_rng(7)
    mask = rng.random((60, 70)) < 0.15
    _, labels = cv2.connectedComponents(mask.astype(np.uint8), connectivity=8)
    groups = group_frontiers(mask, 0.1, 0.0)
    assert sum(g.size for g in groups) == int(mask.sum())
    for g in groups:
        rows, cols = np.nonzero(labels == g.label)
        assert np.array_equal(g.rows, rows) and np.array_equal(g.cols, cols)


def test_no_frontier_in_fully_known_map():
    occ = np.zeros((10, 10), dtype=np.int8)
    occ[4:6, 4:6] = 100
    assert detect_frontiers(occ, 0.1, 0.0) == []
    assert frontier_cells([])[0].size == 0


def test_bad_input_raises():
    with pytest.raises(FrontierError):
        frontier_mask(np.zeros((2, 2, 2), dtype=np.int8))
    with pytest.raises(FrontierError):
        frontier_mask(np.zeros((4, 4), dtype=np.float32))
    with pytest.raises(FrontierError):
        group_frontiers(np.ones((4, 4), dtype=bool), 0.0, 0.5)
    with pytest.raises(FrontierError):
        group_frontiers(np.ones((4, 4), dtype=bool), 0.1, float("nan"))


@pytest.mark.parametrize("name", ["nav2_depot/depot.yaml", "nav2_warehouse/warehouse.yaml",
                                  "nav2_tb3_sandbox/tb3_sandbox.yaml"])
def test_frontiers_on_real_maps(shared_maps, name):
    occ, meta = load_map(shared_maps / name)
    groups = detect_frontiers(occ, meta.resolution, 0.5)
    mask = frontier_mask(occ)
    rows, cols, _ = frontier_cells(groups)
    # Every reported cell is a frontier cell: free with an unknown 4-neighbour.
    assert mask[rows, cols].all()
    assert (occ[rows, cols] >= 0).all() and (occ[rows, cols] < 25).all()
    padded = np.pad(occ, 1, constant_values=0)
    nb = np.stack([padded[rows, cols + 1], padded[rows + 2, cols + 1],
                   padded[rows + 1, cols], padded[rows + 1, cols + 2]])
    assert ((nb < 0) | ((nb >= 25) & (nb < 65))).any(axis=0).all()
    assert all(g.extent_m >= 0.5 for g in groups)
    # The filter only removes: the unfiltered groups cover at least as many cells.
    assert sum(g.size for g in detect_frontiers(occ, meta.resolution, 0.0)) >= rows.size
