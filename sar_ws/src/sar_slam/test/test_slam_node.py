"""SlamNode through an executor: pose after every scan, map, status, lockstep acks, and
malformed input dropped with a counted warning (never a crash, never a stalled handshake)."""

import math

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from geometry_msgs.msg import PoseWithCovarianceStamped
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import LaserScan

import sar_slam.synthetic as ts
from sar_common.messages import sec_to_time, yaw_to_quaternion
from sar_common.qos import MAP_QOS, RELIABLE_QOS
from sar_common.ros_utils import spin_until
from sar_interfaces.msg import StepAck
from sar_slam.slam_node import ACK_QOS, OdometryBuffer, SlamNode

pytestmark = pytest.mark.ros


def scan_msg(run: ts.SimRun, k: int) -> LaserScan:
    m = LaserScan()
    m.header.stamp = sec_to_time(float(run.stamps[k]))
    m.header.frame_id = "r1/laser"
    m.angle_min = float(run.angles[0])
    m.angle_increment = float(run.angles[1] - run.angles[0])
    m.angle_max = float(run.angles[-1])
    m.range_min = 0.05
    m.range_max = float(run.range_max)
    m.ranges = [float(v) for v in run.ranges[k]]
    return m


def odom_msg(run: ts.SimRun, k: int) -> Odometry:
    m = Odometry()
    m.header.stamp = sec_to_time(float(run.stamps[k]))
    m.header.frame_id = "r1/odom"
    m.child_frame_id = "r1/base_link"
    m.pose.pose.position.x = float(run.odom[k, 0])
    m.pose.pose.position.y = float(run.odom[k, 1])
    m.pose.pose.orientation = yaw_to_quaternion(float(run.odom[k, 2]))
    return m


def test_node_publishes_pose_map_status_and_acks(rclpy_context):
    run = ts.simulate(seed=4, density=0.3, duration=4.0)
    slam = SlamNode(context=rclpy_context, namespace="r1", parameter_overrides=[
        Parameter("lockstep", value=True), Parameter("particles", value=8),
        Parameter("map_publish_period", value=0.0)])
    probe = Node("probe", context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(slam)
    ex.add_node(probe)
    poses, maps, status, acks = [], [], [], []
    probe.create_subscription(PoseWithCovarianceStamped, "/r1/pose", poses.append,
                              RELIABLE_QOS)
    probe.create_subscription(OccupancyGrid, "/r1/map", maps.append, MAP_QOS)
    probe.create_subscription(DiagnosticStatus, "/r1/slam/status", status.append,
                              RELIABLE_QOS)
    probe.create_subscription(StepAck, "/sim/step_ack", acks.append, ACK_QOS)
    scan_pub = probe.create_publisher(LaserScan, "/r1/scan", RELIABLE_QOS)
    odom_pub = probe.create_publisher(Odometry, "/r1/odom", RELIABLE_QOS)
    try:
        assert spin_until(ex, lambda: scan_pub.get_subscription_count() > 0
                          and odom_pub.get_subscription_count() > 0
                          and probe.count_publishers("/sim/step_ack") > 0, 10.0)
        n = len(run.stamps)
        for k in range(n):
            odom_pub.publish(odom_msg(run, k))
            bad = k == 10
            m = scan_msg(run, k)
            if bad:
                m.ranges = m.ranges[:100]  # length contradicts the angle fields
            if k == 12:
                m.ranges[0] = float("nan")
                m.ranges[1] = -1.0
            scan_pub.publish(m)
            # Lockstep: the next step only after this one is acknowledged.
            assert spin_until(ex, lambda k=k: len(acks) >= k + 1, 10.0), k
        assert spin_until(ex, lambda: len(poses) >= n and maps, 10.0)
        assert [p.header.stamp.sec + p.header.stamp.nanosec * 1e-9 for p in poses] == \
            pytest.approx(list(run.stamps), abs=1e-9)
        assert all(p.header.frame_id == "r1/map" for p in poses)
        assert acks[0].node == "/r1/slam"
        assert maps[-1].header.frame_id == "r1/map"
        assert maps[-1].info.resolution == pytest.approx(0.05)
        gt = ts.relative_to_start(run.truth)
        last = poses[-1].pose.pose.position
        assert math.hypot(last.x - gt[-1, 0], last.y - gt[-1, 1]) < 0.1
        assert spin_until(ex, lambda: status and any(
            kv.key == "warn_bad_scan" and kv.value == "1" for kv in status[-1].values), 5.0)
        keys = {kv.key: kv.value for kv in status[-1].values}
        assert {"n_eff", "update_ms", "warnings"} <= set(keys)
        assert int(keys["warn_invalid_beams"]) >= 2
        assert status[-1].level == DiagnosticStatus.WARN
    finally:
        ex.shutdown()
        slam.destroy_node()
        probe.destroy_node()


def test_odometry_buffer_interpolates_and_refuses_old_stamps():
    b = OdometryBuffer(horizon=10.0)
    assert b.at(1.0) is None
    assert b.add(0.0, np.array([0.0, 0.0, 3.0]))
    assert b.add(1.0, np.array([1.0, 2.0, -3.0]))
    assert not b.add(0.5, np.zeros(3))
    mid = b.at(0.5)
    assert mid[:2] == pytest.approx([0.5, 1.0])
    # Interpolated across +-pi the short way round.
    assert abs(abs(mid[2]) - math.pi) < 1e-9
    assert b.at(2.0)[0] == pytest.approx(1.0)


def test_config_file_documents_every_parameter_with_the_defaults():
    from pathlib import Path

    from sar_common.params import load_parameter_file
    from sar_slam.slam_node import PARAMETERS, config_from_parameters

    path = Path(__file__).resolve().parents[1] / "config" / "slam.yaml"
    values = load_parameter_file(path, "slam", "r1")
    assert set(values) == set(PARAMETERS)
    for name, (default, _) in PARAMETERS.items():
        assert values[name] == default, name
    text = path.read_text()
    for name in PARAMETERS:  # a comment line above every entry
        i = text.index(f"    {name}:")
        assert text[:i].rstrip().splitlines()[-1].strip().startswith("#"), name
    config_from_parameters(values)  # the defaults build a valid filter
    bad = dict(values, proposal="magic")
    with pytest.raises(ValueError, match="proposal"):
        config_from_parameters(bad)
