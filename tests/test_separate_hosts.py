"""Robots as separate hosts: each robot's SLAM and explorer in its own Linux network
namespace, joined to the station's (simulator, radio relay, merge, monitor, recorder) by a
body link and a radio link (``sar_bringup.mission.hosts``), DDS discovery across them.
Taking one robot's radio link down mid-mission is a real radio loss: the robot keeps
exploring on its own map, the station hears nothing of it, and once the link is up again
its map reaches the station and is merged.

Needs root and iproute2 (``ip netns``); CI runs it as root. Elsewhere it skips and says why.
"""

from __future__ import annotations

import math

import pytest

pytest.importorskip("rclpy")

from sar_bringup.mission.hosts import netns_available  # noqa: E402

WHY_NOT = netns_available()
pytestmark = [pytest.mark.ros, pytest.mark.system,
              pytest.mark.skipif(WHY_NOT is not None, reason=f"separate hosts: {WHY_NOT}")]

DOWN_AT, UP_AT = 20.0, 45.0   # sim seconds


def test_radio_loss_between_robot_hosts_and_station(tmp_path, ros_domain):
    import json
    import subprocess
    import sys

    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message

    from sar_common.bag import BagReader

    # In a process of its own: Fast DDS keeps the first XML profile a process loads.
    done = subprocess.run([sys.executable, "-m", "sar_bringup.mission.hosts", str(tmp_path)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    events = json.loads((tmp_path / "radio_events.json").read_text())
    report = json.loads((tmp_path / "run" / "report.json").read_text())
    assert set(events) == {"down", "up"}, events
    assert events["down"] >= DOWN_AT and events["up"] >= UP_AT
    assert report["state"] == "timeout", report
    bag = tmp_path / "run" / "run.mcap"
    t_down, t_up = events["down"] * 1e9, events["up"] * 1e9

    def log_times(topic: str) -> list[int]:
        return [m.log_time for m in BagReader(bag).messages([topic])]

    # r2 kept mapping and moving on its own while its radio was down ...
    own_maps = [t for t in log_times("/r2/map") if t_down + 2e9 < t < t_up]
    assert own_maps, "r2's SLAM published no map while its radio was down"
    odom = [(m.log_time, deserialize_message(m.data, Odometry))
            for m in BagReader(bag).messages(["/r2/odom"])]
    path = [(o.pose.pose.position.x, o.pose.pose.position.y) for t, o in odom
            if t_down < t < t_up]
    moved = sum(math.dist(a, b) for a, b in zip(path, path[1:], strict=False))
    assert moved > 0.5, f"r2 moved {moved:.2f} m while its radio was down"
    # ... while no map it made then reached the station (the relay may hand the station its
    # last map again; what matters is the stamp: when r2's SLAM made it) ...
    from nav_msgs.msg import OccupancyGrid

    relayed = [(m.log_time, _stamp_ns(deserialize_message(m.data, OccupancyGrid)))
               for m in BagReader(bag).messages(["/ground/r2/map"])]
    assert [s for t, s in relayed if t < t_down], "r2's map never reached the station before"
    crossed = [(t, s) for t, s in relayed if t < t_up and s > t_down + 1e9]
    assert not crossed, f"maps r2 made during the outage crossed the dead link: {crossed[:3]}"
    # ... and once the link was back, its new map reached the station and was merged again.
    after = [t for t, s in relayed if s > t_up]
    assert after, "r2's map did not reach the station after the link came back"
    merged_after = [t for t in log_times("/ground/merged_map") if t > min(after)]
    assert merged_after, "no merge after r2's link came back"
    assert report["merges_accepted"] >= 1, report


def _stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
