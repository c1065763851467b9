"""sar_common.messages helpers that build message fields."""

import numpy as np
import pytest


@pytest.mark.parametrize("frame, child", [("", ""), ("w", "r1/base_link"), ("world", "abc"),
                                          ("r12/map", "r12/base_link_x")])
def test_stamped_pose_from_cdr_reads_what_deserializing_reads(frame, child):
    """Every string length (alignment after the header's and the child frame's strings), both
    message layouts, the same stamp, position and yaw (bit for bit) as the message objects."""
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    from sar_common.messages import (
        quaternion_to_yaw,
        stamped_pose_from_cdr,
        stamped_pose_of,
        time_to_ns,
        time_to_sec,
        yaw_to_quaternion,
    )

    rng = np.random.default_rng(len(frame) * 7 + len(child))
    for _ in range(20):
        odom, est = Odometry(), PoseWithCovarianceStamped()
        odom.child_frame_id = child
        for m in (odom, est):
            m.header.frame_id = frame
            m.header.stamp.sec = int(rng.integers(0, 10**6))
            m.header.stamp.nanosec = int(rng.integers(0, 10**9))
            m.pose.pose.position.x, m.pose.pose.position.y = (float(v) for v in
                                                              rng.normal(0, 20, 2))
            m.pose.pose.orientation = yaw_to_quaternion(float(rng.uniform(-4, 4)))
            m.pose.covariance = rng.normal(size=36)
        for m, strings in ((odom, 1), (est, 0)):
            got = stamped_pose_from_cdr(serialize_message(m), strings)
            p = m.pose.pose
            assert got.stamp_ns == time_to_ns(m.header.stamp)
            assert got.t == time_to_sec(m.header.stamp) and got.frame_id == frame
            assert got.pose.tolist() == [p.position.x, p.position.y,
                                         quaternion_to_yaw(p.orientation)]
            # the message object and its bytes (a raw subscription): the same values
            for given in (m, serialize_message(m)):
                same = stamped_pose_of(given, type(m), strings)
                assert same[:3] == got[:3] and same.pose.tolist() == got.pose.tolist()


def test_stamped_pose_from_cdr_refuses_what_it_cannot_read():
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    from sar_common.messages import stamped_pose_from_cdr

    data = serialize_message(Odometry())
    with pytest.raises(ValueError, match="truncated"):
        stamped_pose_from_cdr(data[:40], 1)
    with pytest.raises(ValueError, match="plain CDR"):
        stamped_pose_from_cdr(b"\x00\x07" + data[2:], 1)


@pytest.mark.parametrize("node", ["", "/a", "/r1/explore", "/merge", "/radio_relay", "/r12/slam"])
def test_step_ack_from_cdr_reads_what_deserializing_reads(node):
    """Every name length (the uint64 after the string is aligned to 8), random steps and
    stamps; the message object and its bytes give the same values."""
    from rclpy.serialization import serialize_message

    from sar_common.messages import step_ack_from_cdr, step_ack_of, time_to_ns
    from sar_interfaces.msg import StepAck

    rng = np.random.default_rng(len(node))
    for _ in range(20):
        m = StepAck(node=node, step=int(rng.integers(0, 2**63)))
        m.stamp.sec = int(rng.integers(0, 2**31))
        m.stamp.nanosec = int(rng.integers(0, 10**9))
        want = (node, time_to_ns(m.stamp))
        assert step_ack_from_cdr(serialize_message(m)) == want
        assert step_ack_of(serialize_message(m)) == want == step_ack_of(m)


