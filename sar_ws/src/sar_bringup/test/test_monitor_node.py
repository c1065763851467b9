"""MonitorNode: raw pose and ground-truth bytes that are no such messages are dropped."""

import pytest

pytestmark = pytest.mark.ros


def test_unreadable_pose_and_ground_truth_bytes_are_dropped(rclpy_context):
    from sar_bringup.nodes.monitor_node import MonitorNode

    node = MonitorNode(context=rclpy_context)
    try:
        garbage = b"\x00\x01\x00\x00" + b"\xff" * 9
        node.on_pose("r1", garbage)            # would raise rclpy's RMWError before
        node.on_ground_truth("r1", garbage)
        rec = node.monitor.robots["r1"]
        assert rec.est == [] and rec.start is None
    finally:
        node.destroy_node()
