"""The Foxglove bridge serves ROS topics on a loopback WebSocket with ros2msg schemas."""

import base64
import hashlib
import json
import os
import socket
import struct

import pytest

rclpy = pytest.importorskip("rclpy")
pytest.importorskip("foxglove")
from nav_msgs.msg import OccupancyGrid  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from sar_bringup.nodes.foxglove_bridge import FoxgloveBridge  # noqa: E402
from sar_common.qos import MAP_QOS  # noqa: E402
from sar_common.ros_utils import spin_until  # noqa: E402

pytestmark = pytest.mark.ros


def _ws_connect(port: int) -> tuple[socket.socket, bytes]:
    """Minimal RFC 6455 client handshake with the foxglove.sdk.v1 subprotocol."""
    sock = socket.create_connection(("127.0.0.1", port), timeout=5)
    key = base64.b64encode(os.urandom(16)).decode()
    sock.sendall((f"GET / HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nUpgrade: websocket\r\n"
                  f"Connection: Upgrade\r\nSec-WebSocket-Key: {key}\r\n"
                  "Sec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: foxglove.sdk.v1\r\n\r\n"
                  ).encode())
    head = b""
    while b"\r\n\r\n" not in head:
        head += sock.recv(4096)
    accept = base64.b64encode(hashlib.sha1(
        (key + "258EAFA5-E914-47DA-95CA-C5AB0DC85B11").encode()).digest()).decode()
    assert b"101" in head.split(b"\r\n")[0] and accept.encode() in head
    return sock, head.split(b"\r\n\r\n", 1)[1]  # and the bytes after the handshake


def _read_text_frames(sock: socket.socket, buf: bytes, want: int = 5) -> list[dict]:
    out = []
    sock.settimeout(1.0)
    for _ in range(50):
        while len(buf) >= 2:
            op, n = buf[0] & 0x0F, buf[1] & 0x7F
            off = 2
            if n == 126:
                n, off = struct.unpack(">H", buf[2:4])[0], 4
            elif n == 127:
                n, off = struct.unpack(">Q", buf[2:10])[0], 10
            if len(buf) < off + n:
                break
            payload, buf = buf[off:off + n], buf[off + n:]
            if op == 1:
                out.append(json.loads(payload))
        if len(out) >= want or any(m.get("op") == "advertise" for m in out):
            return out
        try:
            chunk = sock.recv(65536)
        except TimeoutError:
            continue
        if not chunk:
            break
        buf += chunk
    return out


def test_bridge_advertises_ros_topics(rclpy_context):
    pub_node = rclpy.create_node("grid_pub", context=rclpy_context)
    pub = pub_node.create_publisher(OccupancyGrid, "/r1/map", MAP_QOS)
    pub.publish(OccupancyGrid())
    bridge = FoxgloveBridge(context=rclpy_context, cli_args=["--ros-args", "-p", "port:=0"],
                            use_global_arguments=False)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(pub_node)
    ex.add_node(bridge)
    try:
        assert spin_until(ex, lambda: "/r1/map" in bridge.channels, timeout=10)
        sock, rest = _ws_connect(bridge.port)
        msgs = _read_text_frames(sock, rest)
        ads = [c for m in msgs if m.get("op") == "advertise" for c in m["channels"]]
        grid = [c for c in ads if c["topic"] == "/r1/map"]
        assert grid, msgs
        assert grid[0]["encoding"] == "cdr" and grid[0]["schemaEncoding"] == "ros2msg"
        assert grid[0]["schemaName"] == "nav_msgs/msg/OccupancyGrid"
        assert "MSG: nav_msgs/MapMetaData" in grid[0]["schema"]
        sock.close()
    finally:
        ex.shutdown()
        bridge.destroy_node()
        pub_node.destroy_node()
