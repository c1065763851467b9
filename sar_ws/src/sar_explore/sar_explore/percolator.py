"""The percolator: probability of finding a victim in the region swept lately (eq. 4.12).

Dissertation 4.1.2, figs. 4.11-4.12:

    P_find = 1 - A_obstacle / (2 v (r_robot + S_max) dt)                      (4.12)

where v is the robot's mean speed over the window dt, r_robot its radius and S_max the
sensing range: 2 v (r_robot + S_max) dt is the area of the band the sensor swept while the
robot moved v dt, and P_find is the free share of that band. When it drops below a threshold
the robot "leaves" the crowded region (4.1.2): it picks its next frontier by information gain
alone, ignoring cost.

Threshold. The dissertation ties the threshold to the critical value of site percolation
on the 2-D square lattice (eq. 4.4, p_c ~ 0.59; 0.592746, Newman & Ziff 2000): a region whose
free share p is below p_c almost surely holds no large connected free cluster (the
subcritical phase, eq. 4.1, fig. 4.3), so pushing on into it is unlikely to lead far
(`percolation_threshold("site4")`). The default is "site8", 1 - 0.592746 = 0.407254 (the
matching lattice: free cells that connect through corners, as the planner moves).

What counts as obstacle area (`band_unknown`). Eq. 4.12's A_obstacle is the obstacle area
inside the swept band and its denominator the whole band, 2 v (r_robot + S_max) dt
(fig. 4.12). The map gives each cell an occupancy probability p (eq. 4.7; 4.1.2: "we have
focused on occupancy probability"), and a cell never observed keeps the prior p = 0.5
(fig. 4.8). "prior" is that reading: A_obstacle = sum of p over the band (occupied ~1, free
~0, unknown 0.5: the expected obstacle area given the map), divided by the whole band.
A laser maps an obstacle's surface, never its inside: in laser-mapped rubble the band's known
cells are mostly free rays and a thin rim of hits, and most of the obstacle area stays
unknown (56-71 % of the band at densities 0.5-0.7, 15 m worlds). The default "exclude"
leaves unknown cells out of numerator and denominator -- the free share of the *observed*
band cells, which is 0.81-0.86 at densities 0.5-0.7 where the true free share of the band is
0.33-0.60 (closed-loop missions, docs/results/bench_team/pfind_fix/README.md), so it never
falls under either p_c in rubble and the percolator explores as the "utility" strategy
(P_find fired once in 96 bench missions). "prior" with "site4" (the dissertation's eqs. 4.12
and 4.4) reads 0.60-0.66 there and fires, but the leaving it triggers (U_I alone) measured
slower on those worlds (same README), which is why it is not the default. "obstacle" counts
every unknown band cell as obstacle (0.24-0.38 there: fires almost everywhere); "free"
counts only mapped occupied cells.

Area. The band is rasterised as the union of rectangles of half-width r_robot + S_max along
the segments of the path in the window (no end caps, as in fig. 4.12), and its own cell area
is the denominator: for straight motion it equals 2 v (r_robot + S_max) dt exactly; on a bent
path it does not count the overlap twice.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np

from sar_common.grid import GridMeta, trinary

# Site percolation thresholds of the square lattice (Newman & Ziff 2000, eq. 4.4).
P_C_SITE_4 = 0.592746
P_C_SITE_8 = 1.0 - P_C_SITE_4  # 0.407254, the matching (8-neighbour) lattice
BAND_UNKNOWN = ("prior", "exclude", "obstacle", "free")
UNKNOWN_PRIOR = 0.5  # occupancy prior of a cell never observed (fig. 4.8)


class PercolatorError(ValueError):
    """Bad configuration or input for the percolator."""


def percolation_threshold(lattice: str) -> float:
    """p_c for "site4" (4-neighbour moves) or "site8" (8-neighbour moves)."""
    if lattice == "site4":
        return P_C_SITE_4
    if lattice == "site8":
        return P_C_SITE_8
    raise PercolatorError(f"lattice must be 'site4' or 'site8', got {lattice!r}")


@dataclass(frozen=True)
class PercolatorConfig:
    """Attributes:
        window_s: dt of eq. 4.12 (s), > 0.
        robot_radius: r_robot (m).
        sensing_range: S_max (m), > 0.
        threshold: P_find below which the robot leaves; NaN = p_c of `lattice`.
        lattice: "site8" (default) or "site4" (eq. 4.4), see module docstring.
        band_unknown: A_obstacle of eq. 4.12: "exclude" (default: unknown cells left out of
            the band), "prior" (the dissertation's reading: the band's summed occupancy
            probability, unknown cells at the prior 0.5, over the whole band), "obstacle" or
            "free" (module docstring).
        min_travel_m: below this path length in the window P_find is undefined (NaN) -- the
            robot stood still or only turned, so nothing was swept.
        segment_m: the path is cut into chords at least this long (m) before the band is
            rasterised (speed; a straight path is unaffected).
        free_below, occupied_from: occupancy thresholds (sar_common.grid.trinary).
    """

    window_s: float = 5.0
    robot_radius: float = 0.2
    sensing_range: float = 6.0
    threshold: float = float("nan")
    lattice: str = "site8"
    band_unknown: str = "exclude"
    min_travel_m: float = 0.3
    segment_m: float = 0.5
    free_below: int = 25
    occupied_from: int = 65

    def __post_init__(self) -> None:
        if not (np.isfinite(self.window_s) and self.window_s > 0):
            raise PercolatorError(f"window_s must be > 0, got {self.window_s}")
        if not (np.isfinite(self.sensing_range) and self.sensing_range > 0):
            raise PercolatorError(f"sensing_range must be > 0, got {self.sensing_range}")
        if not (np.isfinite(self.robot_radius) and self.robot_radius >= 0):
            raise PercolatorError(f"robot_radius must be >= 0, got {self.robot_radius}")
        percolation_threshold(self.lattice)
        if self.band_unknown not in BAND_UNKNOWN:
            raise PercolatorError(f"band_unknown must be one of {BAND_UNKNOWN}, got "
                                  f"{self.band_unknown!r}")
        if np.isfinite(self.threshold) and not 0.0 <= self.threshold <= 1.0:
            raise PercolatorError(f"threshold must be in [0, 1] or NaN, got {self.threshold}")

    @property
    def effective_threshold(self) -> float:
        """The configured threshold, or p_c of the lattice when it is NaN."""
        if np.isfinite(self.threshold):
            return float(self.threshold)
        return percolation_threshold(self.lattice)


def swept_band_mask(path_xy: np.ndarray, half_width: float, meta: GridMeta,
                    shape: tuple[int, int]) -> np.ndarray:
    """Cells whose centres lie in the union of rectangles of half-width `half_width` (m)
    around each segment of `path_xy` ((K, 2), m). Zero-length segments add nothing."""
    mask = np.zeros(shape, dtype=bool)
    path_xy = np.asarray(path_xy, dtype=float)
    h, w = shape
    for a, b in zip(path_xy[:-1], path_xy[1:], strict=True):
        seg = b - a
        length = float(np.hypot(*seg))
        if length < 1e-9:
            continue
        u = seg / length
        # Cells to test: the rectangle's own bounding box (its corners a, b +- half_width *
        # normal) grown by a cell for rounding, within the segment's box padded by
        # half_width -- for the short segments of a 6 m band a small part of that box.
        normal = np.array([-u[1], u[0]]) * half_width
        corners = np.stack([a + normal, a - normal, b + normal, b - normal])
        margin = meta.resolution
        lo = np.maximum(corners.min(axis=0) - margin, np.minimum(a, b) - half_width)
        hi = np.minimum(corners.max(axis=0) + margin, np.maximum(a, b) + half_width)
        r0, c0 = meta.world_to_cell(lo[0], lo[1])
        r1, c1 = meta.world_to_cell(hi[0], hi[1])
        r0, r1 = max(0, int(r0)), min(h - 1, int(r1))
        c0, c1 = max(0, int(c0)), min(w - 1, int(c1))
        if r0 > r1 or c0 > c1:
            continue
        rr, cc = np.mgrid[r0:r1 + 1, c0:c1 + 1]
        x, y = meta.cell_to_world(rr, cc)
        dx, dy = x - a[0], y - a[1]
        along = dx * u[0] + dy * u[1]
        across = np.abs(-dx * u[1] + dy * u[0])
        inside = (along >= 0) & (along <= length) & (across <= half_width)
        mask[r0:r1 + 1, c0:c1 + 1] |= inside
    return mask


def decimate_path(path_xy: np.ndarray, spacing: float) -> np.ndarray:
    """Keep the first point, then each point at least `spacing` (m) from the last kept one,
    and the last point: a straight path is unchanged, a bent one becomes its chords."""
    if len(path_xy) <= 2 or spacing <= 0:
        return path_xy
    keep = [0]
    for i in range(1, len(path_xy) - 1):
        if np.hypot(*(path_xy[i] - path_xy[keep[-1]])) >= spacing:
            keep.append(i)
    keep.append(len(path_xy) - 1)
    return path_xy[keep]


def p_find(occ: np.ndarray, meta: GridMeta, path_xy: np.ndarray, cfg: PercolatorConfig
           ) -> float:
    """Eq. 4.12 over the band swept along `path_xy` (the poses of the last dt, oldest first).

    Returns:
        P_find in [0, 1], or NaN when the path is shorter than `cfg.min_travel_m`, the band
        misses the grid entirely, or (band_unknown "exclude") no band cell is known.
    """
    path_xy = np.asarray(path_xy, dtype=float)
    if path_xy.ndim != 2 or path_xy.shape[0] < 2 or path_xy.shape[1] != 2:
        return float("nan")
    travel = float(np.hypot(*np.diff(path_xy, axis=0).T).sum())
    if not np.isfinite(travel) or travel < cfg.min_travel_m:
        return float("nan")
    occ = np.asarray(occ)
    band = swept_band_mask(decimate_path(path_xy, cfg.segment_m),
                           cfg.robot_radius + cfg.sensing_range, meta, occ.shape)
    n_band = int(band.sum())
    if n_band == 0:
        return float("nan")
    if cfg.band_unknown == "prior":
        # Eq. 4.12 with A_obstacle the expected obstacle area: each band cell counts its
        # occupancy probability (eq. 4.7), a never-observed cell the prior 0.5; the
        # denominator is the whole band, 2 v (r_robot + S_max) dt.
        cells = occ[band].astype(float)
        p_occ = np.where(cells < 0, UNKNOWN_PRIOR, np.clip(cells, 0.0, 100.0) / 100.0)
        return float(np.clip(1.0 - p_occ.sum() / n_band, 0.0, 1.0))
    tri = trinary(occ, cfg.free_below, cfg.occupied_from)[band]
    if cfg.band_unknown == "exclude":
        n_band = int((tri >= 0).sum())  # the observed part of the band
        if n_band == 0:
            return float("nan")
        obstacle = tri == 100
    elif cfg.band_unknown == "obstacle":
        obstacle = (tri == 100) | (tri < 0)
    else:
        obstacle = tri == 100
    return float(np.clip(1.0 - obstacle.sum() / n_band, 0.0, 1.0))


class Percolator:
    """Keeps the poses of the last `window_s` seconds and evaluates eq. 4.12 on demand.

    Time is passed in (sim seconds); nothing reads a clock.
    """

    def __init__(self, cfg: PercolatorConfig) -> None:
        self.cfg = cfg
        self._history: deque[tuple[float, float, float]] = deque()

    def reset(self) -> None:
        self._history.clear()

    def add_pose(self, t: float, x: float, y: float) -> None:
        """Record the robot position (m) at time t (s); older than the window is dropped.
        A time that goes backwards (a replayed or reset clock) restarts the window."""
        if self._history and t < self._history[-1][0]:
            self._history.clear()
        self._history.append((float(t), float(x), float(y)))
        # Keep one pose at or before t - window so the window is fully covered.
        while len(self._history) >= 2 and self._history[1][0] <= t - self.cfg.window_s:
            self._history.popleft()

    @property
    def window_full(self) -> bool:
        """Whether the recorded poses cover the whole window."""
        return (len(self._history) >= 2 and
                self._history[-1][0] - self._history[0][0] >= self.cfg.window_s - 1e-9)

    def path(self) -> np.ndarray:
        """(K, 2) positions in the window, oldest first."""
        if not self._history:
            return np.zeros((0, 2))
        return np.array([(x, y) for _, x, y in self._history])

    def evaluate(self, occ: np.ndarray, meta: GridMeta) -> float:
        """P_find of the current window (NaN until the window is full or if nothing swept)."""
        if not self.window_full:
            return float("nan")
        return p_find(occ, meta, self.path(), self.cfg)
