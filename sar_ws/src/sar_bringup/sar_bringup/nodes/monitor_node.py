"""Mission monitor: judges the mission against ground truth and writes the report.

Evaluation only: it is the one node besides the simulator that reads the `world` frame.
Publishes /mission/status (sar_interfaces/MissionStatus) once per simulated second and on
every state change; when the mission ends (a victim reached, or the time limit) it writes
report.json and report.png into `report_dir`.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.clock import Clock as RosClock
from rclpy.clock import ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from sar_bringup.mission import metrics as mm
from sar_bringup.mission.report import render_report, write_report_json
from sar_common.grid import GridMeta
from sar_common.messages import msg_to_grid, quaternion_to_yaw, time_to_sec
from sar_common.qos import CLOCK_QOS, MAP_QOS, RELIABLE_QOS, SCAN_QOS
from sar_common.ros_utils import (
    declare_parameters_from,
    make_executor,
    report_unknown_parameters,
    spin_forever,
)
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
}


def _odom_pose(msg) -> np.ndarray:
    p = msg.pose.pose
    return np.array([p.position.x, p.position.y, quaternion_to_yaw(p.orientation)])


class RobotRecord:
    def __init__(self) -> None:
        self.start: np.ndarray | None = None
        self.last_gt: np.ndarray | None = None
        self.path_length = 0.0
        self.trajectory: list[np.ndarray] = []
        self.last_sample_t = -math.inf
        self.gt_by_stamp: dict[int, np.ndarray] = {}
        self.est: list[tuple[int, np.ndarray]] = []
        self.map: tuple[np.ndarray, GridMeta] | None = None
        self.status: ExplorerStatus | None = None
        self.linked_time = 0.0
        self.found: set[str] = set()
        self.collisions = 0
        self.after_end = False   # ground truth of the end step (or later) has arrived


class MonitorNode(Node):
    def __init__(self, **kwargs):
        super().__init__("monitor", **kwargs)
        p = declare_parameters_from(self, DEFAULTS, DESCRIPTIONS)
        report_unknown_parameters(self)
        self.robot_ids = list(p["robot_ids"])
        self.reference = p["reference_robot"]
        self.time_limit = float(p["time_limit"])
        self.report_dir = p["report_dir"]
        xy = list(p["victims_xy"])
        self.victims = [(xy[i], xy[i + 1]) for i in range(0, len(xy) - 1, 2)]
        self.coverage_period = float(p["coverage_period"])
        self.trajectory_period = float(p["trajectory_period"])
        self.robots = {rid: RobotRecord() for rid in self.robot_ids}
        self.world: tuple[np.ndarray, GridMeta] | None = None
        self.merged: np.ndarray | None = None
        self.alignments: dict[str, tuple] = {}
        self.merges = (0, 0)
        self.state = "running"
        self.reached_by = ""
        self.reached_time = math.nan
        self.now = 0.0
        self.last_radio_t: float | None = None
        self.next_status_t = 0.0
        self.next_coverage_t = 0.0
        self.cov = mm.Coverage(0.0, 0.0, np.zeros((0, 0), np.int16))
        self.report_written = False
        self.lockstep = bool(p["lockstep"])
        self._finish_timer = None
        self.end_t: float | None = None        # stamp of the step the mission ended at
        self.end_inclusive = False
        self._finishing: tuple[str, float] | None = None   # (state, wall deadline)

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
            self.create_subscription(Odometry, f"{ns}/ground_truth",
                                     lambda m, r=rid: self.on_ground_truth(r, m), stream)
            self.create_subscription(PoseWithCovarianceStamped, f"{ns}/pose",
                                     lambda m, r=rid: self.on_pose(r, m), stream)
            self.create_subscription(VictimDetection, f"{ns}/victim",
                                     lambda m, r=rid: self.on_victim(r, m), RELIABLE_QOS)
            self.create_subscription(OccupancyGrid, f"{ns}/map",
                                     lambda m, r=rid: self.on_map(r, m), MAP_QOS)
            self.create_subscription(ExplorerStatus, f"{ns}/explore/status",
                                     lambda m, r=rid: self.on_status(r, m), RELIABLE_QOS)

    # -- callbacks ------------------------------------------------------------------------
    def on_clock(self, msg: Clock) -> None:
        self.now = time_to_sec(msg.clock)
        if self.state == "running" and self.now >= self.time_limit:
            self.finish("timeout")
        if self.now >= self.next_coverage_t:
            self.next_coverage_t = self.now + self.coverage_period
            self.update_coverage()
        if self.now >= self.next_status_t:
            self.next_status_t = math.floor(self.now) + 1.0
            self.publish_status()

    def on_world(self, msg: OccupancyGrid) -> None:
        try:
            self.world = msg_to_grid(msg)
        except GridValidationError as e:
            self.get_logger().warning(f"world map rejected: {e}")

    def on_merged(self, msg: OccupancyGrid) -> None:
        try:
            self.merged = msg_to_grid(msg)[0]
        except GridValidationError as e:
            self.get_logger().warning(f"merged map rejected: {e}")

    def on_alignments(self, msg: MapAlignmentArray) -> None:
        self.merges = (int(msg.merges_accepted), int(msg.merges_rejected))
        for a in msg.alignments:
            if a.accepted:
                self.alignments[a.robot_id] = (a.x, a.y, a.theta, a.method, a.confidence)

    def on_radio(self, msg: RadioGraph) -> None:
        t = time_to_sec(msg.header.stamp)
        if self.last_radio_t is not None and t > self.last_radio_t:
            for rid in msg.reachable_ground:
                if rid in self.robots:
                    self.robots[rid].linked_time += t - self.last_radio_t
        self.last_radio_t = t

    def on_sim_status(self, msg: DiagnosticStatus) -> None:
        for kv in msg.values:
            if kv.key.startswith("collisions_"):
                rid = kv.key[len("collisions_"):]
                if rid in self.robots:
                    try:
                        self.robots[rid].collisions = int(kv.value)
                    except ValueError:
                        pass

    def on_ground_truth(self, rid: str, msg: Odometry) -> None:
        rec = self.robots[rid]
        pose = _odom_pose(msg)
        t = time_to_sec(msg.header.stamp)
        if self.end_t is not None and (t > self.end_t + 1e-9 or (
                not self.end_inclusive and t >= self.end_t - 1e-9)):
            rec.after_end = True   # the simulator steps on until it is stopped
            self._try_finish()
            return
        if rec.start is None:
            rec.start = pose.copy()
        if rec.last_gt is not None:
            rec.path_length += float(np.hypot(*(pose[:2] - rec.last_gt[:2])))
        rec.last_gt = pose
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        rec.gt_by_stamp[ns] = pose
        if t - rec.last_sample_t >= self.trajectory_period:
            rec.trajectory.append(pose)
            rec.last_sample_t = t
        if self.end_t is not None and t >= self.end_t - 1e-9:
            rec.after_end = True
            self._try_finish()

    def on_pose(self, rid: str, msg: PoseWithCovarianceStamped) -> None:
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        p = msg.pose.pose
        self.robots[rid].est.append(
            (ns, np.array([p.position.x, p.position.y, quaternion_to_yaw(p.orientation)])))

    def on_victim(self, rid: str, msg: VictimDetection) -> None:
        rec = self.robots[rid]
        rec.found.add(msg.victim_id)
        if msg.reached and self.state == "running":
            self.reached_by = rid
            self.reached_time = time_to_sec(msg.header.stamp)
            self.finish("success", self.reached_time)

    def on_map(self, rid: str, msg: OccupancyGrid) -> None:
        if self.end_t is not None and time_to_sec(msg.header.stamp) > self.end_t + 1e-9:
            return   # made after the mission's end
        try:
            self.robots[rid].map = msg_to_grid(msg)
        except GridValidationError as e:
            self.get_logger().warning(f"{rid}/map rejected: {e}")

    def on_status(self, rid: str, msg: ExplorerStatus) -> None:
        self.robots[rid].status = msg

    # -- figures --------------------------------------------------------------------------
    def update_coverage(self) -> None:
        if self.world is None:
            return
        occ, meta = self.world
        masks = []
        for rec in self.robots.values():
            if rec.map is not None and rec.start is not None:
                masks.append(mm.map_known_in_world(rec.map[0], rec.map[1], rec.start, meta,
                                                   occ.shape))
        self.cov = mm.coverage(occ == 0, masks)

    def ate(self, rid: str) -> float:
        rec = self.robots[rid]
        if rec.start is None:
            return math.nan
        pairs = [(p, rec.gt_by_stamp[ns]) for ns, p in rec.est if ns in rec.gt_by_stamp]
        if not pairs:
            return math.nan
        est = np.array([p for p, _ in pairs])
        gt = mm.in_start_frame(np.array([g for _, g in pairs]), rec.start)
        return mm.absolute_trajectory_error(est, gt)

    def merge_errors(self) -> dict:
        out = {}
        ref = self.robots.get(self.reference)
        for rid, (x, y, th, method, conf) in self.alignments.items():
            rec = self.robots.get(rid)
            if rec is None or rec.start is None or ref is None or ref.start is None:
                continue
            truth = mm.true_relative_pose(ref.start, rec.start)
            dt, dth = mm.transform_error((x, y, th), truth)
            out[rid] = {"translation_error_m": dt, "rotation_error_deg": math.degrees(dth),
                        "method": method, "confidence": conf}
        return out

    def publish_status(self) -> None:
        msg = MissionStatus()
        msg.header.stamp = self.get_clock().now().to_msg()
        msg.state = self.state
        msg.elapsed = float(self.now)
        msg.time_limit = self.time_limit
        msg.victims_found = sorted(set().union(*(r.found for r in self.robots.values())))
        msg.reached_by = self.reached_by
        msg.coverage = float(self.cov.coverage)
        msg.redundant_coverage = float(self.cov.redundant)
        msg.total_path_length = float(sum(r.path_length for r in self.robots.values()))
        msg.collisions = int(sum(r.collisions for r in self.robots.values()))
        msg.merges_accepted, msg.merges_rejected = self.merges
        self.pub.publish(msg)

    def report(self) -> dict:
        robots = {}
        for rid, rec in self.robots.items():
            st = rec.status
            robots[rid] = {
                "path_length_m": rec.path_length,
                "ate_rmse_m": self.ate(rid),
                "collisions": rec.collisions,
                "linked_time_s": rec.linked_time,
                "victims_found": sorted(rec.found),
                "explorer_state": st.state if st else "",
                "p_find": float(st.p_find) if st else math.nan,
            }
        return {
            "state": self.state,
            "sim_time_s": self.end_t if self.end_t is not None else self.now,
            "time_limit_s": self.time_limit,
            "time_to_victim_s": self.reached_time,
            "reached_by": self.reached_by,
            "total_path_length_m": sum(r.path_length for r in self.robots.values()),
            "coverage": self.cov.coverage,
            "redundant_coverage": self.cov.redundant,
            "collisions": sum(r.collisions for r in self.robots.values()),
            "merges_accepted": self.merges[0],
            "merges_rejected": self.merges[1],
            "merge_errors": self.merge_errors(),
            "robots": robots,
        }

    def finish(self, state: str, end_t: float | None = None) -> None:
        """The mission ended at the step stamped `end_t` (default: now, the clock tick of a
        timeout, which ends the mission before that step's data). Lockstep: the report waits
        for every robot's ground truth of that step (5 wall s at most), and ground truth
        stamped later is not counted, so the figures do not depend on delivery."""
        self.state = state
        self.end_inclusive = end_t is not None   # a victim reached: its step counts
        self.end_t = self.now if end_t is None else end_t
        if not self.lockstep:
            self._write_final()
            return
        import time

        self._finishing = (state, time.monotonic() + 5.0)
        if self._finish_timer is None:
            self._finish_timer = self.create_timer(
                0.05, self._try_finish, clock=RosClock(clock_type=ClockType.STEADY_TIME))
        self._try_finish()

    def _try_finish(self) -> None:
        import time

        if self._finishing is None or self.report_written:
            return
        waiting = [r for r, rec in self.robots.items() if not rec.after_end]
        if waiting and time.monotonic() < self._finishing[1]:
            return
        if waiting:
            self.get_logger().warning(f"report written without the end step's ground truth "
                                      f"of {waiting}")
        self._finishing = None
        self._write_final()

    def _write_final(self) -> None:
        self.update_coverage()
        self.publish_status()
        self.write_report()

    def write_report(self) -> None:
        if not self.report_dir or self.report_written:
            return
        out = Path(self.report_dir)
        report = self.report()
        if self.world is not None:
            trajs = {rid: np.array(r.trajectory + ([r.last_gt] if r.last_gt is not None else []))
                     for rid, r in self.robots.items() if r.trajectory}
            render_report(out / "report.png", self.world[0], self.world[1], self.cov.seen_count
                          if self.cov.seen_count.size else None, trajs, self.victims,
                          self.merged)
        # report.json last, atomically: its appearance tells `sar run` the report is complete
        write_report_json(out / "report.json.tmp", report)
        os.replace(out / "report.json.tmp", out / "report.json")
        self.report_written = True
        self.get_logger().info(f"mission {self.state}: report written to {out}")


def main(args=None) -> None:
    rclpy.init(args=args)
    executor = make_executor()
    node = MonitorNode()
    executor.add_node(node)
    try:
        spin_forever(executor)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        if node.state == "running":
            node.state = "aborted"
            node.write_report()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
