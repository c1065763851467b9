"""Write small rosbag2-style MCAP bags (ros2msg schemas, CDR) from simulated data (tests)."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
from mcap.writer import CompressionType, Writer
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message
from sensor_msgs.msg import LaserScan

PRIMITIVES = {"bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16",
              "uint16", "int32", "uint32", "int64", "uint64", "string", "wstring"}


def _share() -> Path:
    import sys
    return Path(sys.prefix) / "share"


def _msg_text(pkg_type: str) -> str:
    pkg, name = pkg_type.split("/")
    return (_share() / pkg / "msg" / f"{name}.msg").read_text()


def message_definition(type_name: str) -> str:
    """rosbag2's ros2msg schema text: root .msg, then '=' * 80 + 'MSG: pkg/Type' + text per
    dependency (depth first, each once)."""
    pkg, _, name = type_name.split("/")
    root = f"{pkg}/{name}"
    seen: list[str] = []

    def deps(pkg_type: str) -> None:
        own_pkg = pkg_type.split("/")[0]
        for line in _msg_text(pkg_type).splitlines():
            line = line.split("#")[0].strip()
            if not line:
                continue
            t = re.sub(r"(\[.*\]|<=\d+)", "", line.split()[0])
            if t in PRIMITIVES:
                continue
            t = t if "/" in t else ("std_msgs/Header" if t == "Header" else f"{own_pkg}/{t}")
            t = t.replace("/msg/", "/")
            if t not in seen and t != root:
                seen.append(t)
                deps(t)

    deps(root)
    text = _msg_text(root)
    for d in seen:
        text += "\n" + "=" * 80 + f"\nMSG: {d}\n" + _msg_text(d)
    return text


def stamp(msg, t_ns: int) -> None:
    msg.header.stamp.sec = t_ns // 1_000_000_000
    msg.header.stamp.nanosec = t_ns % 1_000_000_000


def write_bag(path: Path, run, scan_topic: str = "/scan", odom_topic: str = "/odom",
              scan_every: int = 1, t0_ns: int = 0,
              laser_tf: tuple[float, float, float] | None = None) -> int:
    """Scans every `scan_every` steps of the run, odometry every step; with `laser_tf` a
    /tf_static base_link -> base_mount -> laser (x, y, yaw split over the two). Returns the
    scan count."""
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.NONE)
        w.start(profile="ros2", library="sar_slam tests")
        s_scan = w.register_schema("sensor_msgs/msg/LaserScan", "ros2msg",
                                   message_definition("sensor_msgs/msg/LaserScan").encode())
        s_odom = w.register_schema("nav_msgs/msg/Odometry", "ros2msg",
                                   message_definition("nav_msgs/msg/Odometry").encode())
        c_scan = w.register_channel(scan_topic, "cdr", s_scan)
        c_odom = w.register_channel(odom_topic, "cdr", s_odom)
        if laser_tf is not None:
            # tf2_msgs is not installed: its schema is written out and the message encoded
            # from it (mcap_ros2's dynamic encoder), as a recorder with tf2_msgs would.
            from mcap_ros2._dynamic import serialize_dynamic

            text = ("geometry_msgs/TransformStamped[] transforms\n" + "=" * 80
                    + "\nMSG: geometry_msgs/TransformStamped\n"
                    + message_definition("geometry_msgs/msg/TransformStamped"))
            s_tf = w.register_schema("tf2_msgs/msg/TFMessage", "ros2msg", text.encode())
            c_tf = w.register_channel("/tf_static", "cdr", s_tf)
            x, y, yaw = laser_tf
            sec, nsec = t0_ns // 1_000_000_000, t0_ns % 1_000_000_000
            transforms = [
                {"header": {"stamp": {"sec": sec, "nanosec": nsec}, "frame_id": parent},
                 "child_frame_id": child,
                 "transform": {"translation": {"x": tx, "y": ty, "z": 0.0},
                               "rotation": {"x": 0.0, "y": 0.0, "z": math.sin(a / 2),
                                            "w": math.cos(a / 2)}}}
                for parent, child, (tx, ty, a) in (("base_link", "base_mount", (x, 0.0, 0.0)),
                                                   ("base_mount", "laser", (0.0, y, yaw)))]
            encode = serialize_dynamic("tf2_msgs/msg/TFMessage", text)["tf2_msgs/msg/TFMessage"]
            w.add_message(c_tf, t0_ns, encode({"transforms": transforms}), t0_ns, 0)
        n = 0
        for k in range(len(run.stamps)):
            t_ns = t0_ns + int(round(run.stamps[k] * 1e9))
            o = Odometry()
            stamp(o, t_ns)
            o.header.frame_id = "odom"
            o.child_frame_id = "base_link"
            o.pose.pose.position.x = float(run.odom[k, 0])
            o.pose.pose.position.y = float(run.odom[k, 1])
            o.pose.pose.orientation.z = math.sin(run.odom[k, 2] / 2)
            o.pose.pose.orientation.w = math.cos(run.odom[k, 2] / 2)
            w.add_message(c_odom, t_ns + 1000, serialize_message(o), t_ns, k)
            if k % scan_every:
                continue
            m = LaserScan()
            stamp(m, t_ns)
            m.header.frame_id = "laser"
            m.angle_min = float(run.angles[0])
            m.angle_increment = float(run.angles[1] - run.angles[0])
            m.angle_max = float(run.angles[0] + m.angle_increment * (len(run.angles) - 1))
            m.range_min = 0.05
            m.range_max = float(run.range_max)
            m.ranges = np.asarray(run.ranges[k], dtype=np.float32).tolist()
            # Scans are received a little after their stamp (log_time > header stamp).
            w.add_message(c_scan, t_ns + 3_000_000, serialize_message(m), t_ns, n)
            n += 1
        w.finish()
    return n

