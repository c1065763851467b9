"""The simulator's per-step messages (no rclpy): /clock, each robot's odometry, scan, ground
truth and victim detections, and the step's /sim/radio graph. The sim node publishes them and
the experiments' in-process runner hands the same messages to its components."""

from __future__ import annotations

import array

import numpy as np
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import LaserScan

from sar_common.messages import ns_to_time, yaw_to_quaternion
from sar_interfaces.msg import RadioGraph, RadioLink, VictimDetection
from sar_sim.radio import LinkGraph
from sar_sim.sim_step import SimStep


def link_graph_msg(graph: LinkGraph, stamp=None, frame_id: str = "world") -> RadioGraph:
    """sar_sim.radio.LinkGraph -> sar_interfaces/RadioGraph."""
    msg = RadioGraph()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    msg.nodes = list(graph.nodes)
    msg.links = [RadioLink(a=lk.a, b=lk.b, distance=float(lk.distance),
                           quality=float(lk.quality), attenuation_db=float(lk.attenuation_db))
                 for lk in graph.links]
    msg.reachable_ground = sorted(graph.reachable_ground)
    msg.multi_hop = bool(graph.multi_hop)
    return msg


class StepMessages:
    """Builds a step's messages, refilling one message object per robot and kind (publish()
    serializes at once; a new Odometry costs ~30 us to build, a refill ~1 us)."""

    def __init__(self, specs, ground_truth: bool = True) -> None:
        self.specs = {s.id: s for s in specs}
        self.ground_truth = ground_truth
        self._messages: dict = {}

    def _odom(self, rid: str, stamp, pose: np.ndarray, twist: tuple[float, float],
              frame: str) -> Odometry:
        m = self._messages.get((rid, frame))
        if m is None:
            m = self._messages[(rid, frame)] = Odometry()
            m.header.frame_id = frame
            m.child_frame_id = f"{rid}/base_link"
        m.header.stamp = stamp
        m.pose.pose.position.x, m.pose.pose.position.y = float(pose[0]), float(pose[1])
        m.pose.pose.orientation = yaw_to_quaternion(float(pose[2]))
        m.twist.twist.linear.x, m.twist.twist.angular.z = float(twist[0]), float(twist[1])
        return m

    def _scan(self, rid: str, stamp, ranges: np.ndarray) -> LaserScan:
        scan = self._messages.get((rid, "scan"))
        if scan is None:
            scan = self._messages[(rid, "scan")] = LaserScan()
            scan.header.frame_id = f"{rid}/laser"
            las = self.specs[rid].laser
            scan.angle_min = float(las.angle_min)
            scan.angle_max = float(las.angle_max)
            scan.angle_increment = float(las.angle_increment)
            scan.time_increment = 0.0
            scan.scan_time = float(1.0 / las.rate_hz)
            scan.range_min = float(las.range_min)
            scan.range_max = float(las.max_range)
        scan.header.stamp = stamp
        buf = array.array("f")
        buf.frombytes(np.ascontiguousarray(ranges, dtype=np.float32).tobytes())
        scan.ranges = buf
        return scan

    def messages(self, step: SimStep) -> list[tuple[str, object]]:
        """(topic, message) in publication order: per robot odom and scan, then /clock, then
        per robot ground truth and victims, then /sim/radio on radio steps.

        The robots' odometry and scans go first because each lockstep step waits on the chain
        they start (SLAM -> pose -> explorer -> ack): every publish is a synchronous write to
        each reader, and the last robot's scan used to wait for the ~10 writes before it. The
        rest keeps its order (the monitor reads /clock before the step's ground truth); no
        reader of /clock reads odometry or scans, and each robot's topics keep theirs."""
        result = step.result
        stamp = ns_to_time(result.time_ns)
        out: list[tuple[str, object]] = []
        for o in result.robots:
            rid = o.robot_id
            out.append((f"/{rid}/odom", self._odom(rid, stamp, o.odom_pose, o.odom_twist,
                                                    f"{rid}/odom")))
            if o.scan is not None:
                out.append((f"/{rid}/scan", self._scan(rid, stamp, o.scan)))
        out.append(("/clock", ClockMsg(clock=stamp)))
        for o in result.robots:
            rid = o.robot_id
            if self.ground_truth:
                out.append((f"/{rid}/ground_truth", self._odom(rid, stamp, o.true_pose,
                                                               o.true_twist, "world")))
            for v in o.victims:
                det = VictimDetection()
                det.header.stamp = stamp
                det.header.frame_id = f"{rid}/base_link"
                det.robot_id = rid
                det.victim_id = v.victim_id
                det.position.x, det.position.y = float(v.x), float(v.y)
                det.range, det.bearing, det.reached = float(v.range), float(v.bearing), v.reached
                out.append((f"/{rid}/victim", det))
        if step.graph is not None:
            out.append(("/sim/radio", link_graph_msg(step.graph, stamp)))
        return out
