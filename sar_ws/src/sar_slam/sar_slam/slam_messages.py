"""Messages <-> `slam_inputs` types (no rclpy): the SLAM node and the experiments' in-process
runner convert through `SlamPort`, so the component sees the same values in both."""

from __future__ import annotations

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from sensor_msgs.msg import LaserScan

from sar_common.messages import (
    MessageReadError,
    checked_scan,
    grid_to_msg,
    ns_to_time,
    stamped_pose_of,
    yaw_to_quaternion,
)
from sar_slam.slam_inputs import ScanInput, SlamInputs, SlamStep

# what the SLAM node publishes (relative names)
OUTPUT_TOPICS = frozenset({"pose", "map", "slam/status"})


_XY_YAW = np.ix_([0, 1, 5], [0, 1, 5])   # (x, y, yaw) rows/columns of the 6 x 6 covariance


def pose_msg(step: SlamStep, frame: str) -> PoseWithCovarianceStamped:
    out = PoseWithCovarianceStamped()
    out.header.stamp = ns_to_time(step.stamp_ns)
    out.header.frame_id = frame
    pose = out.pose.pose
    pose.position.x = float(step.pose[0])
    pose.position.y = float(step.pose[1])
    pose.orientation = yaw_to_quaternion(float(step.pose[2]))
    c = np.zeros((6, 6))
    c[_XY_YAW] = step.covariance
    c[2, 2] = c[3, 3] = c[4, 4] = 1e6  # z, roll, pitch: not estimated
    # a float64 array of 36 is stored as is (a list would be converted value by value)
    out.pose.covariance = c.ravel()
    return out


def status_msg(inputs: SlamInputs, name: str) -> DiagnosticStatus:
    warn, message, values = inputs.status()
    st = DiagnosticStatus(level=DiagnosticStatus.WARN if warn else DiagnosticStatus.OK,
                          name=name, message=message)
    st.values = [KeyValue(key=k, value=v) for k, v in values.items()]
    return st


class SlamPort:
    """The SLAM node's subscriptions and publications around one `SlamInputs`."""

    def __init__(self, inputs: SlamInputs) -> None:
        self.inputs = inputs

    def on_odom(self, msg: Odometry | bytes) -> list[SlamStep]:
        """An Odometry message, or its serialized bytes (the node's raw subscription)."""
        try:
            od = stamped_pose_of(msg, Odometry, strings_after_header=1)   # child_frame_id
        except MessageReadError as e:
            self.inputs.warn("bad_odom", f"dropped an odometry message: {e}")
            return []
        return self.inputs.on_odom(od.t, od.pose)

    def on_scan(self, msg: LaserScan | bytes) -> list[SlamStep]:
        """A LaserScan message, or its serialized bytes (the node's raw subscription)."""
        scan, clean, error = checked_scan(msg)
        if scan is None:
            self.inputs.warn("bad_scan", f"dropped a scan: {error}")
            return []
        return self.inputs.on_scan(ScanInput(scan.stamp_ns, scan.t, clean, error))

    def outputs(self, step: SlamStep, name: str = "slam",
                topics: frozenset[str] = OUTPUT_TOPICS) -> list[tuple[str, object]]:
        """(relative topic, message) for one handled scan, in publication order; only
        `topics` are built; `name` is the status's node name. (The node publishes the pose,
        acks, then the rest: `slam_node.SlamNode._publish`.)"""
        frame = self.inputs.frame
        out: list[tuple[str, object]] = ([("pose", pose_msg(step, frame))]
                                         if "pose" in topics else [])
        if step.map_due and "map" in topics:
            occ, meta = self.inputs.map()
            out.append(("map", map_msg_of(occ, meta, step)))
        if step.status_due and "slam/status" in topics:
            out.append(("slam/status", status_msg(self.inputs, name)))
        return out


def map_msg_of(occ, meta, step: SlamStep) -> OccupancyGrid:
    return grid_to_msg(occ, meta, ns_to_time(step.stamp_ns))
