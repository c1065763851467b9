"""Synthetic map pairs with known transforms, for tests and ``./sar bench merge``.

Two kinds of maps are cut from a ground-truth world (a generated rubble field or a real
map_server map):

* ``full``: every cell of the robot's explored window copied from the world (what a perfect
  mapper would produce);
* ``slam``: an occupancy grid built the way a robot builds it: range beams cast from
  viewpoints in the reachable free space of the window, corrupted by uniform range noise of
  the robot's *noise bound* (fraction of the range, dissertation 5.5), accumulated in log-odds
  (eq. 3.5): cells before the measured range get free evidence, the cell at it occupied
  evidence. Obstacle interiors stay unknown; noisy robots draw thick, ragged walls.

Each map lives in its own frame: the frame is placed in the world with a random pose, so the
pair differs by an arbitrary rotation and translation. Overlap is set by the offset of the two
explored windows (share of each window covered by the other) and reported as measured.

``random_world`` is a rubble field of the simulator's obstacle shapes
(``sar_sim.world.scatter_obstacles``) at a target obstacle density.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sar_common.grid import GridMeta
from sar_common.motion import compose, inverse
from sar_sim.world import scatter_obstacles


def random_world(size: int, density: float, rng: np.random.Generator,
                 min_obstacle: int = 3, max_obstacle: int = 18, border: bool = True
                 ) -> np.ndarray:
    """A rubble field: int8 grid (0 free, 100 occupied) with about ``density`` occupied.

    Args:
        size: cells per side.
        density: target share of occupied cells, 0..0.95.
        rng: seeded generator.
        min_obstacle, max_obstacle: obstacle extent range [cells].
        border: surround the world with a wall.

    Raises:
        ValueError: density outside [0, 0.95] or size < 16.
    """
    if not 0.0 <= density <= 0.95:
        raise ValueError(f"density must be in [0, 0.95], got {density}")
    if size < 16:
        raise ValueError(f"size must be >= 16, got {size}")
    occupied = scatter_obstacles((size, size), rng, density, (min_obstacle, max_obstacle),
                                 border_cells=1 if border else 0)
    return (occupied.astype(np.int8) * 100).astype(np.int8)


@dataclass(frozen=True)
class MapPair:
    """Two robot maps and the truth.

    Attributes:
        occ_a, meta_a, occ_b, meta_b: the maps (grid convention) and their frames.
        truth: (x, y, theta) with p_A = R(theta) p_B + (x, y) [m, rad].
        overlap: measured share of the smaller map's known cells also known in the other.
        centre_b: centroid (m, B's frame) of B's known cells, where errors are evaluated.
    """

    occ_a: np.ndarray
    meta_a: GridMeta
    occ_b: np.ndarray
    meta_b: GridMeta
    truth: tuple[float, float, float]
    overlap: float
    centre_b: tuple[float, float]


def _window_offsets(overlap: float, rng: np.random.Generator) -> tuple[float, float]:
    """Fractional offsets (fx, fy) of two equal squares whose overlap is ``overlap``
    ((1 - fx)(1 - fy) = overlap); overlap <= 0 gives disjoint windows."""
    if overlap <= 0:
        return 1.1, float(rng.uniform(-0.5, 0.5))
    fx = float(rng.uniform(0.0, 1.0 - overlap))
    fy = 1.0 - overlap / (1.0 - fx)
    sx, sy = rng.choice([-1.0, 1.0], 2)
    if rng.random() < 0.5:
        fx, fy = fy, fx
    return sx * fx, sy * fy


def _frame_grid(window_cells: float, res: float, rng: np.random.Generator
                ) -> tuple[GridMeta, tuple[int, int]]:
    """A robot's grid: big enough for its window in any rotation, origin jittered."""
    side = int(np.ceil(window_cells * np.sqrt(2.0))) + 8
    jitter = rng.uniform(-0.2, 0.2, 2) * side * res
    ox, oy = -0.5 * side * res + jitter[0], -0.5 * side * res + jitter[1]
    return GridMeta(res, float(ox), float(oy), 0.0, ""), (side, side)


def _cells_world_xy(meta: GridMeta, shape: tuple[int, int], pose: np.ndarray):
    rows, cols = np.indices(shape)
    fx, fy = meta.cell_to_world(rows, cols)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    return pose[0] + c * fx - s * fy, pose[1] + s * fx + c * fy


def _lookup(world: np.ndarray, world_meta: GridMeta, wx, wy) -> np.ndarray:
    r, c = world_meta.world_to_cell(wx, wy)
    inside = (r >= 0) & (r < world.shape[0]) & (c >= 0) & (c < world.shape[1])
    out = np.full(np.shape(wx), -1, np.int8)
    out[inside] = world[r[inside], c[inside]]
    return out


def full_map(world: np.ndarray, world_meta: GridMeta, window: tuple[float, float, float, float],
             pose: np.ndarray, meta: GridMeta, shape: tuple[int, int]) -> np.ndarray:
    """The world as seen through ``window`` (x0, y0, x1, y1 in world metres), in a grid of
    ``meta``/``shape`` whose frame sits at ``pose`` in the world (nearest-cell sampling)."""
    wx, wy = _cells_world_xy(meta, shape, pose)
    occ = _lookup(world, world_meta, wx, wy)
    x0, y0, x1, y1 = window
    occ[(wx < x0) | (wx >= x1) | (wy < y0) | (wy >= y1)] = -1
    return occ


def slam_map(world: np.ndarray, world_meta: GridMeta,
             window: tuple[float, float, float, float], pose: np.ndarray, meta: GridMeta,
             shape: tuple[int, int], noise_bound: float, rng: np.random.Generator,
             n_views: int = 80, n_beams: int = 180, max_range: float = 6.0,
             l_occ: float = 2.0, l_free: float = -1.4, reachable_only: bool = False
             ) -> np.ndarray:
    """A map built from noisy range beams (see module docstring).

    Args:
        world, world_meta: ground truth (occupied >= 65; unknown cells block nothing).
        window: explored region (x0, y0, x1, y1) [m, world]; viewpoints and cells outside are
            not used.
        pose: the map frame's pose in the world (x, y, theta).
        meta, shape: the output grid.
        noise_bound: uniform relative range noise, r' = r (1 + U(-nb, nb)).
        rng: seeded generator.
        n_views, n_beams: viewpoints and beams per viewpoint.
        max_range: sensor range [m].
        l_occ, l_free: log-odds increments per viewpoint; each viewpoint stands for the many
            scans a robot takes while passing, hence larger than a single scan's.
        reachable_only: draw viewpoints only from the window's largest connected free region.
    """
    res_w = world_meta.resolution
    x0, y0, x1, y1 = window
    r0, c0 = world_meta.world_to_cell(x0, y0)
    r1, c1 = world_meta.world_to_cell(x1, y1)
    r0, c0 = max(int(r0), 0), max(int(c0), 0)
    r1, c1 = min(int(r1), world.shape[0]), min(int(c1), world.shape[1])
    free = (world >= 0) & (world < 65)
    sub = free[r0:r1, c0:c1].astype(np.uint8)
    occ_out = np.full(shape, -1, np.int8)
    if sub.sum() == 0:
        return occ_out
    if reachable_only:
        # viewpoints in the largest connected free region of the window
        n, lab, stats, _ = cv2.connectedComponentsWithStats(sub, connectivity=4)
        big = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA])) if n > 1 else 0
        vr, vc = np.nonzero(lab == big)
    else:
        # any free cell: in dense rubble the largest free region is tiny, and the benchmark
        # is about merging, not about whether a robot could have got there
        vr, vc = np.nonzero(sub)
    pick = rng.choice(vr.size, size=min(n_views, vr.size), replace=False)
    vx, vy = world_meta.cell_to_world(vr[pick] + r0, vc[pick] + c0)
    step = 0.5 * res_w
    s = np.arange(1, int(max_range / step) + 1) * step                     # (S,)
    ang = rng.uniform(0, 2 * np.pi) + np.linspace(0, 2 * np.pi, n_beams, endpoint=False)
    dx, dy = np.cos(ang), np.sin(ang)
    px = vx[:, None, None] + dx[None, :, None] * s[None, None, :]          # (V, B, S)
    py = vy[:, None, None] + dy[None, :, None] * s[None, None, :]
    hit = _lookup(world, world_meta, px, py) >= 65
    any_hit = hit.any(axis=2)
    first = np.where(any_hit, hit.argmax(axis=2), s.size - 1)
    rng_true = s[first]
    noisy = rng_true * (1.0 + rng.uniform(-noise_bound, noise_bound, rng_true.shape))
    noisy = np.clip(noisy, step, max_range)
    # free evidence before the measured range, occupied evidence at it (hits only)
    before = s[None, None, :] < (noisy[..., None] - 0.5 * res_w)
    logodds = np.zeros(shape, np.float32)
    inv = inverse(pose)

    def add(xs, ys, value):
        c, sn = np.cos(inv[2]), np.sin(inv[2])
        fx = inv[0] + c * xs - sn * ys
        fy = inv[1] + sn * xs + c * ys
        inwin = (xs >= x0) & (xs < x1) & (ys >= y0) & (ys < y1)
        r, cc = meta.world_to_cell(fx, fy)
        ok = inwin & (r >= 0) & (r < shape[0]) & (cc >= 0) & (cc < shape[1])
        idx = np.unique(r[ok] * shape[1] + cc[ok])  # one update per cell per beam batch
        np.add.at(logodds.ravel(), idx, value)
        return idx

    touched = []
    for v in range(px.shape[0]):  # per viewpoint: one update per cell and scan (eq. 3.5)
        touched.append(add(px[v][before[v]], py[v][before[v]], l_free))
        hx = vx[v] + dx * noisy[v]
        hy = vy[v] + dy * noisy[v]
        touched.append(add(hx[any_hit[v]], hy[any_hit[v]], l_occ - l_free))
    seen = np.zeros(shape[0] * shape[1], bool)
    for t in touched:
        seen[t] = True
    p = 1.0 / (1.0 + np.exp(-np.clip(logodds.ravel(), -30.0, 30.0)))
    out = np.rint(p * 100).astype(np.int8)
    out[~seen] = -1
    return out.reshape(shape)


