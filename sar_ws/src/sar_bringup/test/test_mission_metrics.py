"""Mission figures against hand-computed cases."""

import math

import numpy as np
import pytest

from sar_bringup.mission import metrics as mm
from sar_bringup.mission.live_view import progress_bar, summary_table
from sar_bringup.mission.report import render_report, write_report_json
from sar_common.grid import GridMeta
from sar_common.motion import compose


def test_path_length_and_ate():
    traj = np.array([[0, 0, 0], [3, 4, 0], [3, 8, 0]], dtype=float)
    assert mm.path_length(traj) == pytest.approx(9.0)
    est = traj + np.array([0.3, 0.4, 0.0])
    assert mm.absolute_trajectory_error(est, traj) == pytest.approx(0.5)
    assert math.isnan(mm.absolute_trajectory_error(est[:2], traj))


def test_start_frame_and_true_relative_pose():
    start_a = np.array([2.0, 1.0, 0.5])
    start_b = np.array([-3.0, 4.0, -1.2])
    rel = mm.true_relative_pose(start_a, start_b)
    # A point 1 m ahead of B, mapped with the relative pose, lands where A's frame sees it.
    p_b = np.array([1.0, 0.0, 0.0])
    in_world = compose(start_b, p_b)
    np.testing.assert_allclose(compose(rel, p_b)[:2], mm.in_start_frame([in_world], start_a)[0][:2])
    dt, dth = mm.transform_error((rel[0] + 0.3, rel[1] - 0.4, rel[2] + 0.1), rel)
    assert dt == pytest.approx(0.5) and dth == pytest.approx(0.1)


def test_coverage_and_redundancy():
    free = np.ones((10, 10), bool)
    a = np.zeros((10, 10), bool)
    a[:, :6] = True
    b = np.zeros((10, 10), bool)
    b[:, 4:8] = True
    cov = mm.coverage(free, [a, b])
    assert cov.coverage == pytest.approx(0.8) and cov.redundant == pytest.approx(0.25)


def test_map_known_in_world_places_cells_with_start_pose():
    world_meta = GridMeta(0.1, 0.0, 0.0)
    robot_map = np.full((5, 5), -1, np.int8)
    robot_map[0:3, 0:3] = 0                              # 3 x 3 cells round the start
    meta = GridMeta(0.1, -0.15, -0.15)                  # cell (1, 1) centred on the start
    seen = mm.map_known_in_world(robot_map, meta, np.array([1.0, 2.0, 1.0]), world_meta,
                                 (40, 40))
    assert seen[20, 10]                                  # the world cell holding the start
    x, y = world_meta.cell_to_world(*np.nonzero(seen))
    assert (np.hypot(x - 1.0, y - 2.0) < 0.22).all() and 7 <= seen.sum() <= 11




@pytest.mark.parametrize("yaw", [0.0, 0.1, 0.3, np.pi / 4, 1.0, -2.5])
@pytest.mark.parametrize("world_res", [0.05, 0.025])
def test_a_fully_known_map_marks_every_world_cell_under_it_at_any_rotation(yaw, world_res):
    """A robot map known everywhere marks every world cell its footprint covers, whatever
    the start's heading and the world's resolution (carrying the map's cell centres into
    the world missed 17 % of them at 45 degrees); and nothing outside it."""
    occ = np.zeros((200, 200), dtype=np.int8)           # 10 m x 10 m, centred on the start
    meta = GridMeta(0.05, -5.0, -5.0)
    n = int(round(25.0 / world_res))
    world_meta = GridMeta(world_res, 0.0, 0.0)
    seen = mm.map_known_in_world(occ, meta, np.array([12.5, 12.3, yaw]), world_meta, (n, n))
    x, y = world_meta.cell_to_world(*np.mgrid[0:n, 0:n])
    d = np.hypot(x - 12.5, y - 12.3)
    assert seen[d < 4.9].all()                          # the inscribed disc, a cell inside
    assert not seen[d > 7.1].any()                      # beyond the square's corners


