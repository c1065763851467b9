"""The one conversion point between ROS messages and the cores' numpy types."""

from __future__ import annotations

import array
import math

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Point, Quaternion
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import LaserScan

from sar_common.grid import GridMeta
from sar_common.validation import (
    DEFAULT_MAX_GRID_CELLS,
    DEFAULT_MAX_GRID_DIM,
    CleanScan,
    sanitize_scan,
    validate_grid_fields,
    validate_scan_fields,
)


def yaw_to_quaternion(yaw: float) -> Quaternion:
    """Planar rotation about z as a geometry_msgs/Quaternion."""
    q = Quaternion()
    q.z = math.sin(yaw / 2.0)
    q.w = math.cos(yaw / 2.0)
    return q


def xy_to_points(xy) -> list[Point]:
    """Planar (x, y) pairs ((K, 2) array or pairs of numbers) as geometry_msgs/Point with z 0,
    e.g. for a POINTS or LINE_STRIP marker. Filled through the fields of a default Point from
    Python floats: about 2.5x cheaper than Point(x=float(x), y=float(y), z=0.0) per point,
    which marker messages of a few hundred points spend most of their building time on."""
    out = []
    for x, y in np.asarray(xy, dtype=np.float64).reshape(-1, 2).tolist():
        p = Point()
        p.x = x
        p.y = y
        out.append(p)
    return out


def quaternion_to_yaw(q: Quaternion) -> float:
    """Yaw (rad) of a quaternion, ignoring roll and pitch."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def time_to_sec(t: Time) -> float:
    """A stamp in seconds, exactly as every node computes it (sec + nanosec * 1e-9; differs
    from ns * 1e-9 in the last bit, enough to flip a threshold on stamps)."""
    return float(t.sec) + float(t.nanosec) * 1e-9


def time_to_ns(t: Time) -> int:
    """A stamp in integer nanoseconds."""
    return int(t.sec) * 1_000_000_000 + int(t.nanosec)


def ns_to_time(time_ns: int) -> Time:
    """Integer nanoseconds (the simulator's clock) as a builtin_interfaces/Time."""
    return Time(sec=int(time_ns // 1_000_000_000), nanosec=int(time_ns % 1_000_000_000))


def sec_to_time(seconds: float) -> Time:
    return ns_to_time(int(round(seconds * 1e9)))


def grid_to_msg(occ: np.ndarray, meta: GridMeta, stamp: Time | None = None) -> OccupancyGrid:
    """int8 occupancy array (grid convention) -> nav_msgs/OccupancyGrid."""
    occ = np.ascontiguousarray(occ, dtype=np.int8)
    msg = OccupancyGrid()
    msg.header.frame_id = meta.frame_id
    if stamp is not None:
        msg.header.stamp = stamp
        msg.info.map_load_time = stamp
    msg.info.resolution = float(meta.resolution)
    msg.info.height, msg.info.width = int(occ.shape[0]), int(occ.shape[1])
    msg.info.origin.position.x = float(meta.origin_x)
    msg.info.origin.position.y = float(meta.origin_y)
    msg.info.origin.orientation = yaw_to_quaternion(meta.origin_yaw)
    # An array.array('b') is taken as is; a numpy array would be checked element by element
    # in Python by the generated setter (~45 ms for 400 x 400 cells).
    msg.data = array.array("b", occ.tobytes())
    return msg


def msg_to_grid(msg: OccupancyGrid, max_dim: int = DEFAULT_MAX_GRID_DIM,
                max_cells: int = DEFAULT_MAX_GRID_CELLS) -> tuple[np.ndarray, GridMeta]:
    """nav_msgs/OccupancyGrid -> (int8 array in grid convention, GridMeta), validated first.

    Raises:
        GridValidationError: malformed or oversized grid (nothing is allocated for it).
    """
    info = msg.info
    origin = (info.origin.position.x, info.origin.position.y)
    validate_grid_fields(int(info.width), int(info.height), float(info.resolution),
                         len(msg.data), max_dim, max_cells, origin)
    data = np.asarray(msg.data, dtype=np.int8).reshape(int(info.height), int(info.width))
    meta = GridMeta(float(info.resolution), float(origin[0]), float(origin[1]),
                    quaternion_to_yaw(info.origin.orientation), msg.header.frame_id)
    return data, meta


def scan_to_clean(msg: LaserScan) -> CleanScan:
    """sensor_msgs/LaserScan -> CleanScan (geometry checked, bad beams classified).

    Raises:
        ScanValidationError: when the angle or range fields themselves are unusable.
    """
    ranges = np.asarray(msg.ranges, dtype=np.float32)
    validate_scan_fields(msg.angle_min, msg.angle_max, msg.angle_increment, ranges.size,
                         msg.range_min, msg.range_max)
    return sanitize_scan(ranges, msg.angle_min, msg.angle_increment, msg.range_min,
                         msg.range_max)
