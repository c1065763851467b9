"""Rao-Blackwellized particle-filter SLAM (dissertation algorithm 3.2.1, with GMapping's
improved proposal and adaptive resampling as the default variant).

Each particle is {x^i, m^i, w^i} (eq. 3.1 plus its own map). One filter update, run when the
robot has travelled `linear_update` metres, turned `angular_update` radians or `temporal_update`
seconds have passed since the last one (GMapping's update gating):

1. Motion model (line 1): sample x_t^i from the odometry motion model, algorithm 3.3.1
   (sar_common.motion.sample_odometry_motion) with the odometry delta since the last update.
2. Proposal "scan_match" (Grisetti et al. 2007): refine each sample by hill climbing on the
   particle's likelihood field, then draw the pose from a narrow Gaussian around the match;
   a match whose score is too poor keeps the odometry sample. Proposal "odometry" is the
   dissertation's plain variant (motion sample only).
3. Measurement model (line 2): w^i <- w^i * p(z_t | x_t^i, m_{t-1}^i)^gain, in log space
   (measurement_model; `likelihood_gain` < 1 tempers the product over correlated beams).
4. Map update (line 3): eqs. 3.14/3.15 into the particle's tiled grid (copy-on-write tiles).
5. Resampling (lines 5-6): low-variance, only when N_eff < threshold * N.

Between updates every scan still gets a pose: the best particle's pose at the last update
composed with the odometry since. Trajectories are kept in a parent-pointer tree so the best
particle's whole corrected path can be written for every input scan at the end.

Poses are (x, y, theta) in metres/radians in the map frame, whose origin is the pose at the
first scan. Stamps are seconds (float) in any epoch (sim time or Unix time).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from sar_common.grid import GridMeta
from sar_common.motion import (
    OdometryNoise,
    compose,
    inverse,
    odometry_delta,
    sample_odometry_motion,
    wrap_angle,
)
from sar_common.validation import CleanScan
from sar_slam.inverse_sensor_model import (
    InverseSensorModel,
    ScanRays,
    batch_cell_masks,
    batch_cells,
    build_scan_rays,
    ray_extent,
    update_logodds,
    update_logodds_cells,
)
from sar_slam.measurement_model import (
    LikelihoodFieldModel,
    likelihood_fields,
    lookup_table,
    score_poses,
)
from sar_slam.occupancy_grid import TiledLogOddsGrid, shared_memory_bytes
from sar_slam.resampling import normalized_weights, resample_if_needed
from sar_slam.scan_matcher import ScanMatcherConfig, hill_climb, subsample_points
from sar_slam.trajectory import TrajectoryTree, interpolate_scan_poses

PROPOSALS = ("scan_match", "odometry")

# How far the scan matcher's end points may move from those of the motion sample: up to this
# translation (m) plus this rotation (rad) times the point's range. Hill climbing moves ~0.1 m
# and a few hundredths of a radian; end points beyond a field's crop just score "far".
_MATCH_TRAVEL = 0.3
_MATCH_TURN = 0.05


@dataclass(frozen=True)
class SlamConfig:
    """Every tunable of the filter (units in the names' descriptions).

    Attributes:
        particles: number of particles N.
        proposal: "scan_match" (GMapping's improved proposal) or "odometry" (algorithm 3.2.1).
        noise: odometry motion-model alphas (algorithm 3.3.1).
        resolution: map cell size (m).
        tile_size: cells per side of a copy-on-write map tile.
        laser_pose: (x, y, yaw) of the laser in the body frame (m, m, rad).
        max_range_used: returns beyond this range (m) only carve free space.
        hit_offset: end points are placed this many cells beyond the measured range, into
            the obstacle (inverse_sensor_model.build_scan_rays).
        linear_update: translation (m) since the last update that triggers one.
        angular_update: rotation (rad) since the last update that triggers one.
        temporal_update: seconds since the last update that trigger one; <= 0 disables.
        resample_threshold: resample when N_eff < threshold * N.
        likelihood_gain: exponent on the scan likelihood in the weights (beam correlation).
        window_margin: extra half-width (m) of the map window beyond max_range_used.
        max_odom_jump: odometry moving more than this (m) between two scans is a jump: it is
            ignored (odometry re-anchored) and counted as a warning.
        recovery: detect poor updates (counted as `poor_update` warnings) and act on them
            (wide search, recovery_particles). On in `./sar slam`; off in the node by
            default (the filter then runs as before): a recovery's larger particle set makes
            those updates slower.
        recovery_particles: particles while recovering from a poor update (0 = 2 x
            particles); see _recover.
        recovery_updates: updates a recovery lasts after the last poor one.
        poor_match_fraction: an update is poor when fewer than this fraction of the particles'
            scan matches pass min_score_per_beam (even after the wide search) ...
        collapse_fraction: ... or when N_eff falls below this fraction of N (weight collapse)
            ...
        poor_gain_ratio: ... or when the best particle's per-beam match gain falls below this
            fraction of the median of the last 20 good updates' (the scan no longer fits).
        wide_search: on a poor match the failed particles are matched again from their motion
            sample with initial steps this many times larger (0 = no wide search).
        update_map: False = localisation only on the map the filter was given.
        sensor: inverse sensor model (eq. 3.15).
        likelihood: likelihood-field measurement model.
        matcher: scan matcher (improved proposal).
    """

    particles: int = 30
    proposal: str = "scan_match"
    noise: OdometryNoise = field(default_factory=OdometryNoise)
    resolution: float = 0.05
    tile_size: int = 64
    laser_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    max_range_used: float = 5.9
    hit_offset: float = 0.0
    linear_update: float = 0.5
    angular_update: float = 0.3
    temporal_update: float = 3.0
    resample_threshold: float = 0.5
    likelihood_gain: float = 0.1
    window_margin: float = 0.45
    max_odom_jump: float = 1.0
    recovery: bool = False
    recovery_particles: int = 0
    recovery_updates: int = 10
    poor_match_fraction: float = 0.5
    collapse_fraction: float = 0.05
    poor_gain_ratio: float = 0.75
    wide_search: float = 4.0
    update_map: bool = True
    sensor: InverseSensorModel = field(default_factory=InverseSensorModel)
    likelihood: LikelihoodFieldModel = field(default_factory=LikelihoodFieldModel)
    matcher: ScanMatcherConfig = field(default_factory=ScanMatcherConfig)

    def __post_init__(self) -> None:
        if self.particles < 1:
            raise ValueError(f"particles must be >= 1, got {self.particles}")
        if self.proposal not in PROPOSALS:
            raise ValueError(f"proposal must be one of {PROPOSALS}, got {self.proposal!r}")
        if not (self.resolution > 0 and self.max_range_used > 0):
            raise ValueError("resolution and max_range_used must be > 0")
        if len(self.laser_pose) != 3 or not all(math.isfinite(v) for v in self.laser_pose):
            raise ValueError(f"laser_pose must be 3 finite numbers, got {self.laser_pose}")
        if self.linear_update < 0 or self.angular_update < 0 or self.max_odom_jump <= 0:
            raise ValueError("update thresholds must be >= 0 and max_odom_jump > 0")
        if not 0.0 <= self.resample_threshold <= 1.0:
            raise ValueError("resample_threshold must be in [0, 1]")
        if self.likelihood_gain <= 0:
            raise ValueError("likelihood_gain must be > 0")
        if min(self.recovery_particles, self.recovery_updates, self.wide_search,
               self.poor_gain_ratio) < 0:
            raise ValueError("recovery_particles, recovery_updates, wide_search and "
                             "poor_gain_ratio must be >= 0")
        if not (0.0 <= self.poor_match_fraction <= 1.0 and 0.0 <= self.collapse_fraction <= 1.0):
            raise ValueError("poor_match_fraction and collapse_fraction must be in [0, 1]")


@dataclass(frozen=True)
class ScanEstimate:
    """What the filter reports for one scan.

    Attributes:
        accepted: False if the scan was skipped (out of order); nothing else then changed.
        updated: a filter update ran on this scan.
        pose: (3,) pose estimate at the scan stamp (best particle, odometry-interpolated).
        covariance: (3, 3) covariance of (x, y, theta) from the particle spread.
        n_eff: effective sample size after this scan's update (or the last one).
        update_ms: wall time of the update (0 when none ran).
        resampled: resampling ran on this scan.
        warning: empty, or why this scan was skipped / odometry re-anchored.
    """

    accepted: bool
    updated: bool
    pose: np.ndarray
    covariance: np.ndarray
    n_eff: float
    update_ms: float
    resampled: bool = False
    warning: str = ""


def _compose_many(poses: np.ndarray, rel: np.ndarray) -> np.ndarray:
    """poses[i] (+) rel for every row (sar_common.motion.compose, vectorised)."""
    c, s = np.cos(poses[:, 2]), np.sin(poses[:, 2])
    return np.column_stack([poses[:, 0] + c * rel[0] - s * rel[1],
                            poses[:, 1] + s * rel[0] + c * rel[1],
                            wrap_angle(poses[:, 2] + rel[2])])


class ParticleFilterSlam:
    """The RBPF. Feed scans in time order with `process`; read `map()`, `trajectory()`.

    `grids` holds each particle's map; the latest scans of a particle may still sit in its
    map window (see _windows), so call `flush()` before reading `grids` directly.

    Args:
        config: filter settings.
        rng: seeded generator (motion sampling, proposal noise, resampling).
        initial_map: optional (TiledLogOddsGrid) known map to start from (localisation).
        initial_pose: (3,) pose of the first scan in the map frame (default origin), or
            (N, 3) one pose per particle (a prior cloud, for global/local localisation).
    """

    def __init__(self, config: SlamConfig, rng: np.random.Generator,
                 initial_map: TiledLogOddsGrid | None = None,
                 initial_pose: np.ndarray | None = None) -> None:
        self.config = config
        self.rng = rng
        n = config.particles
        start = np.zeros(3) if initial_pose is None else np.asarray(initial_pose, float)
        if start.shape == (3,):
            self.poses = np.tile(start, (n, 1))
        elif start.shape == (n, 3):
            self.poses = start.copy()
            start = start[0]
        else:
            raise ValueError(f"initial_pose must be (3,) or ({n}, 3), got {start.shape}")
        self.log_weights = np.zeros(n)
        base = initial_map if initial_map is not None else TiledLogOddsGrid(
            config.resolution, config.tile_size)
        if base.resolution != config.resolution:
            raise ValueError("initial map resolution differs from config.resolution")
        self.grids = [base.copy() for _ in range(n)]
        self.tree = TrajectoryTree(start)
        self.nodes = np.zeros(n, dtype=np.int64)
        if not np.allclose(self.poses, self.poses[0]):
            # A prior cloud: each particle's path starts at its own root.
            self.nodes = self.tree.add(np.full(n, -1), self.poses, 0)
        self.best = 0
        self.n_eff = float(n)
        self.n_updates = 0
        self.warnings: dict[str, int] = {}
        self.update_times_ms: list[float] = []   # wall time per update
        # CPU time of the process per update (all threads: OpenCV may run workers)
        self.update_cpu_ms: list[float] = []
        self._update_odom: list[np.ndarray] = []
        self._scan_stamps: list[float] = []
        self._scan_update: list[int] = []
        self._scan_odom: list[np.ndarray] = []
        self._last_stamp: float | None = None
        self._last_raw_odom: np.ndarray | None = None
        self._odom_offset = np.zeros(3)
        self._last_update_stamp = -math.inf
        self._field_cache: dict[tuple, np.ndarray] = {}
        self._window_keys: list[tuple] = []
        # Persistent map windows (see _windows): buffer, side in tiles, tile origin (tr0, tc0),
        # tiles changed since the last write-back, buffer holds the particle's map, content
        # token (equal tokens + equal origins = equal window content).
        self._win: np.ndarray | None = None
        self._wn = 0
        self._wtile = np.zeros((n, 2), dtype=np.int64)
        self._wdirty = np.zeros((n, 0, 0), dtype=bool)
        self._wvalid = np.zeros(n, dtype=bool)
        self._wtok = np.zeros(n, dtype=np.int64)
        self._next_tok = 1
        self._lut = lookup_table(config.likelihood, config.resolution)
        self.match_rate = 1.0
        self.recovering = 0        # updates left in the current recovery
        self.poor_updates = 0      # updates found poor (counted, also in warnings)
        self.last_gain = math.nan  # best particle's per-beam match gain at the last update
        self._gains: list[float] = []
        # The last update's map part (_finish_update's arguments) while it waits for settle().
        self._unsettled: tuple[np.ndarray, ScanRays, np.ndarray | None] | None = None

    # -- public --------------------------------------------------------------------------
    def process(self, stamp: float, odom_pose: np.ndarray, scan: CleanScan,
                defer_map: bool = False) -> ScanEstimate:
        """Handle one scan with the odometry pose (x, y, theta) at its stamp.

        Out-of-order or repeated stamps are skipped (counted); an odometry jump larger than
        max_odom_jump is ignored by re-anchoring the odometry (counted).

        With `defer_map` an update returns its estimate before integrating the scan into the
        particles' maps (eqs. 3.14/3.15), which nothing in the estimate needs (the pose and
        weights come from the matches; resampling draws before it, as always): the rest of
        the update waits for `settle()`, which every call that reads or changes the maps
        (this one included) makes first, so the results are the same either way. A node uses
        it to send the pose before the integration's third of the update; `update_ms` of the
        estimate is then the part before, `update_times_ms` the whole update once settled.
        """
        self.settle()
        odom_pose = np.asarray(odom_pose, dtype=float)
        if not np.all(np.isfinite(odom_pose)) or not math.isfinite(stamp):
            return self._skip("non_finite_input")
        if self._last_stamp is not None and stamp <= self._last_stamp:
            return self._skip("out_of_order_stamp")
        warning = ""
        if self._last_raw_odom is not None:
            jump = math.hypot(*(odom_pose[:2] - self._last_raw_odom[:2]))
            if jump > self.config.max_odom_jump:
                # Keep the corrected odometry continuous: offset (+) raw = previous corrected.
                prev = compose(self._odom_offset, self._last_raw_odom)
                self._odom_offset = compose(prev, inverse(odom_pose))
                warning = "odometry_jump"
                self._count(warning)
        self._last_raw_odom = odom_pose
        self._last_stamp = float(stamp)
        odom = compose(self._odom_offset, odom_pose)

        updated, t_ms, resampled = False, 0.0, False
        t0 = time.perf_counter()
        first = not self._update_odom
        if first:
            due, delta = True, (0.0, 0.0, 0.0)
        else:
            delta = odometry_delta(self._update_odom[-1], odom)
            turned = abs(float(wrap_angle(odom[2] - self._update_odom[-1][2])))
            due = (abs(delta[1]) >= self.config.linear_update
                   or turned >= self.config.angular_update
                   or (self.config.temporal_update > 0
                       and stamp - self._last_update_stamp >= self.config.temporal_update))
        if due:
            # CPU time only around updates: reading it costs ~0.1-0.2 ms on some VMs.
            c0 = time.process_time()
            if first:
                self._first_update(scan, odom, stamp)
            else:
                resampled = self._update(scan, odom, delta, stamp)
                if not defer_map:
                    pending, self._unsettled = self._unsettled, None
                    self._finish_update(*pending)
            updated, t_ms = True, (time.perf_counter() - t0) * 1e3
            self.update_times_ms.append(t_ms)
            self.update_cpu_ms.append((time.process_time() - c0) * 1e3)
        self._scan_stamps.append(float(stamp))
        self._scan_update.append(len(self._update_odom) - 1)
        self._scan_odom.append(odom)
        pose, cov = self.estimate(odom)
        return ScanEstimate(True, updated, pose, cov, self.n_eff, t_ms, resampled, warning)

    def estimate(self, odom: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """(best particle's pose, covariance of the weighted particle spread), moved by the
        odometry since the last update when `odom` is given."""
        rel = np.zeros(3)
        if odom is not None and self._update_odom:
            rel = compose(inverse(self._update_odom[-1]), odom)
        pose = compose(self.poses[self.best], rel)
        w = normalized_weights(self.log_weights)
        moved = _compose_many(self.poses, rel) if rel.any() else self.poses
        mean_xy = w @ moved[:, :2]
        mean_th = math.atan2(float(w @ np.sin(moved[:, 2])), float(w @ np.cos(moved[:, 2])))
        d = np.column_stack([moved[:, :2] - mean_xy, wrap_angle(moved[:, 2] - mean_th)])
        cov = (d * w[:, None]).T @ d + np.diag([1e-6, 1e-6, 1e-7])
        return pose, cov

    def settle(self) -> None:
        """Finish the last update's deferred map part (see `process`); no-op when none."""
        if self._unsettled is None:
            return
        pending, self._unsettled = self._unsettled, None
        t0, c0 = time.perf_counter(), time.process_time()
        self._finish_update(*pending)
        self.update_times_ms[-1] += (time.perf_counter() - t0) * 1e3
        self.update_cpu_ms[-1] += (time.process_time() - c0) * 1e3

    def odometry_estimate(self, odom_pose: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pose and covariance for raw odometry without a usable scan (nothing changes)."""
        return self.estimate(compose(self._odom_offset, np.asarray(odom_pose, float)))

    def map(self, frame_id: str = "") -> tuple[np.ndarray, GridMeta]:
        """Best particle's map as int8 occupancy and its GridMeta."""
        self.settle()
        self._flush(self.best)
        return self.grids[self.best].to_occupancy(frame_id)

    def trajectory(self) -> tuple[np.ndarray, np.ndarray]:
        """(stamps (S,), poses (S, 3)) of every accepted scan, in the final corrected estimate
        of the best particle (odometry-interpolated between updates)."""
        if not self._scan_stamps:
            return np.zeros(0), np.zeros((0, 3))
        upd, poses = self.tree.path(int(self.nodes[self.best]))
        # The chain has one node per update (node 0 = update 0's start pose).
        per_update = np.zeros((len(self._update_odom), 3))
        per_update[upd] = poses
        stamps = np.asarray(self._scan_stamps)
        return stamps, interpolate_scan_poses(per_update, np.asarray(self._update_odom),
                                              np.asarray(self._scan_update),
                                              np.asarray(self._scan_odom))

    def scan_odometry(self) -> np.ndarray:
        """(S, 3) odometry (jump-corrected, as the filter used it) of every accepted scan."""
        return np.asarray(self._scan_odom).reshape(-1, 3)

    def scan_rays(self, scan: CleanScan) -> ScanRays:
        """The scan in the body frame as the filter maps and matches it."""
        return self._rays(scan)

    def memory_bytes(self) -> int:
        """Bytes held by all particles' map tiles (shared tiles counted once), including the
        tiles that pending window write-backs will copy (the windows themselves, one per
        particle, are working buffers and not counted)."""
        self.settle()
        pending = [(int(self._wtile[i, 0]), int(self._wtile[i, 1]), self._wdirty[i])
                   if self._wvalid[i] else None for i in range(self.poses.shape[0])]
        return shared_memory_bytes(self.grids, pending)

    def flush(self, release: bool = False) -> None:
        """Write every particle's pending window updates back into its tiles, so that
        `grids` is current (map() and memory_bytes() do not need this).

        Args:
            release: also drop the windows: the next update reads them from the tiles again
                (same results; for handing `grids` to code that changes them).
        """
        self.settle()
        for i in range(self.poses.shape[0]):
            self._flush(i)
        if release:
            self._wvalid[:] = False

    # -- internals ---------------------------------------------------------------------------
    def _count(self, key: str) -> None:
        self.warnings[key] = self.warnings.get(key, 0) + 1

    def _skip(self, reason: str) -> ScanEstimate:
        self._count(reason)
        pose, cov = self.estimate(None if self._last_raw_odom is None
                                  else compose(self._odom_offset, self._last_raw_odom))
        return ScanEstimate(False, False, pose, cov, self.n_eff, 0.0, False, reason)

    def _rays(self, scan: CleanScan) -> ScanRays:
        c = self.config
        return build_scan_rays(scan.ranges, scan.angles, scan.valid, scan.max_range,
                               c.laser_pose, c.max_range_used, c.sensor.clear_no_return,
                               c.hit_offset * c.resolution)

    def _first_update(self, scan: CleanScan, odom: np.ndarray, stamp: float) -> None:
        if self.config.update_map:
            rays = self._rays(scan)
            if np.allclose(self.poses, self.poses[0]):
                # All particles start at one pose with the same first scan: integrate it once
                # and share the tiles.
                g = self.grids[0]
                self._integrate_direct(self.poses[:1], rays, [g])
                self.grids = [g.copy() for _ in range(self.config.particles)]
            else:  # a prior cloud: each particle maps the first scan from its own pose
                self._integrate_direct(self.poses, rays, self.grids)
        self._update_odom.append(odom.copy())
        self._last_update_stamp = float(stamp)
        self.n_updates = 1

    def _recover(self, match_rate: float) -> int | None:
        """Never diverge: after a poor update (too few particles matched, or N_eff collapsed)
        the filter runs with recovery_particles (more hypotheses) for recovery_updates
        updates, then returns to `particles`; the failed particles already kept their
        odometry samples (the proposal's fallback). Returns the particle count the next
        resampling must produce when it differs from the current one (forcing it), else
        None."""
        c = self.config
        n = self.poses.shape[0]
        n_eff = 1.0 / float(np.sum(normalized_weights(self.log_weights) ** 2))
        # The best match's gain against the recent typical one: a scale-free test, as the
        # absolute gain depends on the surroundings (clutter scores near something anyway).
        g = self.last_gain
        dropped = (len(self._gains) >= 5 and math.isfinite(g)
                   and g < c.poor_gain_ratio * float(np.median(self._gains)))
        poor = (match_rate < c.poor_match_fraction or n_eff < c.collapse_fraction * n
                or dropped)
        if math.isfinite(g) and not poor:
            self._gains = [*self._gains[-19:], g]
        if poor:
            self.poor_updates += 1
            self._count("poor_update")
            self.recovering = c.recovery_updates
        elif self.recovering:
            self.recovering -= 1
        if not c.recovery:
            return None
        want = (c.recovery_particles or 2 * c.particles) if self.recovering else c.particles
        return want if want != n else None

    def _half_extent(self, rays: ScanRays) -> float:
        return max(ray_extent(rays), 1.0) + self.config.window_margin

    def _integrate_direct(self, poses: np.ndarray, rays: ScanRays,
                          grids: list[TiledLogOddsGrid]) -> None:
        """Eqs. 3.14/3.15 straight into the grids (read window, update, write back)."""
        c = self.config
        t = c.tile_size
        half = self._half_extent(rays)
        tiles = [g.tile_window(p[0], p[1], half) for g, p in zip(grids, poses, strict=True)]
        side = tiles[0][2] * t
        windows = np.empty((len(grids), side, side), dtype=np.float32)
        for i, (tr0, tc0, a, b) in enumerate(tiles):
            grids[i].read_window(tr0, tc0, a, b, out=windows[i])
        origins = np.array([(tr0 * t, tc0 * t) for tr0, tc0, _, _ in tiles], dtype=np.int64)
        free, occ = batch_cell_masks(rays, poses, origins, windows.shape, c.resolution)
        update_logodds(windows, free.reshape(windows.shape), occ.reshape(windows.shape),
                       c.sensor)
        touched = (free | occ).reshape(windows.shape)
        for i, (tr0, tc0, _, _) in enumerate(tiles):
            grids[i].write_window(tr0, tc0, windows[i], touched[i])

    def _flush(self, i: int) -> None:
        """Write particle i's window tiles changed since the last write-back (copy on write)."""
        if self._wvalid[i] and self._wdirty[i].any():
            self.grids[i].write_tiles(int(self._wtile[i, 0]), int(self._wtile[i, 1]),
                                      self._win[i], self._wdirty[i])
            self._wdirty[i] = False

    def _windows(self, poses: np.ndarray, rays: ScanRays
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[int]]:
        """Every particle's persistent, tile-aligned map window, placed to hold the scan.

        Each particle integrates its scans into its own window buffer. A window is read from
        the particle's tiles only when the pose's scan reach (+- half extent) leaves it -- a
        window of m tiles, re-centred when it is left, serves ~(m - 1) / 2 tiles of travel --
        and its changed tiles are written back (copy on write) only then, when the map is
        exported (map()) or on flush(). Reading and writing ~25 tiles per particle and update
        otherwise cost about a fifth of an update. Resampling copies the buffers with the
        particles (siblings then write back their own copies).

        Returns:
            (windows (N, H, W) float32 -- the buffers themselves, origins (N, 2) global
             (row0, col0), field_index (N,), representative particle of each distinct
             window).
        """
        c = self.config
        t = c.tile_size
        span = t * c.resolution
        half = self._half_extent(rays)
        need = int(np.ceil(2.0 * half / span)) + 1
        n = poses.shape[0]
        if self._win is None or need > self._wn or need < self._wn - 1:
            # The scan's reach changed (first update, another sensor range): new buffers.
            self.flush()
            self._wn = need
            self._win = np.empty((n, need * t, need * t), dtype=np.float32)
            self._wdirty = np.zeros((n, need, need), dtype=bool)
            self._wvalid[:] = False
        m = self._wn
        lo = self._wtile * span                      # (N, 2) window corner (y, x), m
        fits = (self._wvalid
                & (lo[:, 1] <= poses[:, 0] - half) & (lo[:, 1] + m * span >= poses[:, 0] + half)
                & (lo[:, 0] <= poses[:, 1] - half) & (lo[:, 0] + m * span >= poses[:, 1] + half))
        move = np.flatnonzero(~fits)
        if move.size:
            # Centred placement: m >= 2 * half / span + 1 tiles always hold x +- half.
            tcs = np.round(poses[move, 0] / span - 0.5 * m).astype(np.int64).tolist()
            trs = np.round(poses[move, 1] / span - 0.5 * m).astype(np.int64).tolist()
            read: dict[tuple, int] = {}
            for i, tr0, tc0 in zip(move.tolist(), trs, tcs, strict=True):
                self._flush(i)
                g = self.grids[i]
                key = (g.content_id, tr0, tc0)
                j = read.get(key)
                if j is None:  # siblings with unwritten, shared tiles read them once
                    g.read_window(tr0, tc0, m, m, out=self._win[i])
                    read[key] = i
                else:
                    self._win[i] = self._win[j]
                self._wtile[i] = (tr0, tc0)
                self._wtok[i] = -g.content_id
                self._wvalid[i] = True
        first: dict[tuple, int] = {}
        reps: list[int] = []
        field_index = np.empty(n, dtype=np.int64)
        for i, (tok, tr0, tc0) in enumerate(zip(self._wtok.tolist(), self._wtile[:, 0].tolist(),
                                                self._wtile[:, 1].tolist(), strict=True)):
            key = (tok, tr0, tc0)
            j = first.get(key)
            if j is None:
                # Particles whose windows hold the same content (siblings after resampling)
                # share one likelihood field.
                first[key] = len(reps)
                field_index[i] = len(reps)
                reps.append(i)
            else:
                field_index[i] = j
        self._window_keys = list(first.keys())
        return self._win, self._wtile * t, field_index, reps

    def _integrate_windows(self, poses: np.ndarray, rays: ScanRays) -> None:
        """Eqs. 3.14/3.15 for every particle at once into its window; the tiles holding a
        touched cell are marked for write-back.

        Only the scan's footprint (pose +- ray extent) can change, ~55 % of a 5 x 5-tile
        window at 0.05 m and a 6 m laser: the rays are drawn on a stack of footprints, and
        the cells they cover (a few per cent of the footprint) are updated by index.
        """
        c = self.config
        win = self._win
        n, side, t = win.shape[0], win.shape[1], c.tile_size
        f = 2 * int(np.ceil(ray_extent(rays) / c.resolution)) + 4
        f = min(-(-f // 8) * 8, side)  # rounded up to 8 cells (the footprint as before)
        centre = np.floor(poses[:, 1::-1] / c.resolution).astype(np.int64)  # (row, col)
        offs = np.clip(centre - self._wtile * t - f // 2, 0, side - f)
        free, occ = batch_cells(rays, poses, self._wtile * t + offs, (n, f, f), c.resolution)
        # Footprint stack cell (row i*f + fr, col fc) -> cell (offs_i + (fr, fc)) of particle
        # i's window buffer. (intp indices: numpy converts int32 ones on every scatter.)
        rows = np.concatenate([free[:, 0], occ[:, 0]]).astype(np.intp)
        cols = np.concatenate([free[:, 1], occ[:, 1]]).astype(np.intp)
        i = rows // f
        wr = rows + (offs[:, 0] - np.arange(n) * f)[i]
        wc = cols + offs[:, 1][i]
        if not (win.flags.c_contiguous and self._wdirty.flags.c_contiguous):
            self._win = win = np.ascontiguousarray(win)    # (never so far: np.empty / a
            self._wdirty = np.ascontiguousarray(self._wdirty)   # fancy index)
        windex = (i * side + wr) * side + wc
        update_logodds_cells(win.reshape(-1), windex[:len(free)], windex[len(free):],
                             c.sensor)
        # Tiles of the window holding a touched cell.
        nt = self._wdirty.shape[1]
        self._wdirty.reshape(-1)[(i * nt + wr // t) * nt + wc // t] = True
        self._wtok = np.arange(self._next_tok, self._next_tok + n, dtype=np.int64)
        self._next_tok += n

    def _fields(self, windows: np.ndarray, origins: np.ndarray, findex: np.ndarray,
                reps: list[int], poses: np.ndarray, points: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
        """Likelihood fields of the distinct windows, cropped to where end points can fall.

        The field is only ever read at the matched end points `points` of poses near the
        motion sample, so each distinct window's field covers the bounding box of those
        points rotated by its representative's heading, widened by the matcher's reach
        (travel plus the sweep of a turn at the farthest point). A square around the
        farthest point would be up to ~1.5x larger: the distance transform over these crops
        is the filter's largest single cost. End points beyond a crop score "far", like
        points in unknown space.

        Returns:
            (fields (U, FH, FW) float32 log-likelihood (likelihood_fields), field origins
             (N, 2) global (row0, col0)).
        """
        c = self.config
        n, h, w = windows.shape
        res = c.resolution
        rp = np.asarray(reps)
        th = poses[rp, 2]
        cs, sn = np.cos(th)[:, None], np.sin(th)[:, None]
        gx = cs * points[:, 0] - sn * points[:, 1]     # (U, B) map-frame offsets from the pose (m)
        gy = sn * points[:, 0] + cs * points[:, 1]
        r_max = float(np.sqrt((points ** 2).sum(axis=1).max()))
        reach = _MATCH_TRAVEL + _MATCH_TURN * r_max
        # ... but never beyond the square +-(r_max + travel) around the pose (a turn keeps a
        # point within its range), which the map window always holds: the field then does not
        # depend on where the window lies.
        sq = r_max + _MATCH_TRAVEL
        x0 = np.maximum(gx.min(axis=1) - reach, -sq)
        x1 = np.minimum(gx.max(axis=1) + reach, sq)
        y0 = np.maximum(gy.min(axis=1) - reach, -sq)
        y1 = np.minimum(gy.max(axis=1) + reach, sq)
        # One crop shape for all (stacked); each crop is centred on its own box, kept inside
        # its square, and (a guard) inside the window.
        fw = min(int(np.ceil(float((x1 - x0).max()) / res)) + 2, w)
        fh = min(int(np.ceil(float((y1 - y0).max()) / res)) + 2, h)
        offs = np.empty((rp.size, 2), dtype=np.int64)
        for k, (p, lo_, hi_, size, lim) in enumerate(((poses[rp, 1], y0, y1, fh, h),
                                                      (poses[rp, 0], x0, x1, fw, w))):
            start = np.floor((p + 0.5 * (lo_ + hi_)) / res).astype(np.int64) - size // 2
            first = np.floor((p - sq) / res).astype(np.int64)
            last = np.maximum(np.ceil((p + sq) / res).astype(np.int64) - size, first)
            start = np.minimum(np.maximum(start, first), last)
            offs[:, k] = np.clip(start - origins[rp, k], 0, lim - size)
        forigins = origins + offs[findex] - 1  # the fields' one-cell border
        if c.update_map:
            crops = [windows[i, r:r + fh, q:q + fw]
                     for i, (r, q) in zip(reps, offs.tolist(), strict=True)]
            return likelihood_fields(crops, res, c.likelihood, self._lut), forigins
        # Localisation on a fixed map: a window's field never changes, cache it by content key.
        out = []
        for key, i, (r, q) in zip(self._window_keys, reps, offs.tolist(), strict=True):
            k = (key, r, q, fh, fw)
            fld = self._field_cache.get(k)
            if fld is None:
                fld = likelihood_fields(windows[i:i + 1, r:r + fh, q:q + fw], res,
                                        c.likelihood, self._lut)[0]
                if len(self._field_cache) > 256:
                    self._field_cache.clear()
                self._field_cache[k] = fld
            out.append(fld)
        return np.stack(out), forigins

    def _update(self, scan: CleanScan, odom: np.ndarray, delta: tuple[float, float, float],
                stamp: float) -> bool:
        c = self.config
        n = self.poses.shape[0]
        rays = self._rays(scan)
        predicted = sample_odometry_motion(self.poses, delta, c.noise, self.rng)
        points = subsample_points(rays.hits, c.matcher.max_beams)
        lut = self._lut
        windows, origins, findex, reps = self._windows(predicted, rays)
        if points.shape[0] == 0:
            # Nothing to match or weigh against: trust odometry, keep weights (and judge the
            # update by N_eff alone, not by the last scan's match).
            new_poses, ll = predicted, np.zeros(n)
            self.match_rate, self.last_gain = 1.0, math.nan
        else:
            fields, forig = self._fields(windows, origins, findex, reps, predicted, points)
            ll_p = score_poses(fields, findex, forig, predicted[:, None, :], points,
                               c.resolution)[:, 0]
            if c.proposal == "scan_match":
                # The climb starts from the motion samples' scores (ll_p, the same call).
                matched, ll_m = hill_climb(fields, findex, forig, predicted, points,
                                           c.resolution, c.matcher, start_scores=ll_p)
                far = float(lut[255])
                gain_per_beam = (ll_m - far * points.shape[0]) / points.shape[0]
                good = gain_per_beam >= c.matcher.min_score_per_beam
                if (c.recovery and c.wide_search > 0
                        and good.mean() < c.poor_match_fraction):
                    # Poor match: search wider from the motion samples of the failed ones.
                    bad = np.flatnonzero(~good)
                    wide = dataclasses.replace(
                        c.matcher, linear_step=c.matcher.linear_step * c.wide_search,
                        angular_step=c.matcher.angular_step * c.wide_search,
                        iterations=c.matcher.iterations + 4)
                    m2, l2 = hill_climb(fields, findex[bad], forig[bad], predicted[bad],
                                        points, c.resolution, wide, start_scores=ll_p[bad])
                    g2 = (l2 - far * points.shape[0]) / points.shape[0]
                    better = l2 > ll_m[bad]
                    matched[bad[better]] = m2[better]
                    ll_m[bad[better]] = l2[better]
                    good[bad] = g2 >= c.matcher.min_score_per_beam
                jitter = self.rng.normal(size=(n, 3)) * np.array(
                    [c.matcher.proposal_sigma_xy, c.matcher.proposal_sigma_xy,
                     c.matcher.proposal_sigma_theta])
                new_poses = np.where(good[:, None], matched + jitter, predicted)
                # Keep every pose inside the window its map update will use.
                lim = c.window_margin - 0.1
                new_poses[:, :2] = predicted[:, :2] + np.clip(
                    new_poses[:, :2] - predicted[:, :2], -lim, lim)
                # Weight of the improved proposal ~ likelihood at the mode (GMapping).
                ll = np.where(good, ll_m, ll_p)
                self.match_rate = float(good.mean())
                self.last_gain = float(gain_per_beam.max())
            else:
                new_poses, ll = predicted, ll_p
        new_poses[:, 2] = wrap_angle(new_poses[:, 2])
        self.poses = new_poses
        lw = self.log_weights + c.likelihood_gain * ll
        self.log_weights = lw - lw.max()
        self.best = int(np.argmax(self.log_weights))
        mapped = self.poses   # the poses the scan is integrated from (before resampling)
        self.nodes = self.tree.add(self.nodes, self.poses, len(self._update_odom))
        self._update_odom.append(odom.copy())
        self._last_update_stamp = float(stamp)
        self.n_updates += 1
        target = (self._recover(self.match_rate if c.proposal == "scan_match" else 1.0)
                  if c.recovery else None)
        idx, self.n_eff = resample_if_needed(self.log_weights, c.resample_threshold, self.rng,
                                             count=target)
        # The map part follows in _finish_update, now or at settle() (process).
        self._unsettled = (mapped, rays, idx)
        if idx is None:
            return False
        best_old = self.best
        self.poses = self.poses[idx].copy()
        self.nodes = self.nodes[idx].copy()
        # Shrinking back after a recovery may drop the best particle: then the best survivor.
        kept = np.flatnonzero(idx == best_old)
        best = int(kept[0]) if kept.size else int(np.argmax(self.log_weights[idx]))
        self.log_weights = np.zeros(idx.size)
        self.best = best
        self.n_eff = float(idx.size)
        return True

    def _finish_update(self, poses: np.ndarray, rays: ScanRays,
                       idx: np.ndarray | None) -> None:
        """An update's map part: the scan into every particle's window from its pose before
        resampling (eqs. 3.14/3.15), then the maps and windows follow the resampling index."""
        if self.config.update_map:
            self._integrate_windows(poses, rays)
        if idx is None:
            return
        counts: dict[int, int] = {}
        grids = []
        for j in idx:
            j = int(j)
            counts[j] = counts.get(j, 0) + 1
            # The first child keeps the parent's grid object; the others share its tiles.
            grids.append(self.grids[j] if counts[j] == 1 else self.grids[j].copy())
        self.grids = grids
        # The window buffers (with their pending write-backs) go with the particles.
        self._win = self._win[idx] if self._win is not None else None
        self._wtile = self._wtile[idx]
        self._wdirty = self._wdirty[idx]
        self._wvalid = self._wvalid[idx]
        self._wtok = self._wtok[idx]
