"""Search coverage (where the victim sensor has looked) and goals chosen on it."""

import math

import numpy as np
import pytest

from sar_common.grid import GridMeta
from sar_common.validation import sanitize_scan
from sar_explore.coordination import Teammate
from sar_explore.explorer import EXPLORED, EXPLORING, Explorer, ExplorerConfig
from sar_explore.search_coverage import (
    SearchCoverage,
    SearchCoverageError,
    search_view,
    visible_polygon,
)
from sar_explore.utility import UtilityWeights

META = GridMeta(0.1, frame_id="r1/map")


def scan(ranges):
    return sanitize_scan(np.asarray(ranges, dtype=np.float32), -np.pi, 2 * np.pi / 360,
                         0.05, 6.0)


def test_open_view_covers_a_disc_of_the_search_range():
    cov = SearchCoverage(3.0)
    cov.add_view(np.array([5.0, 5.0, 0.3]), scan(np.full(360, np.inf)), META)
    mask = cov.mask_for(META, (100, 100))
    assert mask.sum() == pytest.approx(math.pi * 30 ** 2, rel=0.05)
    assert mask[50, 50] and mask[50, 78] and not mask[50, 82]   # 2.8 m in, 3.2 m out


def test_returns_clip_the_view_and_invalid_beams_are_left_out():
    r = np.full(360, np.inf)
    # beam i points at -pi + i deg: beams 170..190 look along +x-ish (-10..+10 deg)
    r[170:191] = 1.0
    cov = SearchCoverage(3.0)
    cov.add_view(np.array([5.0, 5.0, 0.0]), scan(r), META)
    m = cov.mask_for(META, (100, 100))
    assert m[50, 58] and not m[50, 65]          # wall at 1 m ahead: 2 m behind it unseen
    assert m[50, 25]                            # open to the back
    cov2 = SearchCoverage(3.0)
    cov2.add_view(np.array([5.0, 5.0, 0.0]), scan(np.full(360, np.nan)), META)
    assert cov2.covered_cells == 0


def test_mask_follows_a_growing_map_by_whole_cells_only():
    cov = SearchCoverage(1.0)
    cov.add_view(np.array([1.0, 1.0, 0.0]), scan(np.full(360, np.inf)), META)
    grown = GridMeta(0.1, origin_x=-2.0, origin_y=-1.0, frame_id="r1/map")
    m0, m1 = cov.mask_for(META, (40, 40)), cov.mask_for(grown, (60, 60))
    assert m0.sum() == m1.sum() > 0
    assert m1[10 + 10, 20 + 10] and m0[10, 10]   # the same cell, 2 m / 1 m of origin shift
    assert cov.mask_for(GridMeta(0.1, origin_x=0.05), (40, 40)) is None
    assert cov.mask_for(GridMeta(0.05), (40, 40)) is None
    with pytest.raises(SearchCoverageError):
        SearchCoverage(0.0)
    with pytest.raises(SearchCoverageError):
        cov.add_view(np.array([np.nan, 0.0, 0.0]), scan(np.full(360, np.inf)), META)


def test_search_view_marks_only_own_unsearched_free_cells_unknown():
    occ = np.array([[0, 0, 100, -1, 0]], dtype=np.int8)
    covered = np.array([[True, False, False, False, False]])
    own = np.array([[True, True, True, True, False]])
    assert search_view(occ, covered, own, 25).tolist() == [[0, -1, 100, -1, 0]]
    with pytest.raises(SearchCoverageError):
        search_view(occ, covered[:, :3], own, 25)


def test_a_mapped_but_unsearched_corridor_is_still_a_goal():
    """The laser mapped an 8 m corridor from its end: plain occupancy frontiers are used up,
    the search coverage still sends the robot down it."""
    occ = np.full((30, 100), 100, dtype=np.int8)
    occ[10:20, 5:95] = 0
    pose = np.array([1.0, 1.5, 0.0])
    plain = Explorer(ExplorerConfig(strategy="nearest_frontier", search_range=0.0))
    plain.set_map(occ, META)
    searching = Explorer(ExplorerConfig(strategy="nearest_frontier", search_range=3.0))
    searching.set_map(occ, META)
    walls = np.full(360, np.inf)
    assert plain.step(0.0, pose, scan(walls)).status.state == EXPLORED
    dec = searching.step(0.0, pose, scan(walls))
    assert dec.status.state == EXPLORING
    assert 3.5 <= dec.status.goal[0] <= 4.5       # the edge of the searched disc


