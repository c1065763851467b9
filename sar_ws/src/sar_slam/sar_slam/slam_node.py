"""SlamNode: the ROS adapter around sar_slam.particle_filter (one per robot namespace rK).

Subscribes ``scan`` (LaserScan) and ``odom`` (Odometry); odometry is buffered and interpolated
at each scan's stamp (a scan waits until odometry at or after its stamp has arrived, or until
``max_odom_wait`` s of newer scans have piled up, then the latest odometry is used and counted).
Publishes ``map`` (OccupancyGrid, MAP_QOS, frame "<ns>/map", after the first update and then
at most every ``map_publish_period`` s of scan time), ``pose`` (PoseWithCovarianceStamped in
"<ns>/map", after EVERY scan, stamped with that scan's stamp -- also for scans that were
dropped as malformed, from odometry), ``slam/status`` (DiagnosticStatus: n_eff, update_ms,
warnings and one counter per warning kind) and, in lockstep, a StepAck on /sim/step_ack once
a scan has been handled and its pose published; an update's map integration, the map and the
status follow the ack (nothing in the step waits for them).

Malformed input is logged once per kind, counted in the status and dropped; it never stops
the node or the lockstep handshake. The rules live in `slam_inputs.SlamInputs` (the
experiments' in-process runner calls the same component); messages convert in
`slam_messages`.
"""

from __future__ import annotations

import sys

from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import LaserScan

from sar_common.messages import ns_to_time
from sar_common.motion import OdometryNoise
from sar_common.qos import ACK_QOS, MAP_QOS, RELIABLE_QOS, sensor_qos
from sar_common.ros_utils import LockstepReady, run_node
from sar_interfaces.msg import StepAck
from sar_slam.inverse_sensor_model import InverseSensorModel
from sar_slam.measurement_model import LikelihoodFieldModel
from sar_slam.particle_filter import SlamConfig
from sar_slam.scan_matcher import ScanMatcherConfig
from sar_slam.slam_inputs import OdometryBuffer, SlamInputs, SlamStep
from sar_slam.slam_messages import OUTPUT_TOPICS, SlamPort

__all__ = ["PARAMETERS", "OdometryBuffer", "SlamNode", "config_from_parameters",
           "inputs_from_parameters", "main"]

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
    "recovery": (False, "detect poor updates (warn_poor_update) and act on them (wide "
                        "search, recovery_particles); ./sar slam turns it on"),
    "recovery_particles": (0, "particles after a poor update (0 = 2 x particles)"),
    "recovery_updates": (10, "updates a recovery lasts after the last poor one (>= 0)"),
    "poor_match_fraction": (0.5, "an update is poor when fewer particles than this fraction "
                                 "match (0..1)"),
    "collapse_fraction": (0.05, "... or when N_eff < this fraction of N (0..1)"),
    "poor_gain_ratio": (0.75, "... or when the best match's per-beam gain < this ratio of "
                              "the median of the last 20 good updates"),
    "wide_search": (4.0, "failed matches are retried with initial steps this many times "
                         "larger (0: no retry)"),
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
        recovery=bool(p["recovery"]), recovery_particles=int(p["recovery_particles"]),
        recovery_updates=int(p["recovery_updates"]),
        poor_match_fraction=float(p["poor_match_fraction"]),
        collapse_fraction=float(p["collapse_fraction"]),
        poor_gain_ratio=float(p["poor_gain_ratio"]), wide_search=float(p["wide_search"]),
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


# Published before the lockstep ack / after the update's deferred map integration.
_CHAIN_OUTPUTS = frozenset({"pose"})
_LATER_OUTPUTS = OUTPUT_TOPICS - _CHAIN_OUTPUTS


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
        self.lockstep = bool(values["lockstep"])
        ns = self.get_namespace().strip("/")
        log = self.get_logger()
        self.inputs = inputs_from_parameters(values, f"{ns}/map" if ns else "map",
                                             warn=log.warning, info=log.info, defer_map=True)
        self.port = SlamPort(self.inputs)
        self.frame = self.inputs.frame

        qos = sensor_qos(self.lockstep)
        self.pubs = {"map": self.create_publisher(OccupancyGrid, "map", MAP_QOS),
                     "pose": self.create_publisher(PoseWithCovarianceStamped, "pose",
                                                   RELIABLE_QOS),
                     "slam/status": self.create_publisher(DiagnosticStatus, "slam/status",
                                                          RELIABLE_QOS)}
        self.ack_pub = (self.create_publisher(StepAck, "/sim/step_ack", ACK_QOS)
                        if self.lockstep else None)
        self.ready = (LockstepReady(self, self.ack_pub, ["scan", "odom"])
                      if self.lockstep else None)
        # raw, both: 10 a second, read without building the message's Python objects
        self.create_subscription(Odometry, "odom", self.on_odom, qos, raw=True)
        self.create_subscription(LaserScan, "scan", self.on_scan, qos, raw=True)
        log.info(
            f"SLAM with {self.config.particles} particles, proposal {self.config.proposal}, "
            f"resolution {self.config.resolution} m, frame {self.frame}, "
            f"lockstep {self.lockstep}")

    @property
    def filter(self):
        return self.inputs.filter

    @property
    def counts(self) -> dict[str, int]:
        return self.inputs.counts

    def on_odom(self, msg: Odometry | bytes) -> None:
        self._publish(self.port.on_odom(msg))

    def on_scan(self, msg: LaserScan | bytes) -> None:
        self._publish(self.port.on_scan(msg))

    def _publish(self, steps: list[SlamStep]) -> None:
        name = self.get_fully_qualified_name()
        for step in steps:
            if self.ready is not None:
                self.ready.stop()
            for topic, msg in self.port.outputs(step, name, _CHAIN_OUTPUTS):
                self.pubs[topic].publish(msg)
            if self.ack_pub is not None:
                self.ack_pub.publish(StepAck(node=name, step=0, stamp=ns_to_time(step.stamp_ns)))
        # The explorer's decision and the next step wait for the pose and ack only; the map
        # integration of the update (about a third of it) runs while they do.
        self.inputs.settle()
        for step in steps:
            for topic, msg in self.port.outputs(step, name, _LATER_OUTPUTS):
                self.pubs[topic].publish(msg)


def inputs_from_parameters(p: dict, frame: str, warn=None, info=None,
                           defer_map: bool = False) -> SlamInputs:
    """The SLAM component from the node's parameter values (raises ValueError if bad)."""
    extra = {k: f for k, f in (("warn", warn), ("info", info)) if f is not None}
    return SlamInputs(config_from_parameters(p), int(p["seed"]), frame,
                      start_at_odometry=bool(p["start_at_odometry"]), defer_map=defer_map,
                      map_period=float(p["map_publish_period"]),
                      max_odom_wait=float(p["max_odom_wait"]),
                      odom_buffer=float(p["odom_buffer"]), **extra)


def main(args=None) -> int:
    return run_node(SlamNode, "slam", args)


if __name__ == "__main__":
    sys.exit(main())
