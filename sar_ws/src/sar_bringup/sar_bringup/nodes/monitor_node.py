"""Mission monitor node: judges the mission against ground truth and writes the report (the
rules live in `sar_bringup.mission.monitor.MissionMonitor`).

Evaluation only: it is the one node besides the simulator that reads the `world` frame.
Publishes /mission/status (sar_interfaces/MissionStatus) once per simulated second and on
every state change; when the mission ends (a victim reached, or the time limit) it writes
report.json and report.png into `report_dir`.
"""

from __future__ import annotations

import os
import sys
import time
from pathlib import Path

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from sar_bringup.mission.monitor import ABORTED, RUNNING, Alignment, MissionMonitor
from sar_bringup.mission.report import render_report, write_report_json
from sar_common.messages import MessageReadError, msg_to_grid, stamped_pose_of, time_to_sec
from sar_common.qos import CLOCK_QOS, MAP_QOS, RELIABLE_QOS, SCAN_QOS
from sar_common.ros_utils import declare_parameters_from, report_unknown_parameters, run_node
from sar_common.validation import GridValidationError
from sar_interfaces.msg import (
    ExplorerStatus,
    MapAlignmentArray,
    MissionStatus,
    RadioGraph,
    VictimDetection,
)

# lockstep: every tick, in order (a keep-last-1 clock skips ticks under load)
TICK_QOS = RELIABLE_QOS.__class__(depth=100, reliability=RELIABLE_QOS.reliability,
                                  durability=RELIABLE_QOS.durability,
                                  history=RELIABLE_QOS.history)
STREAM_QOS = SCAN_QOS.__class__(depth=50, reliability=SCAN_QOS.reliability,
                                durability=SCAN_QOS.durability, history=SCAN_QOS.history)

DEFAULTS = {
    "robot_ids": ["r1"],
    "reference_robot": "r1",
    "time_limit": 600.0,
    "report_dir": "",
    "victims_xy": [0.0],            # flat [x1, y1, x2, y2, ...] in world, for the report
    "coverage_period": 2.0,
    "trajectory_period": 0.5,
    "search_range": 3.0,
    "lockstep": False,
}
DESCRIPTIONS = {
    "robot_ids": "robots of the team, e.g. [r1, r2, r3]",
    "reference_robot": "robot whose map frame is the merged 'global' frame",
    "lockstep": "reliable /clock (no tick skipped) and ground truth, and the report waits "
                "for every robot's ground truth of the end step, so a lockstep mission's "
                "report does not depend on delivery timing",
    "time_limit": "mission time limit (s of sim time)",
    "report_dir": "folder for report.json and report.png (empty: no report files)",
    "victims_xy": "true victim positions in world, flattened x, y pairs (m); report only",
    "coverage_period": "how often coverage is recomputed (s of sim time)",
    "trajectory_period": "sampling period of the ground-truth path for the report (s)",
    "search_range": "victim sensor range (m): the report's search coverage and redundant "
                    "search along the true paths",
}


