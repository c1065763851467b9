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


def test_unknown_band_cells_at_the_prior_excluded_counted_or_free():
    occ = np.zeros((100, 100), dtype=np.int8)
    occ[50:60, 20:60] = -1       # 400 hidden cells in the 800-cell band
    occ[40:45, 20:60] = 100      # 200 occupied cells in the band
    path = np.array([[2.0, 5.0], [6.0, 5.0]])
    # "prior": A_obstacle = summed occupancy probability over the whole band, unknown
    # cells at 0.5 (eq. 4.12 over 2 v (r + S) dt, fig. 4.8's prior)
    assert p_find(occ, META, path, cfg(band_unknown="prior")) == \
        pytest.approx(1.0 - (200 + 0.5 * 400) / 800)
    # default "exclude": the free share of the 400 observed band cells
    assert p_find(occ, META, path, cfg()) == pytest.approx(1.0 - 200 / 400)
    assert p_find(occ, META, path, cfg(band_unknown="obstacle")) == \
        pytest.approx(1.0 - 600 / 800)
    assert p_find(occ, META, path, cfg(band_unknown="free")) == pytest.approx(1.0 - 200 / 800)
    occ[:] = -1                  # nothing observed: undefined when excluded, the prior else
    assert np.isnan(p_find(occ, META, path, cfg()))
    assert p_find(occ, META, path, cfg(band_unknown="prior")) == pytest.approx(0.5)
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


def test_prior_counts_each_cells_occupancy_probability():
    occ = np.zeros((100, 100), dtype=np.int8)
    occ[40:50, 20:60] = 30       # 400 band cells at p = 0.3, 400 free
    path = np.array([[2.0, 5.0], [6.0, 5.0]])
    assert p_find(occ, META, path, cfg(band_unknown="prior")) == \
        pytest.approx(1.0 - 0.3 * 400 / 800)


def _laser_mapped_rubble(density: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A 16 m field of random obstacles with a free lane along y = 8 m, mapped by a 360-beam
    6 m laser (exact ray casting, free along each beam, occupied at the hit) from every
    0.25 m of a 2.5 m drive along the lane: the map a robot has after one window of eq.
    4.12 at 0.5 m/s. Returns (map, path)."""
    from sar_explore.sim_loop import integrate_scan
    from sar_sim.raycast import GridRaycaster
    from sar_sim.world import scatter_obstacles

    rr, cc = np.mgrid[0:160, 0:160]
    lane = (np.abs(rr - 80) <= 5) & (cc >= 20) & (cc <= 100)
    world = scatter_obstacles((160, 160), np.random.default_rng(seed), density, (3, 20),
                              keep_free=lane, border_cells=1)
    caster = GridRaycaster(world, META, 6.0)
    grid = np.full(world.shape, -1, dtype=np.int8)
    angles = np.linspace(-np.pi, np.pi, 360, endpoint=False)
    path = np.array([[4.0 + 0.25 * k, 8.05] for k in range(11)])
    for x, y in path:
        ranges = caster.cast(np.tile([x, y], (angles.size, 1)), angles, 6.0)
        ranges[ranges > 6.0] = np.inf
        integrate_scan(grid, META, np.array([x, y, 0.0]), ranges, angles, 6.0)
    return grid, path


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_p_find_is_under_p_c_in_laser_mapped_clutter_and_over_it_in_open_space(seed):
    """The dissertation's reading (S_max = 6 m, eq. 4.4's p_c, A_obstacle at the prior) tells
    dense rubble from open space on the map a laser makes of it. The default (the free share
    of the observed band cells) reads 0.81-0.84 even at density 0.7, where the laser maps
    only the obstacles' rims and ~95 % of the band stays unknown: it never falls under p_c."""
    paper = PercolatorConfig(band_unknown="prior", lattice="site4")
    thr = paper.effective_threshold
    dense, path = _laser_mapped_rubble(0.7, seed)
    assert p_find(dense, META, path, paper) < thr
    default = PercolatorConfig()
    assert p_find(dense, META, path, default) > default.effective_threshold + 0.3
    open_, path = _laser_mapped_rubble(0.05, seed)
    assert p_find(open_, META, path, paper) > thr + 0.1


def test_explorer_with_eqs_4_12_and_4_4_leaves_laser_mapped_clutter_not_open_space():
    from dataclasses import replace

    from sar_explore.explorer_config import ExplorerConfig
    from sar_explore.leave_policy import LEAVE, LeavePolicy

    cfg = ExplorerConfig(percolator=PercolatorConfig(band_unknown="prior", lattice="site4"))
    events = {}
    for density in (0.7, 0.05):
        occ, path = _laser_mapped_rubble(density, 0)
        policy = LeavePolicy(cfg, Percolator(replace(cfg.percolator,
                                                     robot_radius=cfg.cost.robot_radius)))
        times = np.linspace(0.0, 5.0, len(path))
        got = []
        for t, (x, y) in zip(times, path, strict=True):
            policy.percolator.add_pose(t, x, y)
            got.append(policy.update(t, occ, META, np.array([x, y, 0.0])))
        events[density] = got
        assert policy.leaving == (density == 0.7)
    assert events[0.7].count(LEAVE) == 1 and LEAVE not in events[0.05]
