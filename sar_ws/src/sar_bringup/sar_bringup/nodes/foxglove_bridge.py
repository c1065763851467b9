"""Live view in the Foxglove app: a Foxglove WebSocket server (foxglove-sdk, bound to
127.0.0.1) that forwards ROS topics byte for byte as ``ros2msg``/``cdr`` channels, with the
same schemas the bags carry. `./sar run --foxglove` starts it with the mission.

Open the Foxglove app, "Open connection", ``ws://127.0.0.1:8765`` (subprotocol
``foxglove.sdk.v1``); maps, scans, frontier markers and statuses appear under their ROS names.
"""

from __future__ import annotations

import sys

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from sar_bringup.bag.recorder import is_hidden, request_qos
from sar_common.bag import BagError, QosOffer, import_message_type, message_definition
from sar_common.ros_utils import report_unknown_parameters, run_node


class FoxgloveBridge(Node):
    """Forwards every (or the listed) topic to a Foxglove WebSocket server."""

    def __init__(self, **kwargs) -> None:
        super().__init__("foxglove_bridge", **kwargs)
        d = ParameterDescriptor
        self.declare_parameter("host", "127.0.0.1", d(description="address to bind (loopback "
                                                                    "by default)", read_only=True))
        self.declare_parameter("port", 8765, d(description="WebSocket port; 0 = any free port",
                                               read_only=True))
        self.declare_parameter("topics", [""], d(description="topics to forward; empty = all"))
        self.declare_parameter("poll_period", 1.0, d(description="graph re-poll period (wall s)"))
        report_unknown_parameters(self)
        import foxglove

        self._foxglove = foxglove
        host = str(self.get_parameter("host").value)
        port = int(self.get_parameter("port").value)
        self.wanted = {t for t in self.get_parameter("topics").value if t}
        self.server = foxglove.start_server(name="sar", host=host, port=port)
        self.port = self.server.port
        self.channels: dict[str, object] = {}
        self._subs: dict[str, object] = {}
        self._skipped: set[str] = set()
        self.forwarded = 0
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(float(self.get_parameter("poll_period").value), self.poll_graph,
                          clock=wall)
        self.get_logger().info(f"Foxglove WebSocket server on ws://{host}:{self.port}")
        self.poll_graph()

    def poll_graph(self) -> None:
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._skipped or is_hidden(topic):
                continue
            if self.wanted and topic not in self.wanted:
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if len(types) != 1 or not infos:
                continue
            try:
                msg_type = import_message_type(types[0])
                schema = self._foxglove.Schema(name=types[0], encoding="ros2msg",
                                               data=message_definition(types[0]).encode())
            except BagError as e:
                self._skipped.add(topic)
                self.get_logger().warning(f"not forwarding {topic}: {e}")
                continue
            channel = self._foxglove.Channel(topic, schema=schema, message_encoding="cdr")
            self.channels[topic] = channel
            offers = [QosOffer.from_rclpy(i.qos_profile) for i in infos]
            self._subs[topic] = self.create_subscription(
                msg_type, topic, lambda data, ch=channel: self._forward(ch, data),
                request_qos(offers, 10), raw=True)

    def _forward(self, channel, data: bytes) -> None:
        channel.log(bytes(data), log_time=self.get_clock().now().nanoseconds)
        self.forwarded += 1

    def destroy_node(self) -> None:
        try:
            self.server.stop()
        finally:
            super().destroy_node()


def main(args=None) -> int:
    return run_node(FoxgloveBridge, "foxglove_bridge", args)


if __name__ == "__main__":
    sys.exit(main())
