"""P_find (eq. 4.12) on known swept areas, the p_c thresholds and the time window."""

import numpy as np
import pytest

from sar_common.grid import GridMeta
from sar_explore.percolator import (
    P_C_SITE_4,
    P_C_SITE_8,
    Percolator,
    PercolatorConfig,
    PercolatorError,
    p_find,
    percolation_threshold,
    swept_band_mask,
)

META = GridMeta(0.1)


def cfg(**kw):
    base = dict(window_s=4.0, robot_radius=0.2, sensing_range=0.8, min_travel_m=0.1)
    base.update(kw)
    return PercolatorConfig(**base)


def test_band_area_equals_the_formula_for_straight_motion():
    # v = 1 m/s for dt = 4 s, r + S = 1 m: 2 v (r + S) dt = 8 m^2 = 800 cells.
    band = swept_band_mask(np.array([[2.0, 5.0], [6.0, 5.0]]), 1.0, META, (100, 100))
    assert band.sum() == 800
    rows, cols = np.nonzero(band)
    assert rows.min() == 40 and rows.max() == 59 and cols.min() == 20 and cols.max() == 59


def test_p_find_known_obstacle_share():
    occ = np.zeros((100, 100), dtype=np.int8)
    occ[40:50, 30:50] = 100      # 2 m x 1 m = 200 cells inside the band
    occ[80:90, 80:90] = 100      # outside the band: must not count
    path = np.array([[2.0, 5.0], [4.0, 5.0], [6.0, 5.0]])
    assert p_find(occ, META, path, cfg()) == pytest.approx(1.0 - 200 / 800)


def test_unknown_band_cells_excluded_counted_or_free():
    occ = np.zeros((100, 100), dtype=np.int8)
    occ[50:60, 20:60] = -1       # 400 hidden cells in the 800-cell band
    occ[40:45, 20:60] = 100      # 200 occupied cells in the band
    path = np.array([[2.0, 5.0], [6.0, 5.0]])
    # default: the free share of the 400 observed band cells
    assert p_find(occ, META, path, cfg()) == pytest.approx(1.0 - 200 / 400)
    assert p_find(occ, META, path, cfg(band_unknown="obstacle")) == \
        pytest.approx(1.0 - 600 / 800)
    assert p_find(occ, META, path, cfg(band_unknown="free")) == pytest.approx(1.0 - 200 / 800)
    occ[:] = -1                  # nothing observed: undefined when excluded
    assert np.isnan(p_find(occ, META, path, cfg()))
    with pytest.raises(PercolatorError):
        cfg(band_unknown="maybe")


def test_standing_still_is_undefined():
    occ = np.zeros((50, 50), dtype=np.int8)
    assert np.isnan(p_find(occ, META, np.array([[2.0, 2.0], [2.0, 2.0]]), cfg()))
    assert np.isnan(p_find(occ, META, np.zeros((1, 2)), cfg()))


def test_thresholds_from_percolation_theory():
    assert percolation_threshold("site4") == pytest.approx(0.592746)
    assert percolation_threshold("site8") == pytest.approx(0.407254)
    assert P_C_SITE_4 + P_C_SITE_8 == pytest.approx(1.0)
    assert PercolatorConfig().effective_threshold == pytest.approx(0.407254)
    assert PercolatorConfig(lattice="site4").effective_threshold == pytest.approx(0.592746)
    assert PercolatorConfig(threshold=0.3).effective_threshold == 0.3
    with pytest.raises(PercolatorError):
        percolation_threshold("bond")
    with pytest.raises(PercolatorError):
        PercolatorConfig(window_s=0.0)
    with pytest.raises(PercolatorError):
        PercolatorConfig(threshold=1.5)


def test_window_keeps_only_the_last_dt():
    occ = np.zeros((100, 100), dtype=np.int8)
    occ[40:60, 10:20] = 100          # crowded region around x in [1, 2] m
    perc = Percolator(cfg(window_s=2.0))
    assert np.isnan(perc.evaluate(occ, META))
    for k in range(61):              # 0.1 m/s along y = 5 from x = 1 to 7 m... at 1 m/s
        t = 0.1 * k
        perc.add_pose(t, 1.0 + 0.1 * k, 5.0)
        if k == 10:
            assert not perc.window_full
    assert perc.window_full
    path = perc.path()
    assert path[0, 0] == pytest.approx(5.0, abs=1e-9) and path[-1, 0] == pytest.approx(7.0)
    # The crowded block is far behind the 2 s window now.
    assert perc.evaluate(occ, META) == pytest.approx(1.0)
    perc.add_pose(1.0, 0.0, 0.0)     # clock went backwards: window restarts
    assert not perc.window_full