def test_laser_frontiers_stay_candidates_next_to_the_searched_edge():
    """Mapped free space up to x = 9 m, unknown beyond: the laser frontier there and the
    edge of the searched disc (x ~ 4 m) are both candidates; the laser frontier, with unknown
    cells and uncovered ones in its R, is worth more."""
    occ = np.full((30, 120), -1, dtype=np.int8)
    occ[:, :90] = 100
    occ[10:20, 5:90] = 0
    pose = np.array([1.0, 1.5, 0.0])
    exp = Explorer(ExplorerConfig(strategy="utility", search_range=3.0,
                                  weights=UtilityWeights(cost_weight=0.0)))
    exp.set_map(occ, META)
    dec = exp.step(0.0, pose, scan(np.full(360, np.inf)))
    assert dec.status.state == EXPLORING and dec.status.goal[0] == pytest.approx(8.95)
    xs = sorted(float(np.mean(g[:, 0])) for g in dec.frontiers)
    assert len(xs) == 2 and xs[0] == pytest.approx(4.0, abs=0.3) and xs[1] > 8.5


def test_visible_polygon_is_the_free_disc_cut_by_walls_and_unknown():
    occ = np.zeros((100, 100), dtype=np.int8)
    cov = SearchCoverage(3.0)
    cov.add_visible((5.0, 5.0), occ, META, 25)
    m = cov.mask_for(META, occ.shape)
    assert m.sum() == pytest.approx(math.pi * 30 ** 2, rel=0.05)
    occ[:, 60] = 100                      # a wall 1 m east of the sensor
    occ[:, :35] = -1                      # unknown from 1.5 m west on
    cov = SearchCoverage(3.0)
    cov.add_visible((5.0, 5.0), occ, META, 25)
    m = cov.mask_for(META, occ.shape)
    assert m[50, 58] and not m[50, 62] and not m[50, 75]    # nothing seen behind the wall
    assert m[50, 37] and not m[50, 30]                      # nor into the unknown
    assert m[75, 50] and not m[82, 50]                      # open north: 2.5 m in, 3.2 out
    # a sensor not on a free cell of this map (or off it) sees nothing here
    assert visible_polygon(occ, META, (6.05, 5.0), 3.0, 25) is None
    assert visible_polygon(occ, META, (20.0, 5.0), 3.0, 25) is None
    assert visible_polygon(occ, META, (2.0, 5.0), 3.0, 25) is None


def test_team_search_takes_what_a_team_mate_searched_off_the_goals():
    """An 8 m corridor mapped from its west end, the victim sensor of this robot covered its
    first 3 m; a team mate announced positions along the rest: with team_search nothing is
    left to search, without it the robot goes down the corridor."""
    occ = np.full((30, 100), 100, dtype=np.int8)
    occ[10:20, 5:95] = 0
    pose = np.array([1.0, 1.5, 0.0])
    walls = np.full(360, np.inf)
    goals = {}
    for team_search in (False, True):
        exp = Explorer(ExplorerConfig(strategy="nearest_frontier", search_range=3.0,
                                      team_search=team_search))
        exp.set_map(occ, META)
        for x in (4.0, 5.5, 7.0, 8.5):   # 1.5 m apart: interpolated views
            exp.set_team([Teammate("r2", (x, 1.5), None, age=0.0)], own_id="r1")
            assert len(exp._mate_at) == team_search
        dec = exp.step(0.0, pose, scan(walls))
        goals[team_search] = (dec.status.state, dec.status.goal)
    assert goals[False][0] == EXPLORING and 3.5 <= goals[False][1][0] <= 4.5
    assert goals[True] == (EXPLORED, None)
