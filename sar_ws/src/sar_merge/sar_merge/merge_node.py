"""Ground-station map-merging node (``merge``): fuses the maps the radio delivered.

Subscribes ``/ground/rK/map`` for every robot in ``robot_ids`` and every robot discovered
from the graph (topics matching ``/ground/<id>/map``). Every ``merge_period`` seconds of sim
time, if a map changed, it re-estimates the pairwise transforms that involve changed maps
(:func:`sar_merge.merger.estimate_transform`), places every robot in the global frame (the
reference robot's map frame) via the most confident chain (:mod:`sar_merge.multi_robot`) and
publishes:

* ``/ground/merged_map`` (OccupancyGrid, frame ``global``, MAP_QOS),
* ``/ground/alignments`` (sar_interfaces/MapAlignmentArray, with accepted/rejected counters),
* ``/ground/rK/global_map`` (the merged map in robot K's own frame ``rK/map``, MAP_QOS).

Grids larger than ``max_grid_dim`` / ``max_cells`` are refused (logged once, dropped).
In lockstep it acknowledges every /clock tick on ``/sim/step_ack`` after handling it,
including a merge run at that tick.
"""

from __future__ import annotations

import re
import sys

import numpy as np
from nav_msgs.msg import OccupancyGrid
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterUninitializedException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg

from sar_common.messages import grid_to_msg, msg_to_grid, ns_to_time, time_to_sec
from sar_common.qos import CLOCK_QOS, MAP_QOS, RELIABLE_QOS
from sar_common.ros_utils import (
    LockstepReady,
    declare_parameters_from,
    report_unknown_parameters,
    run_node,
)
from sar_common.validation import GridValidationError, validate_grid_values
from sar_interfaces.msg import MapAlignment, MapAlignmentArray, StepAck
from sar_merge.ground_station import GroundStation, MergeOutput

GROUND_MAP = re.compile(r"^/ground/([A-Za-z][A-Za-z0-9_]*)/map$")

