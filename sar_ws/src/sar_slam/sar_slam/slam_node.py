"""SlamNode: the ROS adapter around sar_slam.particle_filter (one per robot namespace rK).

Subscribes ``scan`` (LaserScan) and ``odom`` (Odometry); odometry is buffered and interpolated
at each scan's stamp (a scan waits until odometry at or after its stamp has arrived, or until
``max_odom_wait`` s of newer scans have piled up, then the latest odometry is used and counted).
Publishes ``map`` (OccupancyGrid, MAP_QOS, frame "<ns>/map", after the first update and then
at most every ``map_publish_period`` s of scan time), ``pose`` (PoseWithCovarianceStamped in
"<ns>/map", after EVERY scan, stamped with that scan's stamp -- also for scans that were
dropped as malformed, from odometry), ``slam/status`` (DiagnosticStatus: n_eff, update_ms,
warnings and one counter per warning kind) and, in lockstep, a StepAck on /sim/step_ack once
a scan has been handled and its pose published.

Malformed input is logged once per kind, counted in the status and dropped; it never stops
the node or the lockstep handshake.
"""

from __future__ import annotations

import bisect
import math
import sys

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import LaserScan

from sar_common.messages import (
    grid_to_msg,
    quaternion_to_yaw,
    scan_to_clean,
    time_to_sec,
    yaw_to_quaternion,
)
from sar_common.motion import OdometryNoise, wrap_angle
from sar_common.qos import ACK_QOS, MAP_QOS, RELIABLE_QOS, sensor_qos
from sar_common.ros_utils import LockstepReady, run_node
from sar_common.validation import CleanScan, ScanValidationError
from sar_interfaces.msg import StepAck
from sar_slam.inverse_sensor_model import InverseSensorModel
from sar_slam.measurement_model import LikelihoodFieldModel
from sar_slam.particle_filter import ParticleFilterSlam, SlamConfig
from sar_slam.scan_matcher import ScanMatcherConfig

# name -> (default, description). Read once at start (read-only): the filter is built from them.
PARAMETERS: dict[str, tuple[object, str]] = {
    "particles": (30, "number of particles N (>= 1)"),
    "proposal": ("scan_match", "'scan_match' (GMapping improved proposal) or 'odometry' "
                               "(dissertation algorithm 3.2.1, motion model only)"),
    "alpha1": (0.05, "odometry noise: rotation from rotation (algorithm 3.3.1, >= 0)"),
    "alpha2": (0.01, "odometry noise: rotation from translation (>= 0)"),
    "alpha3": (0.05, "odometry noise: translation from translation (>= 0)"),
    "alpha4": (0.01, "odometry noise: translation from rotation (>= 0)"),
    "resolution": (0.05, "map cell size (m, > 0)"),
    "tile_size": (64, "cells per side of a copy-on-write map tile (>= 4)"),
    "laser_pose": ([0.0, 0.0, 0.0], "laser pose in the body frame [x (m), y (m), yaw (rad)]"),
    "max_range_used": (5.9, "returns beyond this range (m) only carve free space"),
    "linear_update": (0.5, "filter update after this translation since the last one (m)"),
    "angular_update": (0.3, "filter update after this rotation since the last one (rad)"),
    "temporal_update": (3.0, "filter update after this many s without one (<= 0: never)"),
    "resample_threshold": (0.5, "resample when N_eff < threshold * N (0..1)"),
    "likelihood_gain": (0.1, "exponent on the scan likelihood in the weights (> 0)"),
    "sigma_hit": (0.05, "likelihood field: end-point error std (m)"),
    "z_hit": (0.95, "likelihood field: weight of the hit Gaussian"),
    "z_rand": (0.05, "likelihood field: weight of random returns"),
    "max_dist": (0.5, "likelihood field: distance cap (m)"),
    "p_free": (0.4, "inverse sensor model P_free (eq. 3.15, < 0.5)"),
    "p_occ": (0.75, "inverse sensor model P_occ (eq. 3.15, > 0.5)"),
    "clear_no_return": (True, "no-return beams carve free space up to max_range_used "
                              "(false: eq. 3.15 prior for max-range readings)"),
    "match_linear_step": (0.05, "scan matcher initial translation step (m)"),
    "match_angular_step": (0.05, "scan matcher initial rotation step (rad)"),
    "match_iterations": (14, "scan matcher hill-climbing iterations"),
    "match_max_beams": (180, "end points used for matching and weighting"),
    "proposal_sigma_xy": (0.005, "std of the proposal Gaussian around the match (m)"),
    "proposal_sigma_theta": (0.002, "std of the proposal Gaussian around the match (rad)"),
    "min_match_score": (1.0, "mean per-beam log-likelihood gain needed to trust a match"),
    "max_odom_jump": (1.0, "odometry moving more than this between scans is ignored (m)"),
    "seed": (0, "seed of the filter's random generator (>= 0)"),
    "lockstep": (False, "reliable scan/odom QoS and a StepAck after every handled scan"),
    "start_at_odometry": (True, "begin at the odometry pose of the first scan: the odometry "
                                "frame starts at the robot's start pose, so a node restarted "
                                "mid-mission keeps the map frame (with a new, empty map)"),
    "map_publish_period": (1.0, "minimum scan-time interval between map publications (s)"),
    "odom_buffer": (5.0, "odometry kept for interpolation (s)"),
    "max_odom_wait": (0.3, "how long (s, scan time) a scan may wait for odometry at its stamp"),
}


