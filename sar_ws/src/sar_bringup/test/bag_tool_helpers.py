"""What the recorder and replayer tests share: a child process's environment and test scans."""

from __future__ import annotations

from sensor_msgs.msg import LaserScan

from sar_common.messages import sec_to_time

T = 10.0   # s, the bound of every wait on a condition


def scan(i: int) -> LaserScan:
    """Scan number i of r1, stamped 0.1 i s, its ranges marking i."""
    m = LaserScan(range_min=0.05, range_max=6.0, angle_min=-3.0, angle_increment=0.25)
    m.header.stamp = sec_to_time(0.1 * i)
    m.header.frame_id = "r1/laser"
    m.ranges = [1.0 + 0.01 * i] * 24
    return m
