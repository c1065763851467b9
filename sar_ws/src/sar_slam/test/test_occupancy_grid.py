"""Tiled copy-on-write grid: sharing, isolation, growth, export and memory."""

import numpy as np
import pytest

from sar_common.grid import GridMeta
from sar_slam.occupancy_grid import TiledLogOddsGrid, shared_memory_bytes


def write_block(g: TiledLogOddsGrid, x: float, y: float, value: float) -> None:
    tr0, tc0, a, b = g.tile_window(x, y, 0.5)
    win = g.read_window(tr0, tc0, a, b)
    touched = np.zeros(win.shape, dtype=bool)
    r = int(np.floor(y / g.resolution)) - tr0 * g.tile_size
    c = int(np.floor(x / g.resolution)) - tc0 * g.tile_size
    touched[r, c] = True
    win[r, c] = value
    g.write_window(tr0, tc0, win, touched)


def test_copies_share_tiles_until_written():
    g = TiledLogOddsGrid(0.05, 16)
    write_block(g, 0.3, 0.3, 2.0)
    h = g.copy()
    assert shared_memory_bytes([g, h]) == shared_memory_bytes([g])
    write_block(h, 0.3, 0.3, -1.0)
    assert g.logodds_at(0.3, 0.3)[0] == pytest.approx(2.0)
    assert h.logodds_at(0.3, 0.3)[0] == pytest.approx(-1.0)
    # Only the written tile was duplicated.
    assert shared_memory_bytes([g, h]) == shared_memory_bytes([g]) + 16 * 16 * 4
    # Writing again to an owned tile does not copy again.
    before = shared_memory_bytes([g, h])
    write_block(h, 0.35, 0.3, 1.0)
    assert shared_memory_bytes([g, h]) == before


def test_grid_grows_in_any_direction_and_exports_with_origin():
    g = TiledLogOddsGrid(0.1, 8)
    write_block(g, 0.05, 0.05, 3.0)
    occ, meta = g.to_occupancy("r1/map")
    assert occ.shape == (8, 8) and meta.origin_x == 0.0 and meta.frame_id == "r1/map"
    write_block(g, -3.0, 7.0, 3.0)  # far outside: the map grows to hold it
    occ, meta = g.to_occupancy("r1/map")
    assert meta.origin_x == pytest.approx(-3.2) and meta.origin_y == pytest.approx(0.0)
    assert occ.shape[0] * 0.1 >= 7.0 and occ.shape[1] * 0.1 >= 3.2
    r, c = meta.world_to_cell(-3.0, 7.0)
    assert occ[r, c] > 90
    r, c = meta.world_to_cell(0.05, 0.05)
    assert occ[r, c] > 90
    r, c = meta.world_to_cell(-1.0, 3.0)
    assert occ[r, c] == -1  # never observed


def test_from_occupancy_roundtrip():
    occ = np.full((20, 30), -1, dtype=np.int8)
    occ[5:10, 5:25] = 0
    occ[12, 3:8] = 100
    g = TiledLogOddsGrid.from_occupancy(occ, GridMeta(0.05, -0.5, 0.25), tile_size=16)
    out, meta = g.to_occupancy()
    r, c = meta.world_to_cell(-0.5 + 0.05 * 5.5, 0.25 + 0.05 * 12.5)
    assert out[r, c] >= 65  # log-odds 4 -> p = 0.98
    r, c = meta.world_to_cell(-0.5 + 0.05 * 10.5, 0.25 + 0.05 * 7.5)
    assert out[r, c] < 25
    assert (out >= 0).sum() == (occ >= 0).sum()


def test_thirty_particles_over_50m_share_memory():
    # 50 m x 50 m at 0.05 m = 1000 x 1000 cells = 4 MB of float32 per full copy.
    occ = np.zeros((1000, 1000), dtype=np.int8)
    base = TiledLogOddsGrid.from_occupancy(occ, GridMeta(0.05), tile_size=64)
    grids = [base.copy() for _ in range(30)]
    rng = np.random.default_rng(0)
    n_window_tiles = 0
    for g in grids:  # each particle then integrates its own scan somewhere (13 m window)
        x, y = rng.uniform(10, 40, 2)
        tr0, tc0, a, b = g.tile_window(x, y, 6.5)
        n_window_tiles += a * b
        win = g.read_window(tr0, tc0, a, b)
        g.write_window(tr0, tc0, win + 0.1, np.ones(win.shape, dtype=bool))
    shared = shared_memory_bytes(grids)
    full = 30 * 1000 * 1000 * 4
    # Tiles: 16 x 16 of 64 x 64 float32 = 4.2 MB base + each particle's own window tiles.
    assert shared < 0.25 * full, shared
    assert shared == base_bytes(base) + n_window_tiles * 64 * 64 * 4


def base_bytes(g: TiledLogOddsGrid) -> int:
    return shared_memory_bytes([g])


def test_bad_construction_is_refused():
    with pytest.raises(ValueError):
        TiledLogOddsGrid(0.0)
    with pytest.raises(ValueError):
        TiledLogOddsGrid(0.05, tile_size=2)
