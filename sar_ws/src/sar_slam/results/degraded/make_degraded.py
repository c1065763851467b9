"""Degraded copies of a real log, to see how `./sar slam`'s defaults hold on other sensors:
every BEAM_K-th beam, every SCAN_M-th scan, the field of view cut to FOV_DEG (the logs and
their copies are not redistributable; write them outside the repository).

    ./sar exec -- python sar_ws/src/sar_slam/results/degraded/make_degraded.py \
        SRC.mcap DST.mcap BEAM_K SCAN_M FOV_DEG
    cp SRC.relations DST.relations; ./sar bench slam-real --datasets <folder of DST>
"""

import math
import sys
from pathlib import Path

import numpy as np
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import LaserScan

from sar_common.bag import BagReader, BagWriter

src, dst = sys.argv[1], sys.argv[2]
beam_k, scan_m, fov_deg = int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5])
w = BagWriter(Path(dst))
w.add_topic("/scan", "sensor_msgs/msg/LaserScan")
w.add_topic("/odom", "nav_msgs/msg/Odometry")
n = 0
for m in BagReader(Path(src)).messages(["/scan", "/odom"]):
    if m.topic == "/scan":
        n += 1
        if (n - 1) % scan_m:
            continue
        s = deserialize_message(m.data, LaserScan)
        r = np.asarray(s.ranges, dtype=np.float32)
        ang = s.angle_min + np.arange(r.size) * s.angle_increment
        keep = np.abs(ang) <= math.radians(fov_deg) / 2 + 1e-9
        idx = np.flatnonzero(keep)[::beam_k]
        s.angle_min = float(ang[idx[0]])
        s.angle_increment = float(s.angle_increment * beam_k)
        s.angle_max = float(s.angle_min + (idx.size - 1) * s.angle_increment)
        s.ranges = r[idx].tolist()
        if len(s.intensities) == r.size:
            s.intensities = np.asarray(s.intensities, np.float32)[idx].tolist()
        w.write(m.topic, serialize_message(s), m.log_time, m.log_time)
    else:
        w.write(m.topic, m.data, m.log_time, m.log_time)
w.close()
print("done", dst)
