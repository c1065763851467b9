"""``./sar record``: record topics of a running graph into a rosbag2-compatible MCAP bag.

The recorder subscribes raw (serialized bytes, no deserialisation) to the topics it is given,
or with ``--all`` to every topic it discovers, re-polling the ROS graph so topics that appear
later are recorded too. Like rosbag2 it asks for the QoS the publishers offer (reliable only
if all of them are, transient local only if all of them are, so latched maps recorded late are
still received) and stores those offers with each topic. ``log_time`` is the recorder's clock
at reception (sim time under ``use_sim_time``), ``publish_time`` the middleware source stamp.

With ``--ready-topics`` (lockstep missions) it tells the simulator when it records each of them:
a "ready" StepAck stamped 0 on /sim/step_ack until their first message arrives, which a
simulator listing ``/recorder`` in its ``ready_consumers`` waits for before step 1, so the bag
holds the mission from its first step (the graph is polled every ``poll_period`` wall seconds:
under load the simulator could otherwise start before the recorder subscribes).

Chunks are written as soon as they fill and at least every ``flush_period`` wall seconds, so a
recorder that is killed leaves a bag readable up to the last chunk on disk. SIGINT / SIGTERM
stop it cleanly: the bag is finalised (summary, footer, rosbag2 metadata).
"""

from __future__ import annotations

import argparse
import sys
import threading
import time
from datetime import datetime
from pathlib import Path

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from sar_bringup.bag.tool_session import bad_input, ros_tool_session, tool_args
from sar_common.bag import (
    DEFAULT_CHUNK_SIZE,
    BagError,
    BagWriter,
    QosOffer,
    import_message_type,
    normalize_type,
)
from sar_common.qos import ACK_QOS
from sar_common.ros_utils import LockstepReady, make_executor


def request_qos(offers: list[QosOffer], depth: int) -> QoSProfile:
    """The subscription QoS that connects to every offer (rosbag2's adapt_request_to_offers)."""
    reliable = bool(offers) and all(o.reliability == "reliable" for o in offers)
    latched = bool(offers) and all(o.durability == "transient_local" for o in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE)


def is_hidden(topic: str) -> bool:
    return any(part.startswith("_") for part in topic.split("/"))


