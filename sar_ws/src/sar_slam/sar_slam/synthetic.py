"""Synthetic SLAM data with ground truth, for sar_slam's tests, benchmark and accuracy sweep.

Not the project's simulator loop: a generator so SLAM can be measured on its own -- a rubble
field (sar_sim.world's obstacle shapes, kept off the path) on a fine grid (or any given map), a
collision-free path (a closed loop, or a clearance-seeking wander through a given map), laser
ranges by ray casting (sar_sim's exact grid caster) with Gaussian range noise, and wheel
odometry corrupted with the shared motion model (sar_common.motion), as the project's
simulator does. Also the evaluation metrics: ATE RMSE (TUM-style rigid alignment) and map
agreement with the true world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sar_common.distance import euclidean_distance
from sar_common.grid import GridMeta
from sar_common.motion import (
    OdometryNoise,
    compose,
    inverse,
    odometry_delta,
    sample_odometry_motion,
)
from sar_common.validation import CleanScan, sanitize_scan
from sar_sim.raycast import GridRaycaster
from sar_sim.world import scatter_obstacles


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
    """Obstacles of 0.2-1.2 m (sar_sim.world.scatter_obstacles) covering about `density` of
    the area away from the path, plus 0.2 m border walls; nothing within `clearance` m of the
    path."""
    import cv2

    n = int(round(size / resolution))
    # Cells within `clearance` of the path: the path drawn as a thick closed polyline.
    corridor = np.zeros((n, n), dtype=np.uint8)
    pts = np.round(np.asarray(path) / resolution - 0.5).astype(np.int32)
    cv2.polylines(corridor, [pts], True, 1, int(round(2 * clearance / resolution)) + 1)
    world = scatter_obstacles((n, n), rng, density, (0.2 / resolution, 1.2 / resolution),
                              keep_free=corridor > 0,
                              border_cells=max(1, int(0.2 / resolution)))
    return world, GridMeta(resolution)


def loop_truth(path: np.ndarray, steps: int, dt: float, speed: float) -> np.ndarray:
    """Poses driving along a closed polyline at constant speed, heading smoothed."""
    seg = np.diff(np.vstack([path, path[:1]]), axis=0)
    seglen = np.hypot(seg[:, 0], seg[:, 1])
    cum = np.concatenate([[0.0], np.cumsum(seglen)])
    s = (np.arange(steps) * dt * speed) % cum[-1]
    i = np.searchsorted(cum, s, side="right") - 1
    f = (s - cum[i]) / seglen[i]
    xy = path[i] + f[:, None] * seg[i]
    ahead = np.roll(xy, -3, axis=0) - xy
    ahead[-3:] = ahead[-4]
    heading = np.arctan2(ahead[:, 1], ahead[:, 0])
    return np.column_stack([xy, heading])


def wander_truth(world: np.ndarray, meta: GridMeta, rng: np.random.Generator, steps: int,
                 dt: float, speed: float = 0.3, clearance: float = 0.3) -> np.ndarray:
    """A collision-free wander through any map: steer toward the heading whose look-ahead
    point has the most clearance (distance transform of the free space); spin in place when
    nothing ahead is clear. Starts in the cell with the most room of a random sample."""
    dist = euclidean_distance(~world) * meta.resolution

    def clear(x, y):
        r, c = meta.world_to_cell(x, y)
        h, w = dist.shape
        ok = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        return np.where(ok, dist[np.clip(r, 0, h - 1), np.clip(c, 0, w - 1)], 0.0)

    cand = np.flatnonzero(dist.ravel() > clearance + 0.3)
    if cand.size == 0:
        raise ValueError("no free space with enough clearance to start a wander")
    pick = rng.choice(cand, size=min(50, cand.size), replace=False)
    r0, c0 = np.unravel_index(pick[np.argmax(dist.ravel()[pick])], dist.shape)
    x, y = meta.cell_to_world(r0, c0)
    pose = np.array([float(x), float(y), rng.uniform(-math.pi, math.pi)])
    out = np.empty((steps, 3))
    offsets = np.linspace(-1.2, 1.2, 13)
    spin = 1.0
    for k in range(steps):
        out[k] = pose
        heads = pose[2] + offsets
        look = np.minimum(clear(pose[0] + 0.4 * np.cos(heads), pose[1] + 0.4 * np.sin(heads)),
                          clear(pose[0] + 0.8 * np.cos(heads), pose[1] + 0.8 * np.sin(heads)))
        score = np.minimum(look, 1.5) - 0.15 * np.abs(offsets) + rng.normal(0, 0.02, 13)
        j = int(np.argmax(score))
        if look[j] > clearance:
            w = float(np.clip(offsets[j] / (4 * dt), -1.0, 1.0))
            v = speed
        else:
            w, v = spin, 0.0
        nx = pose[0] + v * dt * math.cos(pose[2])
        ny = pose[1] + v * dt * math.sin(pose[2])
        if clear(nx, ny) < 0.8 * clearance:
            nx, ny, w = pose[0], pose[1], spin
        elif v > 0 and rng.random() < 0.002:
            spin = -spin  # vary the turning direction now and then
        pose = np.array([nx, ny, (pose[2] + w * dt + math.pi) % (2 * math.pi) - math.pi])
    return out


def _caster(world: np.ndarray, meta: GridMeta, max_range: float):
    """The project's exact grid ray caster (sar_sim.raycast) as cast(pose, angles)."""
    rc = GridRaycaster(world, meta, max_range)

    def cast(pose: np.ndarray, angles: np.ndarray) -> np.ndarray:
        a = pose[2] + angles
        r = rc.cast(np.tile(pose[:2], (a.size, 1)), a)
        r[r > max_range] = np.inf
        return r
    return cast


