"""slam_messages: the SLAM node's message rules without a graph."""

from sar_slam.particle_filter import SlamConfig
from sar_slam.slam_inputs import SlamInputs
from sar_slam.slam_messages import SlamPort

GARBAGE = b"\x00\x01\x00\x00" + b"\xff" * 9


def test_unreadable_scan_and_odometry_bytes_are_counted_and_dropped():
    """Bytes that are no LaserScan / Odometry have no stamp to queue them by: counted,
    warned, no step, and the port goes on."""
    warnings: list[str] = []
    inputs = SlamInputs(SlamConfig(), 0, "r1/map", warn=warnings.append)
    port = SlamPort(inputs)
    assert port.on_scan(GARBAGE) == [] and port.on_odom(GARBAGE) == []
    assert inputs.counts["bad_scan"] == 1 and inputs.counts["bad_odom"] == 1
    assert "unreadable LaserScan" in warnings[0] and "unreadable Odometry" in warnings[1]
    assert port.on_scan(GARBAGE) == [] and inputs.counts["bad_scan"] == 2