DEFAULTS = {
    "robot_ids": ["r1"],
    "reference_robot": "r1",
    "global_frame": "global",
    "discover_robots": True,
    "discovery_period": 2.0,
    "merge_period": 5.0,
    "lockstep": False,
    "input_lag": 1.0,
    "merge_latency": 2.0,
    "remerge_growth": 0.1,
    "max_grid_dim": 4096,
    "max_cells": 16_000_000,
    "fusion_mode": "weighted",
    "keypoints": "hybrid",
    "unknown_as": "free",
    "area_binarisation": "filled",
    "sift_ratio": 0.85,
    "max_work_dim": 256,
    "ransac_iterations": 3000,
    "inlier_tolerance": 3.0,
    "agreement_tolerance": 1.5,
    "min_overlap_cells": 400,
    "min_kappa": 0.8,
    "ambiguity_ratio": 0.5,
    "symmetry_step_deg": 30.0,
    "correlation": True,
    "correlation_step_deg": 3.0,
    "correlation_max_dim": 128,
    "seed": 0,
    "same_translation": 0.3,
    "same_rotation": float(np.deg2rad(3.0)),
    "replace_margin": 0.1,
}
DESCRIPTIONS = {
    "robot_ids": "robots whose /ground/<id>/map is subscribed from the start",
    "reference_robot": "robot whose map frame is the global frame",
    "global_frame": "frame_id of /ground/merged_map and the alignments' target frame",
    "discover_robots": "also subscribe /ground/<id>/map topics found in the graph",
    "discovery_period": "seconds (wall clock) between graph scans for new robots",
    "merge_period": "minimum sim-time seconds between merges (only when a map changed)",
    "lockstep": "acknowledge every /clock tick on /sim/step_ack after handling it",
    "input_lag": "lockstep: a map stamped t is merged at the first tick >= t + input_lag (s); "
                 "makes the result independent of message delivery times",
    "merge_latency": "lockstep: a merge started at tick t runs in a worker thread and is "
                     "published at the first tick >= t + merge_latency (s), so the robots "
                     "do not wait for it; 0 = computed and published within the tick",
    "remerge_growth": "re-estimate a robot's transforms only when its map holds this fraction "
                      "more known cells than at their last estimate (fusion always uses the "
                      "newest maps); 0 = on every change",
    "max_grid_dim": "incoming grids with a side above this many cells are refused",
    "max_cells": "incoming grids with more cells than this are refused",
    "fusion_mode": "eq. 4.49 'weighted' (alpha/beta by robot noise) or 'logodds' (sum)",
    "keypoints": "'hybrid' (SIFT + area, dissertation 4.2), 'sift' or 'area'",
    "unknown_as": "how unknown cells are drawn for SIFT: 'free' or 'grey'",
    "area_binarisation": "'filled' (enclosed not-free regions as blobs) or 'occupied'",
    "sift_ratio": "Lowe ratio test for SIFT matches (0..1)",
    "max_work_dim": "keypoints and RANSAC run on grids shrunk to this many cells per side",
    "ransac_iterations": "two-point RANSAC hypotheses per pair",
    "inlier_tolerance": "RANSAC inlier distance (cells at working resolution)",
    "agreement_tolerance": "verification: distance (cells) within which classes agree",
    "min_overlap_cells": "verification: fewer cells known in both maps = no overlap",
    "min_kappa": "verification: chance-corrected agreement needed to accept (0..1)",
    "ambiguity_ratio": "reject when a different transform reaches this share of evidence",
    "symmetry_step_deg": "rotations (deg steps) tried to detect symmetric places, 0 = off",
    "correlation": "hybrid: also search rotation x translation by map correlation for "
                   "candidates (needed on missions' SLAM maps, where keypoints rarely match)",
    "correlation_step_deg": "correlation search: rotation step (deg)",
    "correlation_max_dim": "correlation search runs on grids shrunk to this many cells per side",
    "seed": "RANSAC/ICP seed (runs repeat exactly)",
    "same_translation": "stability: new transform within this (m) of the published = same",
    "same_rotation": "stability: new transform within this (rad) of the published = same",
    "replace_margin": "stability: a different transform must be this much more confident",
    # declared with a double-array type (a one-element default cannot say "empty")
    "robot_noise": "range-noise level per robot, same order as robot_ids, for the eq. 4.49 "
                   "reliability weights; [0.0] or fewer entries = equal",
    "known_starts": "unlimited communication (dissertation 5.2, fig. 5.9): start poses "
                    "[x, y, yaw] per robot of robot_ids in one world frame; the maps are "
                    "fused with them instead of keypoint merging (unset = estimate)",
}