class RecorderNode(Node):
    """Records topics to an MCAP bag; call ``close()`` to finalise the file.

    Parameters (ROS): output, topics, all, queue_depth, poll_period, flush_period, chunk_size,
    compression.
    Raises:
        BagError: the output cannot be created; ValueError: bad parameters.
    """

    def __init__(self, **kwargs) -> None:
        super().__init__("recorder", **kwargs)
        d = ParameterDescriptor
        self.declare_parameter("output", "", d(description="bag file to write (.mcap); "
                                                           "must not exist", read_only=True))
        self.declare_parameter("topics", [""], d(description="absolute topic names to record"))
        self.declare_parameter("all", False, d(description="record every non-hidden topic "
                                                           "discovered, re-polling the graph"))
        self.declare_parameter("exclude", [""], d(
            description="with 'all': absolute topic names never recorded"))
        self.declare_parameter("ready_topics", [""], d(
            description="lockstep: send the simulator 'ready' acks once each of these topics "
                        "is recorded, until the first message of one arrives (the simulator's "
                        "ready_consumers)"))
        self.declare_parameter("queue_depth", 100, d(
            description="subscription depth per topic (messages), >= 1"))
        self.declare_parameter("poll_period", 0.5, d(
            description="graph re-poll period for new topics (wall s), > 0"))
        self.declare_parameter("flush_period", 1.0, d(
            description="write the open chunk to disk at least this often (wall s), > 0"))
        self.declare_parameter("chunk_size", DEFAULT_CHUNK_SIZE, d(
            description="chunk size (bytes) before a chunk is written, > 0"))
        self.declare_parameter("compression", "zstd", d(
            description="chunk compression: 'zstd' (default, as rosbag2's MCAP plugin "
                        "offers), 'lz4' or 'none'"))
        output = str(self.get_parameter("output").value)
        self.wanted = {t for t in self.get_parameter("topics").value if t}
        self.record_all = bool(self.get_parameter("all").value)
        self.excluded = {t for t in self.get_parameter("exclude").value if t}
        self.depth = int(self.get_parameter("queue_depth").value)
        poll = float(self.get_parameter("poll_period").value)
        flush = float(self.get_parameter("flush_period").value)
        chunk = int(self.get_parameter("chunk_size").value)
        compression = str(self.get_parameter("compression").value)
        if not output:
            raise ValueError("parameter 'output' (bag file) is required")
        if not self.wanted and not self.record_all:
            raise ValueError("nothing to record: give 'topics' or set 'all'")
        ready = [t for t in self.get_parameter("ready_topics").value if t]
        bad = [t for t in self.wanted | set(ready) if not t.startswith("/")]
        if bad:
            raise ValueError(f"topics must be absolute names, got {bad}")
        unrecorded = sorted(t for t in ready if t in self.excluded or not (
            self.record_all or t in self.wanted))
        if unrecorded:
            raise ValueError(f"ready_topics must be recorded, not {unrecorded}")
        if self.depth < 1 or not poll > 0 or not flush > 0:
            raise ValueError("queue_depth must be >= 1, poll_period and flush_period > 0")
        self.bag = BagWriter(output, chunk_size=chunk, compression=compression)
        self.counts: dict[str, int] = {}
        self._subs: dict[str, object] = {}
        self._skipped: set[str] = set()
        self._lock = threading.Lock()
        self.failed: str | None = None
        self.ready_topics = frozenset(ready)
        self._ready = None
        if ready:
            from sar_interfaces.msg import StepAck

            self._ready = LockstepReady(
                self, self.create_publisher(StepAck, "/sim/step_ack", ACK_QOS), ready,
                condition=lambda: self.ready_topics <= self._subs.keys())
        wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(poll, self.poll_graph, clock=wall)
        self.create_timer(flush, self.flush, clock=wall)
        self.poll_graph()

    def poll_graph(self) -> None:
        """Subscribe to wanted topics that have appeared since the last poll."""
        if self.bag.closed:
            return
        for topic, types in self.get_topic_names_and_types():
            if topic in self._subs or topic in self._skipped:
                continue
            if not (topic in self.wanted or (self.record_all and not is_hidden(topic)
                                             and topic not in self.excluded)):
                continue
            self._subscribe(topic, types)

    def _subscribe(self, topic: str, types: list[str]) -> None:
        if len(types) != 1:
            self._skip(topic, f"has several types {types}")
            return
        try:
            type_name = normalize_type(types[0])
            msg_type = import_message_type(type_name)
        except BagError as e:
            self._skip(topic, str(e))
            return
        infos = self.get_publishers_info_by_topic(topic)
        if not infos:
            return   # listed only by subscribers so far: wait for a publisher's QoS
        offers = [QosOffer.from_rclpy(i.qos_profile) for i in infos]
        hashes = {str(i.topic_type_hash) for i in infos} - {"INVALID"}
        try:
            self.bag.add_topic(topic, type_name, offers, hashes.pop() if len(hashes) == 1
                               else None)
        except BagError as e:
            self._skip(topic, str(e))
            return
        self.counts[topic] = 0
        def callback(data, info=None):
            # The SingleThreadedExecutor passes the message info (source timestamp) to a
            # two-argument callback; the EventsExecutor passes the message alone.
            self.on_message(topic, data, info)

        self._subs[topic] = self.create_subscription(
            msg_type, topic, callback, request_qos(offers, self.depth), raw=True)
        self.get_logger().info(f"recording {topic} [{type_name}]")

    def _skip(self, topic: str, why: str) -> None:
        self._skipped.add(topic)
        self.get_logger().warning(f"not recording {topic}: {why}")

    def on_message(self, topic: str, data: bytes, info) -> None:
        if self._ready is not None and topic in self.ready_topics:
            self._ready.stop()   # the simulator has started
            self._ready = None
        log_ns = self.get_clock().now().nanoseconds
        pub_ns = info.get("source_timestamp", log_ns) if isinstance(info, dict) else log_ns
        with self._lock:
            if self.bag.closed or self.failed:
                return
            try:
                self.bag.write(topic, data, max(0, int(log_ns)), max(0, int(pub_ns)))
            except (OSError, BagError) as e:   # disk full, file gone: say so once, go on
                self._fail(e)
                return
        self.counts[topic] += 1

    def flush(self) -> None:
        with self._lock:
            if self.failed:
                return
            try:
                self.bag.flush()
            except OSError as e:
                self._fail(e)

    def _fail(self, e: Exception) -> None:
        self.failed = str(e)
        self.get_logger().error(f"cannot write {self.bag.path}: {e}; recording stopped")

    def missing(self) -> list[str]:
        """Wanted topics that never appeared."""
        return sorted(self.wanted - set(self.counts))

    def close(self) -> None:
        """Stop recording and finalise the bag (idempotent)."""
        with self._lock:
            for sub in self._subs.values():
                self.destroy_subscription(sub)
            self._subs.clear()
            try:
                self.bag.close()
            except OSError as e:
                self._fail(e)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-o", "--output", help="bag file to write (default: "
                        "recording_YYYYmmdd_HHMMSS.mcap); must not exist")
    parser.add_argument("--topics", nargs="+", default=[], metavar="TOPIC",
                        help="absolute topic names to record")
    parser.add_argument("--all", action="store_true",
                        help="record every topic discovered (re-polling the graph)")
    parser.add_argument("--exclude", nargs="+", default=[], metavar="TOPIC",
                        help="with --all: absolute topic names not to record")
    parser.add_argument("--ready-topics", nargs="+", default=[], metavar="TOPIC",
                        help="lockstep: tell the simulator (its ready_consumers) once these "
                             "are recorded, so it starts only then")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="stop after S wall seconds (default: until Ctrl-C / SIGTERM)")
    parser.add_argument("--use-sim-time", action="store_true",
                        help="stamp log times with /clock instead of the wall clock")
    parser.add_argument("--flush-period", type=float, default=1.0, metavar="S",
                        help="write buffered messages to disk at least every S wall seconds")
    parser.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE, metavar="BYTES",
                        help="MCAP chunk size")
    parser.add_argument("--compression", default="zstd", choices=("zstd", "lz4", "none"),
                        help="chunk compression (default zstd)")