def make_pair(world: np.ndarray, world_meta: GridMeta, window_cells: int, overlap: float,
              rng: np.random.Generator, kind: str = "full", noise_a: float = 0.02,
              noise_b: float = 0.02, rotate: bool = True, slam_kwargs: dict | None = None
              ) -> MapPair:
    """Cut two overlapping robot maps with random frames from a world.

    Args:
        world, world_meta: ground truth.
        window_cells: side of each robot's explored square [world cells].
        overlap: nominal share of each window covered by the other (0 = disjoint).
        rng: seeded generator.
        kind: "full" or "slam".
        noise_a, noise_b: noise bounds of the two robots (``slam`` only).
        rotate: random frame orientations (else both frames axis-aligned with the world).
        slam_kwargs: extra arguments of :func:`slam_map`.

    Raises:
        ValueError: the world is too small for the windows, or a bad kind.
    """
    if kind not in ("full", "slam"):
        raise ValueError(f"kind must be 'full' or 'slam', got {kind!r}")
    res = world_meta.resolution
    L = window_cells * res
    wx0, wy0 = world_meta.origin_x, world_meta.origin_y
    W, Hh = world.shape[1] * res, world.shape[0] * res
    for _ in range(50):  # rectangular worlds: redraw until the windows fit
        fx, fy = _window_offsets(overlap, rng)
        span_x, span_y = L * (1 + abs(fx)), L * (1 + abs(fy))
        if span_x <= W and span_y <= Hh:
            break
    else:
        raise ValueError(f"world {W:.1f} x {Hh:.1f} m too small for windows of {L:.1f} m at "
                         f"overlap {overlap}")
    bx = wx0 + rng.uniform(0, W - span_x)
    by = wy0 + rng.uniform(0, Hh - span_y)
    ax0 = bx + (0 if fx >= 0 else -fx * L)
    ay0 = by + (0 if fy >= 0 else -fy * L)
    win_a = (ax0, ay0, ax0 + L, ay0 + L)
    win_b = (ax0 + fx * L, ay0 + fy * L, ax0 + fx * L + L, ay0 + fy * L + L)
    maps = []
    for win, nb in ((win_a, noise_a), (win_b, noise_b)):
        cx, cy = 0.5 * (win[0] + win[2]), 0.5 * (win[1] + win[3])
        th = float(rng.uniform(-np.pi, np.pi)) if rotate else 0.0
        pose = np.array([cx + rng.uniform(-0.2, 0.2) * L, cy + rng.uniform(-0.2, 0.2) * L, th])
        meta, shape = _frame_grid(window_cells, res, rng)
        if kind == "full":
            occ = full_map(world, world_meta, win, pose, meta, shape)
        else:
            occ = slam_map(world, world_meta, win, pose, meta, shape, nb, rng,
                           **(slam_kwargs or {}))
        maps.append((occ, meta, pose))
    (oa, ma, pa), (ob, mb, pb) = maps
    truth = compose(inverse(pa), pb)
    # measured overlap: B's known cells mapped into A
    rows, cols = np.nonzero(ob >= 0)
    bx_, by_ = mb.cell_to_world(rows, cols)
    c, s = np.cos(truth[2]), np.sin(truth[2])
    ax_, ay_ = truth[0] + c * bx_ - s * by_, truth[1] + s * bx_ + c * by_
    r, cc = ma.world_to_cell(ax_, ay_)
    ok = (r >= 0) & (r < oa.shape[0]) & (cc >= 0) & (cc < oa.shape[1])
    both = int((oa[r[ok], cc[ok]] >= 0).sum())
    smaller = max(1, min(int((oa >= 0).sum()), rows.size))
    centre = (float(bx_.mean()), float(by_.mean())) if rows.size else (0.0, 0.0)
    return MapPair(oa, ma, ob, mb, (float(truth[0]), float(truth[1]), float(truth[2])),
                   both / smaller, centre)