def simulate(seed: int = 0, density: float = 0.3, duration: float = 180.0, dt: float = 0.1,
             speed: float = 0.3, size: float = 20.0, resolution: float = 0.05,
             beams: int = 360, fov: float = 2 * math.pi, max_range: float = 6.0,
             range_sigma: float = 0.01, noise: OdometryNoise | None = None,
             laser_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
             t0: float = 0.0, world: tuple[np.ndarray, GridMeta] | None = None,
             path: np.ndarray | None = None) -> SimRun:
    """Record scans, truth and noisy odometry for `duration` s: along a loop through a random
    rubble field, or through a given (occupied mask, GridMeta) world -- along `path` (a
    polyline, driven as a closed loop) when given, else wandering."""
    rng = np.random.default_rng(seed)
    noise = noise or OdometryNoise()
    steps = int(round(duration / dt)) + 1
    if world is None:
        path = loop_path(size, 400)
        occupied, meta = make_world(rng, size, resolution, density, path)
        truth = loop_truth(path, steps, dt, speed)
    else:
        occupied, meta = world
        truth = (loop_truth(path, steps, dt, speed) if path is not None
                 else wander_truth(occupied, meta, rng, steps, dt, speed))
    if fov >= 2 * math.pi - 1e-9:
        angles = -math.pi + np.arange(beams) * (2 * math.pi / beams)
    else:
        angles = -fov / 2 + np.arange(beams) * (fov / (beams - 1))
    cast = _caster(occupied, meta, max_range)
    odom = np.zeros((steps, 3))
    ranges = np.empty((steps, beams), dtype=np.float32)
    lp = np.asarray(laser_pose, dtype=float)
    for k in range(steps):
        if k:
            delta = odometry_delta(truth[k - 1], truth[k])
            odom[k] = sample_odometry_motion(odom[k - 1][None, :], delta, noise, rng)[0]
        r = cast(compose(truth[k], lp), angles)
        finite = np.isfinite(r)
        r[finite] += rng.normal(0.0, range_sigma, int(finite.sum()))
        ranges[k] = r
    return SimRun(occupied, meta, t0 + np.arange(steps) * dt, truth, odom, ranges,
                  angles.astype(np.float32), max_range, laser_pose)


def relative_to_start(poses: np.ndarray) -> np.ndarray:
    """Express poses in the frame of the first one (the SLAM map frame)."""
    inv0 = inverse(poses[0])
    return np.array([compose(inv0, p) for p in poses])


def rigid_alignment(est: np.ndarray, gt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Best rigid 2-D transform (R, t) taking estimated positions onto ground truth in the
    least-squares sense (Horn/Umeyama without scale, as the TUM benchmark aligns)."""
    a, b = est[:, :2], gt[:, :2]
    ma, mb = a.mean(axis=0), b.mean(axis=0)
    h = (a - ma).T @ (b - mb)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    r = vt.T @ np.diag([1.0, d]) @ u.T
    return r, mb - r @ ma


def ate_rmse(est: np.ndarray, gt: np.ndarray, align: bool = True) -> float:
    """Absolute trajectory error RMSE (m) of positions, optionally after the best rigid 2-D
    alignment (rigid_alignment)."""
    a, b = est[:, :2], gt[:, :2]
    if align:
        r, t = rigid_alignment(est, gt)
        a = a @ r.T + t
    return float(np.sqrt(np.mean(np.sum((a - b) ** 2, axis=1))))


def map_agreement(occ: np.ndarray, meta: GridMeta, world: np.ndarray, world_meta: GridMeta,
                  start_pose: np.ndarray, tolerance_cells: int = 0,
                  alignment: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[float, int]:
    """Share of observed SLAM cells (free <= 25, occupied >= 65) whose class matches the
    true world at the cell centre (occupied cells may match within `tolerance_cells` world
    cells). The map frame is the estimate's frame: `alignment` (R, t) from rigid_alignment
    of the trajectory takes it onto the ground truth's start frame (as for the ATE; None =
    identity), `start_pose` then into the world. Returns (agreement, observed cells)."""
    known = (occ >= 0) & ((occ <= 25) | (occ >= 65))
    rows, cols = np.nonzero(known)
    x, y = meta.cell_to_world(rows, cols)
    if alignment is not None:
        r, t = alignment
        x, y = r[0, 0] * x + r[0, 1] * y + t[0], r[1, 0] * x + r[1, 1] * y + t[1]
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