def test_raw_readers_share_one_byte_order_rule():
    """header_stamp_ns, stamped_pose_from_cdr and step_ack_from_cdr read plain CDR (XCDR1)
    of either byte order and nothing else."""
    import struct

    from rclpy.serialization import serialize_message

    from sar_common.messages import header_stamp_ns, step_ack_from_cdr
    from sar_interfaces.msg import StepAck

    ack = StepAck(node="/r1/explore")
    ack.stamp.sec, ack.stamp.nanosec = 12, 300_000_000
    data = serialize_message(ack)
    assert data[:2] == b"\x00\x01"                      # little endian on this machine
    assert header_stamp_ns(b"\x00\x01\x00\x00" + struct.pack("<iI", 12, 5)) == 12_000_000_005
    assert header_stamp_ns(b"\x00\x00\x00\x00" + struct.pack(">iI", 12, 5)) == 12_000_000_005
    assert header_stamp_ns(b"\x00\x07\x00\x00" + struct.pack("<iI", 12, 5)) is None
    assert header_stamp_ns(data[:8]) is None
    big = (b"\x00\x00\x00\x00" + struct.pack(">I", 12) + b"/r1/explore\x00"
           + struct.pack(">QiI", 7, 12, 300_000_000))
    assert step_ack_from_cdr(big) == ("/r1/explore", 12_300_000_000)
    with pytest.raises(ValueError, match="plain CDR"):
        step_ack_from_cdr(b"\x00\x07" + data[2:])
    with pytest.raises(ValueError, match="truncated"):
        step_ack_from_cdr(data[:20])


def _marker(stamp_ns, frame, ns, mid, mtype, action, position=(0.0, 0.0, 0.0),
            scale=(0.0, 0.0, 0.0), color=(0.0, 0.0, 0.0, 0.0), points_xy=None):
    """The message object `CdrWriter.marker` describes, built field by field (the oracle)."""
    from geometry_msgs.msg import Point
    from visualization_msgs.msg import Marker

    m = Marker()
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    m.header.frame_id, m.ns, m.id, m.type, m.action = frame, ns, mid, mtype, action
    m.pose.position.x, m.pose.position.y, m.pose.position.z = position
    m.pose.orientation.w = 1.0
    m.scale.x, m.scale.y, m.scale.z = scale
    m.color.r, m.color.g, m.color.b, m.color.a = color
    if points_xy is not None:
        m.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in points_xy]
    return m


@pytest.mark.parametrize("frame, ns", [("", ""), ("r1/map", "frontiers"), ("world", "go"),
                                       ("r12/map", "path")])
def test_cdr_writer_marker_array_is_what_rclpy_serializes(frame, ns):
    """Every string length (the alignment after each), 0 to 40 points, random poses, scales
    and colours: as long as serialize_message's bytes of the message object (its padding bytes
    are left uninitialised, so they are not compared) and deserialized, that object."""
    from rclpy.serialization import deserialize_message, serialize_message
    from visualization_msgs.msg import Marker, MarkerArray

    from sar_common.messages import CdrWriter

    rng = np.random.default_rng(len(frame) * 5 + len(ns))
    for _ in range(10):
        specs = []
        for k in range(int(rng.integers(1, 5))):
            n = int(rng.integers(0, 40))
            specs.append(dict(
                stamp_ns=int(rng.integers(0, 10**15)), frame=frame, ns=ns[:k + 1], mid=k,
                mtype=int(rng.choice([Marker.POINTS, Marker.SPHERE, Marker.LINE_STRIP])),
                action=int(rng.choice([Marker.ADD, Marker.DELETEALL])),
                position=tuple(float(v) for v in rng.normal(0, 10, 3)),
                scale=tuple(float(v) for v in rng.uniform(0, 1, 3)),
                color=tuple(float(v) for v in rng.uniform(0, 1, 4)),
                points_xy=rng.normal(0, 10, (n, 2)) if n or k % 2 else None))
        want = MarkerArray(markers=[_marker(**s) for s in specs])
        w = CdrWriter().uint32(len(specs))
        for s in specs:
            w.marker(s["stamp_ns"], s["frame"], s["ns"], s["mid"], s["mtype"], s["action"],
                     s["position"], s["scale"], s["color"], s["points_xy"])
        assert len(w.getvalue()) == len(serialize_message(want))
        assert deserialize_message(w.getvalue(), MarkerArray) == deserialize_message(
            serialize_message(want), MarkerArray)   # float32 colours rounded alike