def pose_error(est: tuple[float, float, float], truth: tuple[float, float, float],
               at: tuple[float, float]) -> tuple[float, float]:
    """(translation error [m] at point ``at`` of B's frame, rotation error [rad])."""
    pe = compose(np.asarray(est, float), np.array([at[0], at[1], 0.0]))
    pt = compose(np.asarray(truth, float), np.array([at[0], at[1], 0.0]))
    dth = abs(float((est[2] - truth[2] + np.pi) % (2 * np.pi) - np.pi))
    return float(np.hypot(pe[0] - pt[0], pe[1] - pt[1])), dth


def demo_pair(seed: int, density: float = 0.4, overlap: float = 0.6, kind: str = "full",
              size: int = 260, window: int = 130, noise_a: float = 0.02,
              noise_b: float = 0.02, resolution: float = 0.1) -> MapPair:
    """A pair from a fresh random world (``size`` cells, 0.1 m cells) in one call."""
    rng = np.random.default_rng(seed)
    world = random_world(size, density, rng)
    return make_pair(world, GridMeta(resolution), window, overlap, rng, kind=kind,
                     noise_a=noise_a, noise_b=noise_b)


def is_correct(est: tuple[float, float, float], pair: MapPair, cells: float = 3.0,
               degrees: float = 2.0) -> bool:
    """The benchmark's success test: translation error (at B's centre) below ``cells`` cells
    of A and rotation error below ``degrees``."""
    te, re = pose_error(est, pair.truth, pair.centre_b)
    return te < cells * pair.meta_a.resolution and re < np.deg2rad(degrees)