class MergeNode(Node):
    """The ground station's merger (node name ``merge``)."""

    def __init__(self, **kwargs):
        super().__init__("merge", **kwargs)
        p = declare_parameters_from(self, DEFAULTS, DESCRIPTIONS)
        self.declare_parameter(
            "robot_noise", [0.0],
            ParameterDescriptor(
                type=ParameterType.PARAMETER_DOUBLE_ARRAY,
                description=DESCRIPTIONS["robot_noise"]))
        self.declare_parameter(
            "known_starts", Parameter.Type.DOUBLE_ARRAY,
            ParameterDescriptor(type=ParameterType.PARAMETER_DOUBLE_ARRAY, read_only=True,
                                description=DESCRIPTIONS["known_starts"]))
        report_unknown_parameters(self)
        self.p = p
        noise = list(self.get_parameter("robot_noise").value)
        try:
            known = list(self.get_parameter("known_starts").value)
        except ParameterUninitializedException:
            known = []
        ids = list(p["robot_ids"])
        # the store, the merge schedule and the merge itself, shared with mission_core
        self.station = GroundStation(p, noise, background=True, known_starts=known)
        self.reference = self.station.reference
        self.global_frame = self.station.global_frame
        self.merge_period = self.station.merge_period
        self.lockstep = bool(p["lockstep"])
        self._logged: set[str] = set()
        self.dropped_maps = 0   # malformed or oversized maps refused
        self.merged_pub = self.create_publisher(OccupancyGrid, "/ground/merged_map", MAP_QOS)
        self.align_pub = self.create_publisher(MapAlignmentArray, "/ground/alignments",
                                               MAP_QOS)
        self.global_pubs: dict[str, object] = {}
        self.map_subs: dict[str, object] = {}
        for rid in ids + [self.reference]:
            self._add_robot(rid)
        if self.lockstep:
            self.ack_pub = self.create_publisher(StepAck, "/sim/step_ack", RELIABLE_QOS)
            # Ready once the relay's map publishers are matched too: a map handed over at
            # the first steps must not wait for discovery (a mission once merged 4.4 s
            # later when two ran at once, and the whole mission parted from its repeat).
            # ... and once the relay has subscribed to the outputs: a publisher created or
            # matched only when the first merge is handed out reached the relay after
            # discovery, 0.4-2.6 s of sim time later depending on load (two missions at once
            # parted from their repeats).
            outputs = ["/ground/alignments"] + [global_map_topic(r) for r in ids]
            self.ready = LockstepReady(
                self, self.ack_pub, ["/clock"] + [f"/ground/{r}/map" for r in ids],
                condition=lambda: all(self.count_subscribers(t) > 0 for t in outputs))
            self.clock_sub = self.create_subscription(ClockMsg, "/clock", self.on_clock,
                                                      CLOCK_QOS)
        else:
            self.merge_timer = self.create_timer(0.5, self.on_merge_timer)
        if p["discover_robots"]:
            self.discovery_timer = self.create_timer(
                float(p["discovery_period"]), self.on_discovery_timer,
                clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.get_logger().info(
            f"merging maps of {sorted(self.map_subs)} into '{self.global_frame}' "
            f"(reference {self.reference}, every {self.merge_period} s)")

    # ---- robots and maps -------------------------------------------------------------
    def _add_robot(self, rid: str) -> None:
        if rid in self.map_subs:
            return
        self.station.add_robot(rid)
        self.map_subs[rid] = self.create_subscription(
            OccupancyGrid, f"/ground/{rid}/map", lambda msg, r=rid: self.on_map(r, msg),
            MAP_QOS)
        # its global map's publisher now, not at the first merge that places it, so that the
        # relay is matched to it before the mission starts
        self._global_pub(global_map_topic(rid))

    def _global_pub(self, topic: str):
        if topic not in self.global_pubs:
            self.global_pubs[topic] = self.create_publisher(OccupancyGrid, topic, MAP_QOS)
        return self.global_pubs[topic]

    def _log_once(self, key: str, text: str) -> None:
        if key not in self._logged:
            self._logged.add(key)
            self.get_logger().warning(text)

    def on_discovery_timer(self) -> None:
        for name, _types in self.get_topic_names_and_types():
            m = GROUND_MAP.match(name)
            if m and m.group(1) not in self.map_subs:
                self.get_logger().info(f"discovered robot {m.group(1)} ({name})")
                self._add_robot(m.group(1))

    def on_map(self, rid: str, msg: OccupancyGrid) -> None:
        try:
            self.station.add_map(rid, *map_input(msg, self.p))
        except GridValidationError as e:
            self.dropped_maps += 1
            self._log_once(f"{rid}:{type(e).__name__}:{str(e)[:40]}",
                           f"dropping map of {rid}: {e}")

    @property
    def maps(self) -> dict:
        """Robot id -> (grid, meta) of the maps taken into the store."""
        return self.station.maps

    @property
    def pending_maps(self) -> int:
        """Lockstep: maps received and not yet input_lag old."""
        return self.station.pending_maps

    @property
    def last_merge(self) -> float | None:
        """Sim time (s) the last merge started at."""
        return self.station.last_merge

    # ---- merging ---------------------------------------------------------------------
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def on_merge_timer(self) -> None:
        self.handle_tick(self._now())

    def on_clock(self, msg: ClockMsg) -> None:
        self.ready.stop()
        self.handle_tick(time_to_sec(msg.clock))
        self.ack_pub.publish(StepAck(node=self.get_fully_qualified_name(), step=0,
                                     stamp=msg.clock))

    def handle_tick(self, now: float) -> None:
        """Let the station merge if due, then publish what a finished merge produced."""
        out = self.station.tick(now)
        if out is not None:
            self.publish_output(out)

    def publish_output(self, out: MergeOutput) -> None:
        """Alignments, the merged map and every placed robot's global map, stamped with the
        tick they are published at."""
        for a, b, accepted, reason in out.pairs:
            self.get_logger().debug(f"{a}<-{b}: accepted={accepted} {reason}")
        for e in out.errors:
            self._log_once(f"fusion:{e[:40]}", f"cannot fuse: {e}")
        for topic, msg in output_messages(out, self.global_frame):
            if topic == "/ground/alignments":
                self.align_pub.publish(msg)
            elif topic == "/ground/merged_map":
                self.merged_pub.publish(msg)
            else:
                self._global_pub(topic).publish(msg)
        placed = sorted(out.per_robot) or sorted(
            k for k, a in out.alignments.items() if a.accepted)
        self.get_logger().info(
            f"merge of t={out.started:.1f}s at t={out.stamp:.1f}s: {len(out.pairs)} pairs, "
            f"placed {placed}, {out.seconds:.2f} s")

    def destroy_node(self) -> None:
        self.station.close()
        super().destroy_node()



def map_input(msg: OccupancyGrid, p: dict) -> tuple[float, np.ndarray, object]:
    """(stamp s, grid, meta) of a robot map for the station; raises GridValidationError for
    a malformed one or one above ``max_grid_dim`` / ``max_cells``."""
    grid, meta = msg_to_grid(msg, int(p["max_grid_dim"]), int(p["max_cells"]))
    validate_grid_values(grid)
    return time_to_sec(msg.header.stamp), grid, meta


def output_messages(out: MergeOutput, global_frame: str) -> list[tuple[str, object]]:
    """(topic, message) of one merge output, in publication order: /ground/alignments, the
    merged map, each placed robot's /ground/rK/global_map; stamped with the tick (exact ns).
    The node and the in-process runner publish through this."""
    stamp = ns_to_time(int(round(out.stamp * 1e9)))
    msgs: list[tuple[str, object]] = [("/ground/alignments", alignments_msg(
        out.alignments, stamp, global_frame, out.accepted_count, out.rejected_count))]
    if out.merged is not None:
        msgs.append(("/ground/merged_map", grid_to_msg(*out.merged, stamp)))
    for rid, (occ_k, meta_k) in out.per_robot.items():
        msgs.append((global_map_topic(rid), grid_to_msg(occ_k, meta_k, stamp)))
    return msgs


def global_map_topic(rid: str) -> str:
    """The ground station's map of robot `rid` in the global frame (the relay hands it on)."""
    return f"/ground/{rid}/global_map"


def alignments_msg(alignments: dict, stamp, global_frame: str, accepted: int,
                   rejected: int) -> MapAlignmentArray:
    """/ground/alignments: every robot's Alignment (sar_merge.multi_robot) as a MapAlignment
    from ``rK/map`` into `global_frame`, with the running accepted / rejected counts."""
    msg = MapAlignmentArray()
    msg.header.stamp = stamp
    msg.header.frame_id = global_frame
    for rid in sorted(alignments):
        a = alignments[rid]
        m = MapAlignment()
        m.header.stamp = stamp
        m.header.frame_id = global_frame
        m.robot_id = rid
        m.source_frame = f"{rid}/map"
        m.target_frame = global_frame
        m.x, m.y, m.theta = float(a.x), float(a.y), float(a.theta)
        m.confidence = float(a.confidence)
        m.inlier_count = int(a.inliers)
        m.method = a.method
        m.accepted = bool(a.accepted)
        m.reason = a.reason
        msg.alignments.append(m)
    msg.merges_accepted = int(accepted)
    msg.merges_rejected = int(rejected)
    return msg


def main(args=None) -> int:
    return run_node(MergeNode, "merge", args)


if __name__ == "__main__":
    sys.exit(main())
