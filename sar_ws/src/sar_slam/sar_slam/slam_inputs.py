"""The SLAM node's input rules as a plain component (no rclpy, no messages).

`SlamInputs` owns the particle filter of one robot and the rules around it: odometry is
buffered and interpolated at each scan's stamp; a scan waits until odometry at or after its
stamp has arrived, or until ``max_odom_wait`` s of newer scans have piled up (then the latest
odometry is used and counted); the filter is built at the first usable scan (at that scan's
odometry pose with ``start_at_odometry``); a malformed scan or one the filter cannot use still
gives a pose, from odometry; the map is due after the first update and then at most every
``map_period`` s of scan time. ``slam_node.SlamNode`` converts its messages and calls it; the
experiments' in-process runner calls the same component.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from sar_common.grid import GridMeta
from sar_common.motion import wrap_angle
from sar_common.validation import CleanScan
from sar_slam.particle_filter import ParticleFilterSlam, SlamConfig


class OdometryBuffer:
    """Time-ordered odometry poses with linear interpolation (angles on the circle)."""

    def __init__(self, horizon: float = math.inf) -> None:
        self.horizon = horizon
        self.t: list[float] = []
        self.poses: list[np.ndarray] = []

    def add(self, t: float, pose: np.ndarray) -> bool:
        """Append; refuses (False) a stamp not after the latest one."""
        if self.t and t <= self.t[-1]:
            return False
        self.t.append(t)
        self.poses.append(pose)
        while len(self.t) > 2 and self.t[0] < t - self.horizon:
            self.t.pop(0)
            self.poses.pop(0)
        return True

    @property
    def latest(self) -> float | None:
        return self.t[-1] if self.t else None

    def at(self, t: float) -> np.ndarray | None:
        """Pose at t (interpolated; held at the ends), None when empty."""
        if not self.t:
            return None
        i = bisect.bisect_left(self.t, t)
        if i == 0:
            return self.poses[0].copy()
        if i >= len(self.t):
            return self.poses[-1].copy()
        t0, t1 = self.t[i - 1], self.t[i]
        a, b = self.poses[i - 1], self.poses[i]
        f = (t - t0) / (t1 - t0)
        out = a + f * (b - a)
        out[2] = float(wrap_angle(a[2] + f * float(wrap_angle(b[2] - a[2]))))
        return out


@dataclass(frozen=True)
class ScanInput:
    """A laser scan stamped `stamp_ns` (ns) = `t` (s, sec + nanosec * 1e-9); `scan` None when
    the message was malformed (`error` says why)."""

    stamp_ns: int
    t: float
    scan: CleanScan | None
    error: str = ""


@dataclass(frozen=True)
class SlamStep:
    """What one handled scan puts out: the pose (x, y, yaw) in the map frame with its 3x3
    covariance, stamped like the scan; whether the map and the status are due."""

    stamp_ns: int
    t: float
    pose: np.ndarray
    covariance: np.ndarray
    map_due: bool
    status_due: bool


def _no_log(_text: str) -> None:
    pass


class SlamInputs:
    """One robot's SLAM with the node's input rules (see the module docstring).

    Args:
        config: filter settings (``slam_node.config_from_parameters``).
        seed: seed of the filter's generator (>= 0).
        frame: the map frame.
        start_at_odometry, map_period, max_odom_wait, odom_buffer: as the node's parameters.
        warn, info: log sinks; a warning kind is passed on once, then counted.
        defer_map: an update's map integration waits for `settle()` (or the next call that
            needs the maps), so its pose can be sent first; the same results either way
            (`ParticleFilterSlam.process`).
    """

    def __init__(self, config: SlamConfig, seed: int, frame: str, start_at_odometry: bool = True,
                 map_period: float = 1.0, max_odom_wait: float = 0.3, odom_buffer: float = 5.0,
                 warn: Callable[[str], None] = _no_log,
                 info: Callable[[str], None] = _no_log, defer_map: bool = False) -> None:
        if seed < 0:
            raise ValueError(f"seed must be >= 0, got {seed}")
        self.config = config
        self.frame = frame
        self.start_at_odometry = bool(start_at_odometry)
        self.map_period = float(map_period)
        self.max_odom_wait = float(max_odom_wait)
        self.defer_map = bool(defer_map)
        self._rng = np.random.default_rng(int(seed))
        self.filter: ParticleFilterSlam | None = None   # built at the first usable scan
        self.odom = OdometryBuffer(float(odom_buffer))
        self.counts: dict[str, int] = {}
        self._warn_sink, self._info = warn, info
        self._logged: set[str] = set()
        self._pending: list[ScanInput] = []
        self._last_map_t = -math.inf

    def warn(self, kind: str, detail: str) -> None:
        """Count a warning of `kind` (in slam/status) and pass the first one on."""
        self.counts[kind] = self.counts.get(kind, 0) + 1
        if kind not in self._logged:
            self._logged.add(kind)
            self._warn_sink(f"{detail} (further '{kind}' counted in slam/status)")

    # ----- inputs ---------------------------------------------------------------------------
    def on_odom(self, t: float, pose: np.ndarray) -> list[SlamStep]:
        """Odometry pose (x, y, yaw) at t; returns the steps of scans it unblocks."""
        if not (np.all(np.isfinite(pose)) and math.isfinite(t)):
            self.warn("bad_odometry", "dropped odometry with non-finite values")
            return []
        if not self.odom.add(t, pose):
            self.warn("out_of_order_odometry", f"dropped odometry stamped {t:.3f} s, not after "
                                                f"the latest {self.odom.latest:.3f} s")
            return []
        return self._drain()

    def on_scan(self, s: ScanInput) -> list[SlamStep]:
        """A scan; returns the steps of the scans handled now (this one once its odometry is
        there)."""
        self._pending.append(s)
        self._pending.sort(key=lambda item: item.t)
        return self._drain()

    def _drain(self) -> list[SlamStep]:
        """Handle pending scans whose odometry is available (or waited for long enough)."""
        out = []
        while self._pending:
            s = self._pending[0]
            latest = self.odom.latest
            newest_scan = self._pending[-1].t
            if latest is None or latest < s.t:
                if newest_scan - s.t < self.max_odom_wait:
                    break  # odometry for this stamp is probably on its way
                self.warn("odometry_late", f"no odometry at scan stamp {s.t:.3f} s; using the "
                                            "latest available")
            self._pending.pop(0)
            out.append(self._handle(s))
        return out

    def _handle(self, s: ScanInput) -> SlamStep:
        t = s.t
        odom = self.odom.at(t)
        if odom is None:
            odom = np.zeros(3)
        scan = s.scan
        if scan is None:
            self.warn("bad_scan", f"dropped scan stamped {t:.3f} s: {s.error}")
        elif scan.n_invalid:
            self.counts["invalid_beams"] = self.counts.get("invalid_beams", 0) + scan.n_invalid
            if "invalid_beams" not in self._logged:
                self._logged.add("invalid_beams")
                self._warn_sink(f"scan stamped {t:.3f} s has {scan.n_invalid} NaN/negative/short "
                                "ranges; they are ignored (counted in slam/status)")
        warned = scan is None
        updated = False
        if self.filter is None and scan is not None:
            start = odom.copy() if self.start_at_odometry else None
            if start is not None and np.hypot(start[0], start[1]) > 0.05:
                self._info(f"starting at odometry pose ({start[0]:.2f}, {start[1]:.2f}, "
                           f"{start[2]:.2f}): keeping the {self.frame} frame, new map")
            self.filter = ParticleFilterSlam(self.config, self._rng, initial_pose=start)
        if scan is not None:
            try:
                est = self.filter.process(t, odom, scan, defer_map=self.defer_map)
            except (ValueError, FloatingPointError) as e:  # never let one scan stop the node
                self.warn("filter_error", f"scan stamped {t:.3f} s could not be used: {e}")
                scan, warned = None, True
            else:
                if est.warning:
                    self.warn(est.warning, f"scan stamped {t:.3f} s: {est.warning}")
                    warned = True
                pose, cov, updated = est.pose, est.covariance, est.updated
        if scan is None:
            if self.filter is None:
                pose, cov = odom, np.zeros((3, 3))
            else:
                pose, cov = self.filter.odometry_estimate(odom)
        map_due = updated and (t - self._last_map_t >= self.map_period
                               or self._last_map_t == -math.inf)
        if map_due:
            self._last_map_t = t
        return SlamStep(s.stamp_ns, t, np.asarray(pose, dtype=float), np.asarray(cov),
                        bool(map_due), bool(updated or warned))

    # ----- outputs --------------------------------------------------------------------------
    def settle(self) -> None:
        """Finish a deferred map integration now (see `defer_map`)."""
        if self.filter is not None:
            self.filter.settle()

    def map(self) -> tuple[np.ndarray, GridMeta]:
        """The best particle's occupancy grid in the map frame (after the first scan)."""
        return self.filter.map(self.frame)

    def status(self) -> tuple[bool, str, dict[str, str]]:
        """(warning level?, message, key values) for the node's diagnostic status."""
        self.settle()   # the update's time and the map memory include its integration
        f = self.filter
        if f is None:  # no usable scan yet: only the node's own counters
            return True, "waiting for a usable scan", {
                f"warn_{k}": str(v) for k, v in sorted(self.counts.items())}
        warnings = dict(self.counts)
        for k, v in f.warnings.items():
            warnings[k] = max(warnings.get(k, 0), v)
        total = sum(v for k, v in warnings.items() if k != "invalid_beams")
        last_ms = f.update_times_ms[-1] if f.update_times_ms else 0.0
        values = {"n_eff": f"{f.n_eff:.2f}", "update_ms": f"{last_ms:.2f}",
                  "warnings": str(total), "updates": str(f.n_updates),
                  "particles": str(self.config.particles),
                  "map_memory_mb": f"{f.memory_bytes() / 1e6:.2f}"}
        values.update({f"warn_{k}": str(v) for k, v in sorted(warnings.items())})
        return bool(total), f"{f.n_updates} updates, {total} warnings", values