def config_from_parameters(p: dict) -> SlamConfig:
    """The filter settings from the node's parameter values (raises ValueError if bad)."""
    lp = [float(v) for v in p["laser_pose"]]
    if len(lp) != 3:
        raise ValueError(f"laser_pose must have 3 values [x, y, yaw], got {lp}")
    return SlamConfig(
        particles=int(p["particles"]), proposal=str(p["proposal"]),
        noise=OdometryNoise(float(p["alpha1"]), float(p["alpha2"]), float(p["alpha3"]),
                            float(p["alpha4"])),
        resolution=float(p["resolution"]), tile_size=int(p["tile_size"]),
        laser_pose=(lp[0], lp[1], lp[2]), max_range_used=float(p["max_range_used"]),
        linear_update=float(p["linear_update"]), angular_update=float(p["angular_update"]),
        temporal_update=float(p["temporal_update"]),
        resample_threshold=float(p["resample_threshold"]),
        likelihood_gain=float(p["likelihood_gain"]), max_odom_jump=float(p["max_odom_jump"]),
        sensor=InverseSensorModel(p_free=float(p["p_free"]), p_occ=float(p["p_occ"]),
                                  clear_no_return=bool(p["clear_no_return"])),
        likelihood=LikelihoodFieldModel(sigma=float(p["sigma_hit"]), z_hit=float(p["z_hit"]),
                                        z_rand=float(p["z_rand"]),
                                        max_dist=float(p["max_dist"])),
        matcher=ScanMatcherConfig(
            linear_step=float(p["match_linear_step"]),
            angular_step=float(p["match_angular_step"]),
            iterations=int(p["match_iterations"]), max_beams=int(p["match_max_beams"]),
            proposal_sigma_xy=float(p["proposal_sigma_xy"]),
            proposal_sigma_theta=float(p["proposal_sigma_theta"]),
            min_score_per_beam=float(p["min_match_score"])),
    )


class OdometryBuffer:
    """Time-ordered odometry poses with linear interpolation (angles on the circle)."""

    def __init__(self, horizon: float) -> None:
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


