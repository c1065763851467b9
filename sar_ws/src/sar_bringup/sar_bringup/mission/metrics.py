"""Mission figures measured against ground truth (evaluation only; no robot sees these).

Everything here is plain numpy on arrays the mission monitor collects: trajectories as (N, 3)
arrays of (x, y, theta), grids in the project's convention (see ``sar_common.grid``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from sar_common.grid import GridMeta
from sar_common.motion import compose, inverse, wrap_angle


def path_length(trajectory: np.ndarray) -> float:
    """Length (m) of a polyline of poses (N, >=2)."""
    traj = np.asarray(trajectory, dtype=float)
    if len(traj) < 2:
        return 0.0
    return float(np.hypot(*np.diff(traj[:, :2], axis=0).T).sum())


def in_start_frame(world_poses: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Express world-frame poses in the frame of a robot's start pose (its rK/map frame)."""
    inv = inverse(np.asarray(start, dtype=float))
    return np.array([compose(inv, p) for p in np.asarray(world_poses, dtype=float)])


def absolute_trajectory_error(estimate: np.ndarray, truth: np.ndarray) -> float:
    """RMSE (m) of position differences between time-matched pose arrays in the same frame."""
    est, gt = np.asarray(estimate, dtype=float), np.asarray(truth, dtype=float)
    if len(est) == 0 or est.shape != gt.shape:
        return float("nan")
    return float(np.sqrt(np.mean(np.sum((est[:, :2] - gt[:, :2]) ** 2, axis=1))))


def true_relative_pose(start_ref: np.ndarray, start_k: np.ndarray) -> np.ndarray:
    """The pose of robot K's map frame in the reference robot's map frame (= the transform
    a correct merge must find: p_ref = R(theta) p_K + (x, y))."""
    return compose(inverse(np.asarray(start_ref, dtype=float)), np.asarray(start_k, dtype=float))


def transform_error(estimate: tuple[float, float, float],
                    truth: np.ndarray) -> tuple[float, float]:
    """(translation error m, absolute rotation error rad) of an estimated (x, y, theta)."""
    dt = float(np.hypot(estimate[0] - truth[0], estimate[1] - truth[1]))
    return dt, float(abs(wrap_angle(estimate[2] - truth[2])))


def map_known_in_world(occ: np.ndarray, meta: GridMeta, start: np.ndarray,
                       world_meta: GridMeta, world_shape: tuple[int, int]) -> np.ndarray:
    """Boolean mask over the world grid of cells a robot's map has observed.

    The robot's map is in its own frame (origin at its true start pose): a world cell is
    observed when its centre, carried into that frame with the start pose, lies in a known
    cell of the map, so the marked area is the known area whatever the two grids'
    resolutions and rotation. Carrying the map's cell centres into the world instead, as
    before session 20, left cells between them unmarked wherever the frames are rotated
    against each other or the world grid is finer (17 % of a fully known disc at 45
    degrees), and on a coarser world grid (the generated worlds' 0.1 m against SLAM's
    0.05 m) marked a cell when any of the map cells in it was known; for unrotated grids of
    one resolution both mark the same cells (`docs/results/bench_team/coverage_metric/`).
    """
    known = np.asarray(occ) >= 0
    seen = np.zeros(world_shape, dtype=bool)
    rows, cols = np.flatnonzero(known.any(axis=1)), np.flatnonzero(known.any(axis=0))
    if rows.size == 0:
        return seen
    c, s = np.cos(start[2]), np.sin(start[2])
    # the world cells worth testing: the box of the known cells' corners in the world
    x0, y0 = meta.cell_to_world(rows[0], cols[0])
    x1, y1 = meta.cell_to_world(rows[-1], cols[-1])
    h = 0.5 * meta.resolution
    fx = np.array([x0 - h, x1 + h, x0 - h, x1 + h])
    fy = np.array([y0 - h, y0 - h, y1 + h, y1 + h])
    wr, wc = world_meta.world_to_cell(start[0] + c * fx - s * fy, start[1] + s * fx + c * fy)
    r0, r1 = max(int(wr.min()), 0), min(int(wr.max()) + 1, world_shape[0])
    c0, c1 = max(int(wc.min()), 0), min(int(wc.max()) + 1, world_shape[1])
    if r0 >= r1 or c0 >= c1:
        return seen
    gr, gc = np.mgrid[r0:r1, c0:c1]
    wx, wy = world_meta.cell_to_world(gr, gc)
    dx, dy = wx - start[0], wy - start[1]
    mr, mc = meta.world_to_cell(c * dx + s * dy, -s * dx + c * dy)
    ok = (mr >= 0) & (mr < known.shape[0]) & (mc >= 0) & (mc < known.shape[1])
    box = np.zeros(gr.shape, dtype=bool)
    box[ok] = known[mr[ok], mc[ok]]
    seen[r0:r1, c0:c1] = box
    return seen


@dataclass
class Coverage:
    coverage: float            # share of the world's free area seen by any robot
    redundant: float           # share of the covered free cells seen by more than one robot
    seen_count: np.ndarray     # per world cell, how many robots saw it


def coverage(world_free: np.ndarray, seen_masks: list[np.ndarray]) -> Coverage:
    """Coverage of the free area and redundant coverage (dissertation fig. 5.6 colours).

    Redundant coverage is the share of the team's covered free cells that more than one
    robot has seen (0 for one robot, 1 when every robot saw everything seen): how much of the
    team's work was done twice, independent of how much of the world was explored."""
    free = np.asarray(world_free, dtype=bool)
    count = np.zeros(free.shape, dtype=np.int16)
    for m in seen_masks:
        count += m.astype(np.int16)
    n_free = max(int(free.sum()), 1)
    n_seen = int(((count > 0) & free).sum())
    return Coverage(n_seen / n_free, float(((count > 1) & free).sum() / max(n_seen, 1)), count)


def search_sweep(world_occ: np.ndarray, world_meta: GridMeta, path_xy: np.ndarray,
                 radius: float, spacing: float = 0.25) -> np.ndarray:
    """Boolean mask over the world grid of the free cells a victim sensor of `radius` (m)
    swept along a robot's true path (N, >=2) in the world frame: around each pose the part of
    the disc in line of sight on the true world (`search_coverage.visible_polygon`, the rule
    the explorer applies to a team mate's position), with poses taken every `spacing` m of
    travel (the first and the last always). What the laser maps, a sensor of shorter range
    has not necessarily searched: this is the search the mission actually did."""
    from sar_explore.search_coverage import visible_polygon

    occ = np.asarray(world_occ)
    swept = np.zeros(occ.shape, dtype=np.uint8)
    pts = np.asarray(path_xy, dtype=float).reshape(len(path_xy), -1)[:, :2] \
        if len(path_xy) else np.zeros((0, 2))
    last = None
    for k, (x, y) in enumerate(pts):
        if last is not None and k < len(pts) - 1 and math.hypot(x - last[0],
                                                                y - last[1]) < spacing:
            continue
        last = (x, y)
        poly = visible_polygon(occ, world_meta, (x, y), radius, free_below=1)
        if poly is None:
            continue
        rows, cols = world_meta.world_to_cell(poly[:, 0], poly[:, 1])
        cv2.fillPoly(swept, [np.stack([cols, rows], axis=1).astype(np.int32).reshape(-1, 1, 2)],
                     1)
    return (swept > 0) & (occ == 0)
