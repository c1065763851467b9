"""The one conversion point between ROS messages and the cores' numpy types."""

from __future__ import annotations

import array
import math
import struct
from typing import NamedTuple

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import Quaternion
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import LaserScan

from sar_common.grid import GridMeta
from sar_common.validation import (
    DEFAULT_MAX_GRID_CELLS,
    DEFAULT_MAX_GRID_DIM,
    CleanScan,
    ScanValidationError,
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


class ScanFields(NamedTuple):
    """The fields of a sensor_msgs/LaserScan its readers use (`scan_to_clean` takes these or
    the message): t = sec + nanosec * 1e-9 (as `time_to_sec`), ranges float32."""

    stamp_ns: int
    t: float
    frame_id: str
    angle_min: float
    angle_max: float
    angle_increment: float
    range_min: float
    range_max: float
    ranges: np.ndarray


def scan_from_cdr(data: bytes) -> ScanFields:
    """A serialized LaserScan's header stamp, frame, geometry and ranges, read without
    building the message (deserializing one of 360 beams costs ~40-140 us; the simulator
    sends one per robot and step to its SLAM and its explorer); the same values as
    deserializing. The ranges are a read-only view of `data`.

    Raises:
        ValueError: not plain CDR or too short for that layout.
    """
    order = _cdr_order(data)
    try:
        sec, nanosec, n = struct.unpack_from(order + "iII", data, 4)
        frame_id = bytes(data[16:16 + n - 1]).decode()
        off = 12 + n                        # offsets count from the payload, after 4 bytes
        off += -off % 4
        a_min, a_max, a_inc, _time_inc, _scan_time, r_min, r_max, count = struct.unpack_from(
            order + "7fI", data, 4 + off)
        off += 32
        if 4 + off + 4 * count > len(data):
            raise struct.error(f"{count} ranges do not fit in {len(data)} bytes")
        ranges = np.frombuffer(data, dtype=order + "f4", count=count, offset=4 + off)
    except (struct.error, UnicodeDecodeError) as e:
        raise ValueError(f"truncated or malformed CDR payload: {e}") from None
    return ScanFields(sec * 1_000_000_000 + nanosec, float(sec) + float(nanosec) * 1e-9,
                      frame_id, a_min, a_max, a_inc, r_min, r_max, ranges)


class MessageReadError(ValueError):
    """Serialized bytes that are not the message they were received as."""


def deserialize_bytes(data: bytes | bytearray | memoryview, msg_type: type):
    """rclpy's ``deserialize_message`` with its failure as a MessageReadError (rclpy raises
    an RMWError, a RuntimeError, for bytes that are no `msg_type`)."""
    from rclpy.serialization import deserialize_message

    try:
        return deserialize_message(bytes(data), msg_type)
    except RuntimeError as e:
        raise MessageReadError(f"unreadable {msg_type.__name__} bytes ({e})") from None


def scan_of(msg) -> ScanFields:
    """`ScanFields` of a LaserScan given as its serialized bytes (a ``raw=True``
    subscription) or as the message object: the same values either way. Bytes it cannot read
    (another encoding) are deserialized first.

    Raises:
        MessageReadError: bytes that are no LaserScan either."""
    if isinstance(msg, (bytes, bytearray, memoryview)):
        try:
            return scan_from_cdr(msg)
        except ValueError:
            msg = deserialize_bytes(msg, LaserScan)
    return ScanFields(time_to_ns(msg.header.stamp), time_to_sec(msg.header.stamp),
                      msg.header.frame_id, msg.angle_min, msg.angle_max, msg.angle_increment,
                      msg.range_min, msg.range_max, np.asarray(msg.ranges, dtype=np.float32))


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
    deserialized as `msg_type` first.

    Raises:
        MessageReadError: bytes that are no `msg_type` either."""
    if isinstance(msg, (bytes, bytearray, memoryview)):
        try:
            return stamped_pose_from_cdr(msg, strings_after_header)
        except ValueError:
            msg = deserialize_bytes(msg, msg_type)
    p = msg.pose.pose if hasattr(msg.pose, "pose") else msg.pose
    return StampedPose2D(time_to_ns(msg.header.stamp), time_to_sec(msg.header.stamp),
                         msg.header.frame_id, np.array([p.position.x, p.position.y,
                                                        quaternion_to_yaw(p.orientation)]))

def step_ack_of(msg) -> tuple[str, int]:
    """(node, stamp in ns) of a StepAck given as its serialized bytes (a ``raw=True``
    subscription) or as the message object: the same values either way. Bytes it cannot
    read (another encoding) are deserialized first.

    Raises:
        MessageReadError: bytes that are no StepAck either."""
    if isinstance(msg, (bytes, bytearray, memoryview)):
        try:
            return step_ack_from_cdr(msg)
        except ValueError:
            from sar_interfaces.msg import StepAck

            msg = deserialize_bytes(msg, StepAck)
    return msg.node, time_to_ns(msg.stamp)


class CdrWriter:
    """Plain little-endian CDR (XCDR1) laid out as rclpy's ``serialize_message`` lays it out
    (with zero padding, where that leaves the padding uninitialised), for publishing a large
    message as bytes (``publisher.publish`` takes them) without building its Python objects:
    a Point object costs ~1 us to create and again to convert, and a frontier marker has
    thousands. Alignment counts from the payload's start, after the 4-byte encapsulation
    header. Fields are written in the message definition's order; `marker` writes a
    visualization_msgs/Marker."""

    def __init__(self) -> None:
        self._parts: list[bytes] = [b"\x00\x01\x00\x00"]
        self._size = 0                       # payload bytes so far

    def _put(self, data: bytes, align: int) -> None:
        pad = -self._size % align
        if pad:
            self._parts.append(b"\x00" * pad)
        self._parts.append(data)
        self._size += pad + len(data)

    def int32(self, *values: int) -> CdrWriter:
        self._put(struct.pack(f"<{len(values)}i", *values), 4)
        return self

    def uint32(self, value: int) -> CdrWriter:
        self._put(struct.pack("<I", value), 4)
        return self

    def bool(self, value: bool) -> CdrWriter:
        self._put(b"\x01" if value else b"\x00", 1)
        return self

    def float32(self, *values: float) -> CdrWriter:
        self._put(struct.pack(f"<{len(values)}f", *values), 4)
        return self

    def float64(self, *values: float) -> CdrWriter:
        self._put(struct.pack(f"<{len(values)}d", *values), 8)
        return self

    def string(self, text: str) -> CdrWriter:
        data = text.encode() + b"\x00"
        self._put(struct.pack("<I", len(data)) + data, 4)
        return self

    def sequence(self, rows: np.ndarray, dtype: str, align: int) -> CdrWriter:
        """A sequence of fixed-size elements given as the rows of `rows` (Point[] as an
        (N, 3) float64 array: elements back to back, each aligned to `align`)."""
        arr = np.ascontiguousarray(rows, dtype=dtype)
        self.uint32(len(arr))
        if len(arr):
            self._put(arr.tobytes(), align)
        return self

    def header(self, stamp_ns: int, frame_id: str) -> CdrWriter:
        """std_msgs/Header: stamp (int32 sec, uint32 nanosec) and frame_id."""
        self.int32(stamp_ns // 1_000_000_000).uint32(stamp_ns % 1_000_000_000)
        return self.string(frame_id)

    def marker(self, stamp_ns: int, frame_id: str, ns: str, marker_id: int,
               marker_type: int, action: int, position: tuple = (0.0, 0.0, 0.0),
               scale: tuple = (0.0, 0.0, 0.0), color: tuple = (0.0, 0.0, 0.0, 0.0),
               points_xy: np.ndarray | None = None) -> CdrWriter:
        """A visualization_msgs/Marker with identity orientation, no lifetime, not frame
        locked, `points_xy` ((N, 2), z 0) as its points and no per-point colours, texture,
        text or mesh."""
        self.header(stamp_ns, frame_id).string(ns).int32(marker_id, marker_type, action)
        self.float64(*position, 0.0, 0.0, 0.0, 1.0).float64(*scale).float32(*color)
        self.int32(0).uint32(0).bool(False)                 # lifetime, frame_locked
        xy = np.zeros((0, 2)) if points_xy is None else np.asarray(points_xy, np.float64)
        xyz = np.zeros((len(xy), 3))
        xyz[:, :2] = xy.reshape(-1, 2)
        self.sequence(xyz, "<f8", 8).uint32(0)              # points, colors
        self.string("").header(0, "").string("").uint32(0)  # texture_resource, texture
        self.uint32(0).string("").string("")                # uv_coordinates, text, mesh
        return self.string("").uint32(0).bool(False)        # mesh_file, embedded materials

    def getvalue(self) -> bytes:
        return b"".join(self._parts)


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


def checked_scan(msg) -> tuple[ScanFields | None, CleanScan | None, str]:
    """A LaserScan, as the message or its serialized bytes, read and checked once for every
    node that takes scans: its fields (None when the bytes cannot be read at all, so there is
    no stamp either), the cleaned scan (None when malformed) and why not."""
    try:
        scan = scan_of(msg)
    except MessageReadError as e:
        return None, None, str(e)
    try:
        return scan, scan_to_clean(scan), ""
    except ScanValidationError as e:
        return scan, None, str(e)


def scan_to_clean(msg: LaserScan | ScanFields) -> CleanScan:
    """sensor_msgs/LaserScan (or its `ScanFields`) -> CleanScan (geometry checked, bad beams
    classified).

    Raises:
        ScanValidationError: when the angle or range fields themselves are unusable.
    """
    ranges = np.asarray(msg.ranges, dtype=np.float32)
    validate_scan_fields(msg.angle_min, msg.angle_max, msg.angle_increment, ranges.size,
                         msg.range_min, msg.range_max)
    return sanitize_scan(ranges, msg.angle_min, msg.angle_increment, msg.range_min,
                         msg.range_max)