@pytest.mark.parametrize("frame", ["", "r1/laser", "abc", "r12/laser_x"])
def test_scan_from_cdr_reads_what_deserializing_reads(frame):
    """Every frame length, 0 to 400 beams with NaN, inf and negative ranges, with and without
    intensities: the same stamp, geometry and ranges (bit for bit), and the same clean scan."""
    import array

    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import LaserScan

    from sar_common.messages import scan_from_cdr, scan_of, scan_to_clean, time_to_ns, time_to_sec

    rng = np.random.default_rng(len(frame))
    for k in range(20):
        m = LaserScan()
        m.header.frame_id = frame
        m.header.stamp.sec, m.header.stamp.nanosec = int(rng.integers(0, 10**6)), int(
            rng.integers(0, 10**9))
        n = int(rng.integers(0, 400))
        m.angle_min, m.angle_increment = float(rng.uniform(-3.2, 0)), 6.28 / max(n, 1)
        m.angle_max = m.angle_min + m.angle_increment * max(n - 1, 0)
        m.time_increment, m.scan_time = float(rng.uniform(0, 1e-3)), 0.1
        m.range_min, m.range_max = 0.1, float(rng.uniform(3, 30))
        r = rng.uniform(-1, 40, n).astype(np.float32)
        r[rng.random(n) < 0.1] = np.nan
        r[rng.random(n) < 0.1] = np.inf
        m.ranges = array.array("f", r.tobytes())
        if k % 2:
            m.intensities = array.array("f", rng.random(n).astype(np.float32).tobytes())
        m = deserialize_message(serialize_message(m), LaserScan)   # what a subscriber sees
        got = scan_from_cdr(serialize_message(m))
        assert (got.stamp_ns, got.t, got.frame_id) == (time_to_ns(m.header.stamp),
                                                       time_to_sec(m.header.stamp), frame)
        assert (got.angle_min, got.angle_max, got.angle_increment, got.range_min,
                got.range_max) == (m.angle_min, m.angle_max, m.angle_increment, m.range_min,
                                   m.range_max)
        assert got.ranges.tobytes() == m.ranges.tobytes()
        assert scan_of(m)[:8] == got[:8]
        if n:
            want, same = scan_to_clean(m), scan_to_clean(got)
            for field in ("ranges", "angles", "valid", "max_range"):
                assert getattr(same, field).tobytes() == getattr(want, field).tobytes()
            assert same.n_invalid == want.n_invalid


def test_scan_from_cdr_refuses_what_it_cannot_read():
    import array

    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import LaserScan

    from sar_common.messages import scan_from_cdr

    data = serialize_message(LaserScan(ranges=array.array("f", [1.0] * 10)))
    with pytest.raises(ValueError, match="truncated"):
        scan_from_cdr(data[:60])
    with pytest.raises(ValueError, match="plain CDR"):
        scan_from_cdr(b"\x00\x07" + data[2:])


def test_checked_scan_reads_bytes_or_message_and_reports_a_malformed_scan():
    import array

    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import LaserScan

    from sar_common.messages import checked_scan

    good = LaserScan(angle_min=-1.0, angle_max=1.0, angle_increment=0.5, range_min=0.1,
                     range_max=5.0, ranges=array.array("f", [1.0, 2.0, float("nan"), 3.0, 9.0]))
    good.header.stamp.sec = 7
    for msg in (good, serialize_message(good)):
        scan, clean, error = checked_scan(msg)
        assert scan.t == 7.0 and error == "" and clean.n_invalid == 1
        assert clean.ranges.size == 5
    bad = LaserScan(angle_min=0.0, angle_max=1.0, angle_increment=0.0, range_min=0.1,
                    range_max=5.0, ranges=array.array("f", [1.0, 2.0]))
    scan, clean, error = checked_scan(serialize_message(bad))
    assert clean is None and error and scan.ranges.size == 2



def test_checked_scan_says_why_when_the_bytes_are_no_laser_scan():
    """rclpy raises on such bytes; there is no stamp to report either."""
    from sar_common.messages import checked_scan

    scan, clean, error = checked_scan(b"\x00\x01\x00\x00" + b"\xff" * 9)
    assert scan is None and clean is None and "unreadable LaserScan" in error