def _bad(text: str) -> int:
    return bad_input("record", text)


def main(args: argparse.Namespace | None = None) -> int:
    """Record until Ctrl-C / SIGTERM or --duration. 0 ok, 2 bad input (one line on stderr)."""
    args, ros_args = tool_args(args, add_arguments, "recorder")
    if not args.topics and not args.all:
        return _bad("give --topics TOPIC ... or --all")
    bad = [t for t in args.topics + args.exclude + args.ready_topics if not t.startswith("/")]
    if bad:
        return _bad(f"topics must be absolute names (start with '/'): {' '.join(bad)}")
    if args.exclude and not args.all:
        return _bad("--exclude needs --all")
    if args.duration is not None and not args.duration > 0:
        return _bad(f"--duration must be > 0 seconds, got {args.duration}")
    if not args.flush_period > 0 or args.chunk_size <= 0:
        return _bad("--flush-period and --chunk-size must be > 0")
    out = Path(args.output or datetime.now().strftime("recording_%Y%m%d_%H%M%S.mcap"))
    if out.exists():
        return _bad(f"{out} exists already (will not overwrite)")
    if not out.parent.is_dir():
        return _bad(f"directory {out.parent} does not exist")

    with ros_tool_session(ros_args) as stop:
        return _record(args, out, stop)


def _record(args: argparse.Namespace, out: Path, stop: threading.Event) -> int:
    """Record into `out` until `stop` is set, --duration passes or rclpy shuts down."""
    node = None
    executor = make_executor()
    try:
        overrides = [Parameter("output", value=str(out)), Parameter("all", value=args.all),
                     Parameter("topics", value=list(args.topics) or [""]),
                     Parameter("exclude", value=list(args.exclude) or [""]),
                     Parameter("ready_topics", value=list(args.ready_topics) or [""]),
                     Parameter("flush_period", value=float(args.flush_period)),
                     Parameter("chunk_size", value=int(args.chunk_size)),
                     Parameter("compression", value=str(args.compression))]
        if args.use_sim_time:
            overrides.append(Parameter("use_sim_time", value=True))
        try:
            node = RecorderNode(parameter_overrides=overrides)
        except (BagError, ValueError) as e:
            return _bad(str(e))
        executor.add_node(node)
        deadline = None if args.duration is None else time.monotonic() + args.duration
        while not stop.is_set() and rclpy.ok():
            if deadline is not None and time.monotonic() >= deadline:
                break
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            total = sum(node.counts.values())
            print(f"sar record: wrote {total} messages on {len(node.counts)} topics to {out}")
            if node.missing():
                print(f"sar record: never saw {' '.join(node.missing())}", file=sys.stderr)
            executor.remove_node(node)
            node.destroy_node()
        executor.shutdown()
    return 1 if node is not None and node.failed else 0


if __name__ == "__main__":
    sys.exit(main())