def test_map_known_in_world_unrotated_marks_the_cells_the_map_centres_fall_in():
    """Unrotated, one resolution, any sub-cell offset: exactly the world cells holding the
    known cells' centres (what the former forward mapping gave)."""
    rng = np.random.default_rng(3)
    occ = np.where(rng.random((60, 50)) < 0.4, 0, -1).astype(np.int8)
    meta = GridMeta(0.1, -2.0, -3.0)
    world_meta = GridMeta(0.1, 0.0, 0.0)
    for start in (np.array([5.03, 6.07, 0.0]), np.array([5.08, 6.02, 0.0])):
        seen = mm.map_known_in_world(occ, meta, start, world_meta, (120, 120))
        rows, cols = np.nonzero(occ >= 0)
        x, y = meta.cell_to_world(rows, cols)
        wr, wc = world_meta.world_to_cell(x + start[0], y + start[1])
        expected = np.zeros((120, 120), dtype=bool)
        expected[wr, wc] = True
        assert (seen == expected).all()


def test_search_sweep_follows_the_path_within_range_and_line_of_sight():
    """The victim sensor's sweep: the disc of its range around each pose, cut by walls; two
    robots on the same path search the same cells (all redundant), on opposite sides of a
    wall none of the same."""
    meta = GridMeta(0.1, 0.0, 0.0)
    occ = np.zeros((100, 100), np.int8)
    occ[:, 50] = 100                                   # a wall along x = 5.0 m
    path = np.array([[2.0, y, 0.0] for y in np.arange(2.0, 8.01, 0.1)])
    a = mm.search_sweep(occ, meta, path, radius=1.5)
    rows, cols = np.nonzero(a)
    xs, ys = (cols + 0.5) * 0.1, (rows + 0.5) * 0.1
    assert xs.max() < 3.6 and xs.min() > 0.4 and ys.min() > 0.4 and ys.max() < 9.6
    assert a[50, 20] and a[50, 34] and not a[50, 37]   # 1.5 m either side of the path
    near_wall = mm.search_sweep(occ, meta, np.array([[4.5, 5.0, 0.0]]), radius=2.0)
    assert near_wall[50, 45] and not near_wall[:, 50:].any()   # the wall blocks the view
    same = mm.coverage(occ == 0, [a, mm.search_sweep(occ, meta, path, radius=1.5)])
    assert same.redundant == pytest.approx(1.0)
    other = mm.search_sweep(occ, meta, path + np.array([6.0, 0.0, 0.0]), radius=1.5)
    apart = mm.coverage(occ == 0, [a, other])
    assert apart.redundant == 0.0
    assert apart.coverage == pytest.approx(2 * a.sum() / (occ == 0).sum())
    assert not mm.search_sweep(occ, meta, np.zeros((0, 3)), radius=1.5).any()

def test_report_files(tmp_path):
    occ = np.zeros((50, 60), np.int8)
    occ[20:30, 20:25] = 100
    count = np.zeros_like(occ, dtype=np.int16)
    count[:, :30] = 1
    count[:, 25:30] = 2
    png = render_report(tmp_path / "r.png", occ, GridMeta(0.1), count,
                        {"r1": np.array([[0.5, 0.5, 0], [2.0, 3.0, 0]])}, [(4.0, 4.0)],
                        merged=occ)
    import cv2

    img = cv2.imread(str(png))
    assert img is not None and img.shape[1] > 2 * 60 * 3
    j = write_report_json(tmp_path / "r.json", {"a": float("nan"), "b": np.int64(3)})
    assert j.read_text().replace(" ", "").replace("\n", "") == '{"a":null,"b":3}'


def test_summary_and_progress():
    text = summary_table({"state": "success", "reached_by": "r2", "time_to_victim_s": 42.0,
                          "robots": {"r1": {"path_length_m": 3.0, "ate_rmse_m": 0.05}},
                          "merge_errors": {"r2": {"translation_error_m": 0.1,
                                                  "rotation_error_deg": 1.0,
                                                  "method": "hybrid"}}})
    assert "victim reached by r2 at 42.0 s" in text and "r1" in text and "hybrid" in text
    assert "may not repeat" not in text
    assert "2 own map(s)" in summary_table({"state": "timeout", "late_local_inputs": 2})
    assert progress_bar(0.5, 10) == "[#####-----]"
