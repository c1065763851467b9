"""A minimal world + laser + odometry simulator for sar_slam's tests (not the project's sim).

It exists so SLAM can be tested without sar_sim: a rubble field of random rectangles and
discs on a fine grid, a closed collision-free path driven at constant speed, a vectorised
raycaster (first occupied sample along each beam) and wheel odometry corrupted with the
shared motion model (sar_common.motion), exactly as the project's simulator is specified to.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sar_common.grid import GridMeta
from sar_common.motion import (
    OdometryNoise,
    compose,
    inverse,
    odometry_delta,
    sample_odometry_motion,
)
from sar_common.validation import CleanScan, sanitize_scan


@dataclass
class SimRun:
    world: np.ndarray          # bool occupied [row, col]
    meta: GridMeta
    stamps: np.ndarray         # (S,) s
    truth: np.ndarray          # (S, 3) world poses
    odom: np.ndarray           # (S, 3) odometry poses (start at 0)
    ranges: np.ndarray         # (S, B) float32, +inf = no return
    angles: np.ndarray         # (B,)
    range_max: float
    laser_pose: tuple[float, float, float]

    def clean(self, k: int) -> CleanScan:
        return sanitize_scan(self.ranges[k], float(self.angles[0]),
                             float(self.angles[1] - self.angles[0]), 0.05, self.range_max)


def loop_path(size: float, n: int) -> np.ndarray:
    """A closed, smooth figure (rounded, wobbly loop) of n points inside a size x size world."""
    s = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    c = size / 2.0
    rx, ry = 0.32 * size, 0.27 * size
    x = c + rx * np.cos(s) + 0.06 * size * np.cos(3 * s)
    y = c + ry * np.sin(s) + 0.05 * size * np.sin(2 * s)
    return np.stack([x, y], axis=1)


def make_world(rng: np.random.Generator, size: float, resolution: float, density: float,
               path: np.ndarray, clearance: float = 0.7) -> tuple[np.ndarray, GridMeta]:
    """Random rectangles and discs covering about `density` of the area away from the path,
    plus border walls; nothing within `clearance` m of the path."""
    n = int(round(size / resolution))
    world = np.zeros((n, n), dtype=bool)
    yy, xx = (np.mgrid[0:n, 0:n] + 0.5) * resolution
    # Distance of every cell to the path polyline (dense samples are enough here).
    from scipy.spatial import cKDTree
    dense = np.concatenate([np.linspace(path[i], path[(i + 1) % len(path)], 20)
                            for i in range(len(path))])
    d, _ = cKDTree(dense).query(np.stack([xx.ravel(), yy.ravel()], axis=1))
    keep_free = (d < clearance).reshape(n, n)
    target = density * (~keep_free).sum()
    tries = 0
    while world[~keep_free].sum() < target and tries < 5000:
        tries += 1
        cx, cy = rng.uniform(0, size, 2)
        if rng.random() < 0.5:
            w, h = rng.uniform(0.2, 1.2, 2)
            th = rng.uniform(0, math.pi)
            dx, dy = xx - cx, yy - cy
            u = np.abs(math.cos(th) * dx + math.sin(th) * dy)
            v = np.abs(-math.sin(th) * dx + math.cos(th) * dy)
            shape = (u < w / 2) & (v < h / 2)
        else:
            r = rng.uniform(0.1, 0.5)
            shape = (xx - cx) ** 2 + (yy - cy) ** 2 < r * r
        world |= shape & ~keep_free
    b = max(1, int(0.2 / resolution))
    world[:b, :] = world[-b:, :] = True
    world[:, :b] = world[:, -b:] = True
    return world, GridMeta(resolution)


def raycast(world: np.ndarray, meta: GridMeta, pose: np.ndarray, angles: np.ndarray,
            max_range: float) -> np.ndarray:
    """Exact-enough ranges: first occupied sample along each beam (step res/4)."""
    step = meta.resolution / 4.0
    t = np.arange(step, max_range + step, step)
    a = pose[2] + angles
    x = pose[0] + np.cos(a)[:, None] * t[None, :]
    y = pose[1] + np.sin(a)[:, None] * t[None, :]
    row, col = meta.world_to_cell(x, y)
    h, w = world.shape
    inside = (row >= 0) & (row < h) & (col >= 0) & (col < w)
    occ = np.ones(x.shape, dtype=bool)
    occ[inside] = world[row[inside], col[inside]]
    first = np.argmax(occ, axis=1)
    hit = occ[np.arange(len(angles)), first]
    r = np.where(hit, t[first], np.inf)
    r[r > max_range] = np.inf
    return r


def simulate(seed: int = 0, density: float = 0.3, duration: float = 180.0, dt: float = 0.1,
             speed: float = 0.3, size: float = 20.0, resolution: float = 0.05,
             beams: int = 360, fov: float = 2 * math.pi, max_range: float = 6.0,
             range_sigma: float = 0.01, noise: OdometryNoise | None = None,
             laser_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
             t0: float = 0.0) -> SimRun:
    """Drive the loop path for `duration` s and record scans, truth and noisy odometry."""
    rng = np.random.default_rng(seed)
    noise = noise or OdometryNoise()
    path = loop_path(size, 400)
    world, meta = make_world(rng, size, resolution, density, path)
    seg = np.diff(np.vstack([path, path[:1]]), axis=0)
    seglen = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(seglen)])
    total = cum[-1]
    steps = int(round(duration / dt)) + 1
    s = (np.arange(steps) * dt * speed) % total
    i = np.searchsorted(cum, s, side="right") - 1
    f = (s - cum[i]) / seglen[i]
    xy = path[i] + f[:, None] * seg[i]
    heading = np.arctan2(seg[i, 1], seg[i, 0])
    # Smooth the heading so the robot turns continuously.
    ahead = np.roll(xy, -3, axis=0) - xy
    ahead[-3:] = ahead[-4]
    heading = np.unwrap(np.arctan2(ahead[:, 1], ahead[:, 0]))
    truth = np.column_stack([xy, (heading + np.pi) % (2 * np.pi) - np.pi])
    if fov >= 2 * math.pi - 1e-9:
        angles = -math.pi + np.arange(beams) * (2 * math.pi / beams)
    else:
        angles = -fov / 2 + np.arange(beams) * (fov / (beams - 1))
    odom = np.zeros((steps, 3))
    ranges = np.empty((steps, beams), dtype=np.float32)
    lp = np.asarray(laser_pose, dtype=float)
    for k in range(steps):
        if k:
            delta = odometry_delta(truth[k - 1], truth[k])
            odom[k] = sample_odometry_motion(odom[k - 1][None, :], delta, noise, rng)[0]
        sensor = compose(truth[k], lp)
        r = raycast(world, meta, sensor, angles, max_range)
        finite = np.isfinite(r)
        r[finite] += rng.normal(0.0, range_sigma, int(finite.sum()))
        ranges[k] = r
    return SimRun(world, meta, t0 + np.arange(steps) * dt, truth, odom, ranges,
                  angles.astype(np.float32), max_range, laser_pose)


def relative_to_start(poses: np.ndarray) -> np.ndarray:
    """Express poses in the frame of the first one (the SLAM map frame)."""
    inv0 = inverse(poses[0])
    return np.array([compose(inv0, p) for p in poses])


def ate_rmse(est: np.ndarray, gt: np.ndarray, align: bool = True) -> float:
    """Absolute trajectory error RMSE (m) of positions, optionally after the best rigid 2-D
    alignment (Horn/Umeyama without scale, as the TUM benchmark does)."""
    a, b = est[:, :2], gt[:, :2]
    if align:
        ma, mb = a.mean(axis=0), b.mean(axis=0)
        h = (a - ma).T @ (b - mb)
        u, _, vt = np.linalg.svd(h)
        d = np.sign(np.linalg.det(vt.T @ u.T))
        r = vt.T @ np.diag([1.0, d]) @ u.T
        a = (a - ma) @ r.T + mb
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


def map_agreement(occ: np.ndarray, meta: GridMeta, world: np.ndarray, world_meta: GridMeta,
                  start_pose: np.ndarray, tolerance_cells: int = 0) -> tuple[float, int]:
    """Share of observed SLAM cells (free <= 25, occupied >= 65) whose class matches the
    true world at the cell centre (occupied cells may match within `tolerance_cells` world
    cells). Returns (agreement, number of observed cells)."""
    known = (occ >= 0) & ((occ <= 25) | (occ >= 65))
    rows, cols = np.nonzero(known)
    x, y = meta.cell_to_world(rows, cols)
    c, s = math.cos(start_pose[2]), math.sin(start_pose[2])
    wx = start_pose[0] + c * x - s * y
    wy = start_pose[1] + s * x + c * y
    wr, wc = world_meta.world_to_cell(wx, wy)
    h, w = world.shape
    inside = (wr >= 0) & (wr < h) & (wc >= 0) & (wc < w)
    truth = np.ones(wr.shape, dtype=bool)
    if tolerance_cells:
        from scipy.ndimage import binary_dilation
        dil = binary_dilation(world, iterations=tolerance_cells)
    else:
        dil = world
    slam_occ = occ[rows, cols] >= 65
    truth_occ = np.where(slam_occ, dil[wr.clip(0, h - 1), wc.clip(0, w - 1)],
                         world[wr.clip(0, h - 1), wc.clip(0, w - 1)])
    truth[inside] = truth_occ[inside]
    agree = (slam_occ == truth)
    return float(agree.mean()), int(agree.size)
