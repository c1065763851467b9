"""slam_messages: the SLAM node's message rules without a graph."""

from sar_slam.particle_filter import SlamConfig
from sar_slam.slam_inputs import SlamInputs
from sar_slam.slam_messages import SlamPort


def test_unreadable_scan_bytes_are_counted_as_a_bad_scan():
    """Bytes that are no LaserScan have no stamp to queue them by: counted, warned, no step."""
    warnings: list[str] = []
    inputs = SlamInputs(SlamConfig(), 0, "r1/map", warn=warnings.append)
    assert SlamPort(inputs).on_scan(b"\x00\x01\x00\x00" + b"\xff" * 9) == []
    assert inputs.counts["bad_scan"] == 1 and "unreadable LaserScan" in warnings[0]
