"""The one conversion point between ROS messages and the cores' numpy types."""

from __future__ import annotations

import array
import math
import struct
from typing import NamedTuple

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
    return _yaw(q.x, q.y, q.z, q.w)


def _yaw(x: float, y: float, z: float, w: float) -> float:
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class StampedPose2D(NamedTuple):
    """A header stamp and a planar pose read from a serialized message: t = sec + nanosec *
    1e-9 (as `time_to_sec`), pose = [x, y, yaw] (yaw as `quaternion_to_yaw`)."""

    stamp_ns: int
    t: float
    frame_id: str
    pose: np.ndarray


_CDR_ORDER = {b"\x00\x01": "<", b"\x00\x00": ">"}   # XCDR1 (plain CDR) little / big endian


def _cdr_order(data: bytes) -> str:
    """The struct byte order ("<" or ">") of a plain CDR (XCDR1) payload, from its 4-byte
    encapsulation header: the one rule every raw reader here uses.

    Raises:
        ValueError: another encapsulation (XCDR2, parameter lists) or none.
    """
    order = _CDR_ORDER.get(bytes(data[:2]))
    if order is None:
        raise ValueError(f"not a plain CDR payload (encapsulation {bytes(data[:2])!r})")
    return order


def header_stamp_ns(data: bytes) -> int | None:
    """Header stamp (ns) of a serialized message whose first field is a std_msgs/Header: the
    CDR encapsulation (4 bytes) is followed by stamp.sec (int32) and stamp.nanosec (uint32).
    None for data too short to hold them or not plain CDR (`_cdr_order`)."""
    if len(data) < 12:
        return None
    try:
        order = _cdr_order(data)
    except ValueError:
        return None
    sec, nsec = struct.unpack_from(order + "iI", data, 4)
    return int(sec) * 1_000_000_000 + int(nsec)


def step_ack_from_cdr(data: bytes) -> tuple[str, int]:
    """(node, stamp in ns) of a serialized sar_interfaces/StepAck (string node, uint64 step,
    builtin_interfaces/Time stamp), read without building the message: the simulator takes
    one per consumer and step while the whole mission waits for the last. The same values
    as deserializing and reading ``node`` and ``time_to_ns(stamp)``.

    Raises:
        ValueError: not plain CDR or too short for that layout.
    """
    order = _cdr_order(data)
    try:
        (n,) = struct.unpack_from(order + "I", data, 4)
        node = bytes(data[8:8 + n - 1]).decode() if n else ""
        off = 4 + n                         # offsets count from the payload, after 4 bytes
        off += -off % 8                     # uint64 step
        sec, nanosec = struct.unpack_from(order + "iI", data, 4 + off + 8)
    except (struct.error, UnicodeDecodeError) as e:
        raise ValueError(f"truncated or malformed CDR payload: {e}") from None
    return node, sec * 1_000_000_000 + nanosec


def stamped_pose_from_cdr(data: bytes, strings_after_header: int = 0) -> StampedPose2D:
    """The header stamp and the planar pose of a serialized message laid out as std_msgs/Header,
    `strings_after_header` more strings, then geometry_msgs/Pose: PoseWithCovarianceStamped
    and PoseStamped (0), nav_msgs/Odometry (1: child_frame_id). Reads the few fields a
    subscriber of ``raw=True`` needs without building the message's ~15 Python objects
    (deserializing an Odometry costs ~100-300 us, this ~3 us); same values as
    deserializing and reading ``time_to_sec``, ``time_to_ns`` and ``quaternion_to_yaw``.

    Raises:
        ValueError: not plain CDR (XCDR1) or too short for that layout.
    """
    order = _cdr_order(data)
    try:
        sec, nanosec, n = struct.unpack_from(order + "iII", data, 4)
        frame_id = bytes(data[16:16 + n - 1]).decode()
        off = 12 + n                        # offsets count from the payload, after 4 bytes
        for _ in range(strings_after_header):
            off += -off % 4
            (n,) = struct.unpack_from(order + "I", data, 4 + off)
            off += 4 + n
        off += -off % 8
        x, y, _z, qx, qy, qz, qw = struct.unpack_from(order + "7d", data, 4 + off)
    except (struct.error, UnicodeDecodeError) as e:
        raise ValueError(f"truncated or malformed CDR payload: {e}") from None
    return StampedPose2D(sec * 1_000_000_000 + nanosec, float(sec) + float(nanosec) * 1e-9,
                         frame_id, np.array([x, y, _yaw(qx, qy, qz, qw)]))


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



def stamped_pose_of(msg, msg_type: type, strings_after_header: int = 0) -> StampedPose2D:
    """The header stamp and planar pose of a message laid out as `stamped_pose_from_cdr`
    describes, given as its serialized bytes (a ``raw=True`` subscription) or as the message
    object: the same values either way. Bytes it cannot read (another encoding) are
    deserialized as `msg_type` first."""
    if isinstance(msg, (bytes, bytearray, memoryview)):
        try:
            return stamped_pose_from_cdr(msg, strings_after_header)
        except ValueError:
            from rclpy.serialization import deserialize_message

            msg = deserialize_message(bytes(msg), msg_type)
    p = msg.pose.pose if hasattr(msg.pose, "pose") else msg.pose
    return StampedPose2D(time_to_ns(msg.header.stamp), time_to_sec(msg.header.stamp),
                         msg.header.frame_id, np.array([p.position.x, p.position.y,
                                                        quaternion_to_yaw(p.orientation)]))

def step_ack_of(msg) -> tuple[str, int]:
    """(node, stamp in ns) of a StepAck given as its serialized bytes (a ``raw=True``
    subscription) or as the message object: the same values either way. Bytes it cannot
    read (another encoding) are deserialized first."""
    if isinstance(msg, (bytes, bytearray, memoryview)):
        try:
            return step_ack_from_cdr(msg)
        except ValueError:
            from rclpy.serialization import deserialize_message

            from sar_interfaces.msg import StepAck

            msg = deserialize_message(bytes(msg), StepAck)
    return msg.node, time_to_ns(msg.stamp)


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