class SlamNode(Node):
    """Particle-filter SLAM for one robot; runs as "slam" in the robot's namespace."""

    def __init__(self, **kwargs) -> None:
        super().__init__("slam", **kwargs)
        values = {}
        for name, (default, text) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text,
                                                                      read_only=True))
            values[name] = self.get_parameter(name).value
        self.config = config_from_parameters(values)
        seed = int(values["seed"])
        if seed < 0:
            raise ValueError(f"seed must be >= 0, got {seed}")
        self.lockstep = bool(values["lockstep"])
        self.map_period = float(values["map_publish_period"])
        self.max_odom_wait = float(values["max_odom_wait"])
        self.start_at_odometry = bool(values["start_at_odometry"])
        self._rng = np.random.default_rng(seed)
        self.filter: ParticleFilterSlam | None = None   # built at the first scan
        self.odom = OdometryBuffer(float(values["odom_buffer"]))
        ns = self.get_namespace().strip("/")
        self.frame = f"{ns}/map" if ns else "map"
        self.counts: dict[str, int] = {}
        self._logged: set[str] = set()
        self._pending: list[tuple[float, LaserScan]] = []
        self._last_map_t = -math.inf
        self._last_status = None

        qos = sensor_qos(self.lockstep)
        self.map_pub = self.create_publisher(OccupancyGrid, "map", MAP_QOS)
        self.pose_pub = self.create_publisher(PoseWithCovarianceStamped, "pose", RELIABLE_QOS)
        self.status_pub = self.create_publisher(DiagnosticStatus, "slam/status", RELIABLE_QOS)
        self.ack_pub = (self.create_publisher(StepAck, "/sim/step_ack", ACK_QOS)
                        if self.lockstep else None)
        self.ready = (LockstepReady(self, self.ack_pub, ["scan", "odom"])
                      if self.lockstep else None)
        self.create_subscription(Odometry, "odom", self.on_odom, qos)
        self.create_subscription(LaserScan, "scan", self.on_scan, qos)
        self.get_logger().info(
            f"SLAM with {self.config.particles} particles, proposal {self.config.proposal}, "
            f"resolution {self.config.resolution} m, frame {self.frame}, "
            f"lockstep {self.lockstep}")

    # -- bookkeeping ----------------------------------------------------------------------------
    def _warn(self, kind: str, detail: str) -> None:
        self.counts[kind] = self.counts.get(kind, 0) + 1
        if kind not in self._logged:
            self._logged.add(kind)
            self.get_logger().warning(f"{detail} (further '{kind}' counted in slam/status)")

    # -- callbacks ------------------------------------------------------------------------------
    def on_odom(self, msg: Odometry) -> None:
        p = msg.pose.pose
        pose = np.array([p.position.x, p.position.y, quaternion_to_yaw(p.orientation)])
        t = time_to_sec(msg.header.stamp)
        if not (np.all(np.isfinite(pose)) and math.isfinite(t)):
            self._warn("bad_odometry", "dropped odometry with non-finite values")
            return
        if not self.odom.add(t, pose):
            self._warn("out_of_order_odometry", f"dropped odometry stamped {t:.3f} s, not after "
                                                f"the latest {self.odom.latest:.3f} s")
            return
        self._drain()

    def on_scan(self, msg: LaserScan) -> None:
        t = time_to_sec(msg.header.stamp)
        self._pending.append((t, msg))
        self._pending.sort(key=lambda item: item[0])
        self._drain()

    def _drain(self) -> None:
        """Handle pending scans whose odometry is available (or waited for long enough)."""
        while self._pending:
            t, msg = self._pending[0]
            latest = self.odom.latest
            newest_scan = self._pending[-1][0]
            if latest is None or latest < t:
                if newest_scan - t < self.max_odom_wait:
                    return  # odometry for this stamp is probably on its way
                self._warn("odometry_late", f"no odometry at scan stamp {t:.3f} s; using the "
                                            "latest available")
            self._pending.pop(0)
            self.handle_scan(t, msg)

    def handle_scan(self, t: float, msg: LaserScan) -> None:
        if self.ready is not None:
            self.ready.stop()
        odom = self.odom.at(t)
        if odom is None:
            odom = np.zeros(3)
        scan: CleanScan | None = None
        try:
            scan = scan_to_clean(msg)
        except ScanValidationError as e:
            self._warn("bad_scan", f"dropped scan stamped {t:.3f} s: {e}")
        if scan is not None and scan.n_invalid:
            self.counts["invalid_beams"] = self.counts.get("invalid_beams", 0) + scan.n_invalid
            if "invalid_beams" not in self._logged:
                self._logged.add("invalid_beams")
                self.get_logger().warning(
                    f"scan stamped {t:.3f} s has {scan.n_invalid} NaN/negative/short ranges; "
                    "they are ignored (counted in slam/status)")
        warned = scan is None
        updated = False
        if self.filter is None and scan is not None:
            start = odom.copy() if self.start_at_odometry else None
            if start is not None and np.hypot(start[0], start[1]) > 0.05:
                self.get_logger().info(
                    f"starting at odometry pose ({start[0]:.2f}, {start[1]:.2f}, "
                    f"{start[2]:.2f}): keeping the {self.frame} frame, new map")
            self.filter = ParticleFilterSlam(self.config, self._rng, initial_pose=start)
        if scan is not None:
            try:
                est = self.filter.process(t, odom, scan)
            except (ValueError, FloatingPointError) as e:  # never let one scan stop the node
                self._warn("filter_error", f"scan stamped {t:.3f} s could not be used: {e}")
                scan, warned = None, True
            else:
                if est.warning:
                    self._warn(est.warning, f"scan stamped {t:.3f} s: {est.warning}")
                    warned = True
                pose, cov, updated = est.pose, est.covariance, est.updated
        if scan is None:
            if self.filter is None:
                pose, cov = odom, np.zeros((3, 3))
            else:
                pose, cov = self.filter.odometry_estimate(odom)
        self.publish_pose(msg, pose, cov)
        if updated and (t - self._last_map_t >= self.map_period
                        or self._last_map_t == -math.inf):
            self.publish_map(msg)
            self._last_map_t = t
        if updated or warned:
            self.publish_status()
        if self.ack_pub is not None:
            ack = StepAck()
            ack.node = self.get_fully_qualified_name()
            ack.step = 0
            ack.stamp = msg.header.stamp
            self.ack_pub.publish(ack)

    # -- output ---------------------------------------------------------------------------------
    def publish_pose(self, scan: LaserScan, pose: np.ndarray, cov: np.ndarray) -> None:
        out = PoseWithCovarianceStamped()
        out.header.stamp = scan.header.stamp
        out.header.frame_id = self.frame
        out.pose.pose.position.x = float(pose[0])
        out.pose.pose.position.y = float(pose[1])
        out.pose.pose.orientation = yaw_to_quaternion(float(pose[2]))
        c = np.zeros((6, 6))
        c[np.ix_([0, 1, 5], [0, 1, 5])] = cov
        c[2, 2] = c[3, 3] = c[4, 4] = 1e6  # z, roll, pitch: not estimated
        out.pose.covariance = [float(v) for v in c.ravel()]
        self.pose_pub.publish(out)

    def publish_map(self, scan: LaserScan) -> None:
        occ, meta = self.filter.map(self.frame)
        self.map_pub.publish(grid_to_msg(occ, meta, scan.header.stamp))

    def publish_status(self) -> None:
        f = self.filter
        if f is None:  # no usable scan yet: only the node's own counters
            st = DiagnosticStatus(level=DiagnosticStatus.WARN, name=self.get_fully_qualified_name(),
                                  message="waiting for a usable scan")
            st.values = [KeyValue(key=f"warn_{k}", value=str(v))
                         for k, v in sorted(self.counts.items())]
            self.status_pub.publish(st)
            return
        warnings = dict(self.counts)
        for k, v in f.warnings.items():
            warnings[k] = max(warnings.get(k, 0), v)
        total = sum(v for k, v in warnings.items() if k != "invalid_beams")
        st = DiagnosticStatus()
        st.level = DiagnosticStatus.WARN if total else DiagnosticStatus.OK
        st.name = f"{self.get_fully_qualified_name()}"
        st.message = f"{f.n_updates} updates, {total} warnings"
        last_ms = f.update_times_ms[-1] if f.update_times_ms else 0.0
        values = {"n_eff": f"{f.n_eff:.2f}", "update_ms": f"{last_ms:.2f}",
                  "warnings": str(total), "updates": str(f.n_updates),
                  "particles": str(self.config.particles),
                  "map_memory_mb": f"{f.memory_bytes() / 1e6:.2f}"}
        values.update({f"warn_{k}": str(v) for k, v in sorted(warnings.items())})
        st.values = [KeyValue(key=k, value=v) for k, v in values.items()]
        self.status_pub.publish(st)


def main(args=None) -> int:
    return run_node(SlamNode, "slam", args)


if __name__ == "__main__":
    sys.exit(main())
