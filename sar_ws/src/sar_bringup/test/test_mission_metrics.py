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
    robot_map[0, 0] = 0                                  # the cell at the robot's start
    meta = GridMeta(0.1, -0.05, -0.05)                  # cell (0, 0) centred on the start
    seen = mm.map_known_in_world(robot_map, meta, np.array([1.0, 2.0, 1.0]), world_meta,
                                 (40, 40))
    assert seen.sum() == 1 and seen[20, 10]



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