class MonitorNode(Node):
    """ROS adapter of `sar_bringup.mission.monitor.MissionMonitor`: messages in, the status
    topic and the report files out; in lockstep the report waits (5 wall s at most) for every
    robot's ground truth of the end step."""

    def __init__(self, **kwargs):
        super().__init__("monitor", **kwargs)
        p = declare_parameters_from(self, DEFAULTS, DESCRIPTIONS)
        report_unknown_parameters(self)
        self.robot_ids = list(p["robot_ids"])
        self.report_dir = p["report_dir"]
        xy = list(p["victims_xy"])
        self.victims = [(xy[i], xy[i + 1]) for i in range(0, len(xy) - 1, 2)]
        self.monitor = MissionMonitor(self.robot_ids, p["reference_robot"],
                                      float(p["time_limit"]), float(p["coverage_period"]),
                                      float(p["trajectory_period"]),
                                      search_range=float(p["search_range"]))
        self.report_written = False
        self.lockstep = bool(p["lockstep"])
        self._finish_timer = None
        self._finish_deadline: float | None = None   # wall time the report waits until
        self._clock_stamp = Time()

        self.pub = self.create_publisher(MissionStatus, "/mission/status", RELIABLE_QOS)
        stream = RELIABLE_QOS if self.lockstep else STREAM_QOS
        self.create_subscription(Clock, "/clock", self.on_clock,
                                 TICK_QOS if self.lockstep else CLOCK_QOS)
        self.create_subscription(OccupancyGrid, "/sim/world_map", self.on_world, MAP_QOS)
        self.create_subscription(OccupancyGrid, "/ground/merged_map", self.on_merged, MAP_QOS)
        self.create_subscription(MapAlignmentArray, "/ground/alignments", self.on_alignments,
                                 RELIABLE_QOS)
        self.create_subscription(RadioGraph, "/sim/radio", self.on_radio, RELIABLE_QOS)
        self.create_subscription(DiagnosticStatus, "/sim/status", self.on_sim_status,
                                 RELIABLE_QOS)
        for rid in self.robot_ids:
            ns = f"/{rid}"
            # Best effort matches both the lockstep (reliable) and free-running publishers.
            # Raw: 10 a second per robot each, read without building the message objects.
            self.create_subscription(Odometry, f"{ns}/ground_truth",
                                     lambda m, r=rid: self.on_ground_truth(r, m), stream,
                                     raw=True)
            self.create_subscription(PoseWithCovarianceStamped, f"{ns}/pose",
                                     lambda m, r=rid: self.on_pose(r, m), stream, raw=True)
            self.create_subscription(VictimDetection, f"{ns}/victim",
                                     lambda m, r=rid: self.on_victim(r, m), RELIABLE_QOS)
            self.create_subscription(OccupancyGrid, f"{ns}/map",
                                     lambda m, r=rid: self.on_map(r, m), MAP_QOS)
            self.create_subscription(ExplorerStatus, f"{ns}/explore/status",
                                     lambda m, r=rid: self.on_status(r, m), RELIABLE_QOS)

    @property
    def state(self) -> str:
        return self.monitor.state

    # -- callbacks ------------------------------------------------------------------------
    def on_clock(self, msg: Clock) -> None:
        self._clock_stamp = msg.clock
        tick = self.monitor.on_clock(time_to_sec(msg.clock))
        if tick.ended:
            self.finish()
        if tick.status_due:
            self.publish_status()

    def on_world(self, msg: OccupancyGrid) -> None:
        try:
            self.monitor.on_world(*msg_to_grid(msg))
        except GridValidationError as e:
            self.get_logger().warning(f"world map rejected: {e}")

    def on_merged(self, msg: OccupancyGrid) -> None:
        try:
            self.monitor.on_merged(msg_to_grid(msg)[0])
        except GridValidationError as e:
            self.get_logger().warning(f"merged map rejected: {e}")

    def on_alignments(self, msg: MapAlignmentArray) -> None:
        self.monitor.on_alignments(
            int(msg.merges_accepted), int(msg.merges_rejected),
            [Alignment(a.robot_id, a.x, a.y, a.theta, a.method, a.confidence)
             for a in msg.alignments if a.accepted])

    def on_radio(self, msg: RadioGraph) -> None:
        self.monitor.on_radio(time_to_sec(msg.header.stamp), list(msg.reachable_ground))

    def on_sim_status(self, msg: DiagnosticStatus) -> None:
        for kv in msg.values:
            if kv.key.startswith("collisions_"):
                try:
                    self.monitor.on_collisions(kv.key[len("collisions_"):], int(kv.value))
                except ValueError:
                    pass

    def on_ground_truth(self, rid: str, data: bytes) -> None:
        try:
            gt = stamped_pose_of(data, Odometry, strings_after_header=1)   # child_frame_id
        except MessageReadError as e:
            self.get_logger().warning(f"{rid} ground truth dropped: {e}",
                                      throttle_duration_sec=5.0)
            return
        self.monitor.on_ground_truth(rid, gt.t, gt.stamp_ns, gt.pose)
        if self._finish_deadline is not None:
            self._try_finish()

    def on_pose(self, rid: str, data: bytes) -> None:
        try:
            est = stamped_pose_of(data, PoseWithCovarianceStamped)
        except MessageReadError as e:
            self.get_logger().warning(f"{rid} pose dropped: {e}", throttle_duration_sec=5.0)
            return
        self.monitor.on_pose(rid, est.stamp_ns, est.pose)

    def on_victim(self, rid: str, msg: VictimDetection) -> None:
        if self.monitor.on_victim(rid, msg.victim_id, msg.reached,
                                  time_to_sec(msg.header.stamp)):
            self.finish()

    def on_map(self, rid: str, msg: OccupancyGrid) -> None:
        try:
            occ, meta = msg_to_grid(msg)
        except GridValidationError as e:
            self.get_logger().warning(f"{rid}/map rejected: {e}")
            return
        self.monitor.on_map(rid, time_to_sec(msg.header.stamp), occ, meta)

    def on_status(self, rid: str, msg: ExplorerStatus) -> None:
        self.monitor.on_explorer_status(rid, msg.state, msg.p_find, msg.leave_events,
                                        msg.late_inputs, msg.late_local_inputs,
                                        msg.stale_maps)

    # -- outputs --------------------------------------------------------------------------
    def publish_status(self) -> None:
        s = self.monitor.status()
        msg = MissionStatus()
        msg.header.stamp = self._clock_stamp   # the latest tick (the node needs no sim clock)
        msg.state = s.state
        msg.elapsed = s.elapsed
        msg.time_limit = s.time_limit
        msg.victims_found = s.victims_found
        msg.reached_by = s.reached_by
        msg.coverage = s.coverage
        msg.redundant_coverage = s.redundant_coverage
        msg.total_path_length = s.total_path_length
        msg.collisions = s.collisions
        msg.merges_accepted, msg.merges_rejected = s.merges_accepted, s.merges_rejected
        self.pub.publish(msg)

    def finish(self) -> None:
        """The monitor ended the mission. Lockstep: the report waits for every robot's
        ground truth of the end step (5 wall s at most), and ground truth stamped later is
        not counted, so the figures do not depend on delivery."""
        if not self.lockstep:
            self._write_final()
            return
        self._finish_deadline = time.monotonic() + 5.0
        if self._finish_timer is None:
            self._finish_timer = self.create_timer(
                0.05, self._try_finish, clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self._try_finish()

    def _try_finish(self) -> None:
        if self._finish_deadline is None or self.report_written:
            return
        waiting = self.monitor.end_step_missing()
        if waiting and time.monotonic() < self._finish_deadline:
            return
        if waiting:
            self.get_logger().warning(f"report written without the end step's ground truth "
                                      f"of {waiting}")
        self._finish_deadline = None
        self._write_final()

    def _write_final(self) -> None:
        self.monitor.update_coverage()
        self.publish_status()
        self.write_report()

    def write_report(self) -> None:
        if not self.report_dir or self.report_written:
            return
        out = Path(self.report_dir)
        mon = self.monitor
        report = mon.report()
        if mon.world is not None:
            render_report(out / "report.png", mon.world[0], mon.world[1], mon.cov.seen_count
                          if mon.cov.seen_count.size else None, mon.trajectories(),
                          self.victims, mon.merged)
        # report.json last, atomically: its appearance tells `sar run` the report is complete
        write_report_json(out / "report.json.tmp", report)
        os.replace(out / "report.json.tmp", out / "report.json")
        self.report_written = True
        self.get_logger().info(f"mission {mon.state}: report written to {out}")


def _report_if_cut_short(node: MonitorNode) -> None:
    if node.monitor.state == RUNNING:
        node.monitor.state = ABORTED
        node.write_report()


def main(args=None) -> int:
    return run_node(MonitorNode, "monitor", args, at_exit=_report_if_cut_short)


if __name__ == "__main__":
    sys.exit(main())
