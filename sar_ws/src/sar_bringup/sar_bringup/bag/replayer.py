"""``./sar replay BAG``: republish a recorded MCAP bag, with ``/clock`` from its log times.

Messages are republished as recorded bytes (no deserialisation) on publishers that offer the
recorded QoS (so maps come back transient local and late subscribers still get the last one).
``/clock`` is published from the bag's log times whenever they advance, so nodes with
``use_sim_time`` follow the recording (a recorded ``/clock`` topic is then not replayed).
Pacing: message k is sent (t_k - t_0) / rate wall seconds after the first; log times that go
backwards in file order are sent at once and never move ``/clock`` back.

A truncated or corrupt bag is replayed up to its last readable chunk; the command then says
where it stopped and exits 0 if anything was replayed, else 2 with one line.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from sar_bringup.bag.tool_session import bad_input, ros_tool_session, tool_args
from sar_common.bag import (
    BagError,
    BagReader,
    QosOffer,
    ReadStatus,
    TopicInfo,
    import_message_type,
    type_hash,
)
from sar_common.qos import CLOCK_QOS

CLOCK_TOPIC = "/clock"
VOLATILE_DEPTH = 100   # deep enough that a fast replay does not overrun reliable readers


def replay_qos(offers: list[QosOffer]) -> QoSProfile:
    """Publisher QoS for a recorded topic: the recorded offer if all publishers agreed.

    DDS discovery does not carry history depth (recorded as 0): latched topics then get depth 1
    (the last map), volatile ones ``VOLATILE_DEPTH``. Mixed offers fall back to reliable,
    volatile (as rosbag2 does).
    """
    kinds = {(o.reliability, o.durability) for o in offers}
    if len(kinds) != 1:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=VOLATILE_DEPTH,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
    qos = offers[0].to_rclpy()
    depth = max(o.depth for o in offers)
    if depth <= 0:
        depth = 1 if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL else VOLATILE_DEPTH
    qos.history = HistoryPolicy.KEEP_LAST
    qos.depth = depth
    return qos


def bag_topics(path) -> tuple[dict[str, TopicInfo], ReadStatus | None]:
    """Topics of a bag (``BagReader.topic_summary``).

    Raises:
        BagError: not an MCAP file / unreadable.
    """
    return BagReader(path).topic_summary()


@dataclass
class ReplayResult:
    """What a replay did: messages published, loops done, where the (last) read stopped."""

    published: int = 0
    wall_s: float = 0.0     # wall time from the first message's release to the last publish (s)
    loops: int = 0
    stopped: bool = False
    skipped_topics: list[str] = field(default_factory=list)
    status: ReadStatus | None = None


class ReplayerNode(Node):
    """Publishers for a bag's topics plus /clock; ``replay()`` drives it."""

    def __init__(self, **kwargs) -> None:
        super().__init__("replayer", **kwargs)
        self.clock_pub = self.create_publisher(Clock, CLOCK_TOPIC, CLOCK_QOS)
        self.pubs: dict[str, object] = {}
        self.last_clock_ns: int | None = None

    def prepare(self, topics: dict[str, TopicInfo], publish_clock: bool) -> list[str]:
        """Create one publisher per topic with its recorded QoS. Returns topics skipped."""
        skipped = []
        for name, info in sorted(topics.items()):
            if name in self.pubs or (publish_clock and name == CLOCK_TOPIC):
                continue
            try:
                msg_type = import_message_type(info.type)
            except BagError as e:
                self.get_logger().warning(f"not replaying {name}: {e}")
                skipped.append(name)
                continue
            local = type_hash(info.type)
            if info.type_hash and local and info.type_hash != local:
                # the bytes would not decode with this build's definition of the type
                self.get_logger().warning(
                    f"not replaying {name}: recorded {info.type} has hash {info.type_hash}, "
                    f"the installed definition {local}")
                skipped.append(name)
                continue
            self.pubs[name] = self.create_publisher(msg_type, name, replay_qos(info.qos))
        return skipped

    def subscribers_matched(self) -> bool:
        return all(p.get_subscription_count() > 0 for p in self.pubs.values())

    def publish_clock(self, t_ns: int) -> None:
        if self.last_clock_ns is not None and t_ns <= self.last_clock_ns:
            return
        self.last_clock_ns = t_ns
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(int(t_ns), 1_000_000_000)
        self.clock_pub.publish(msg)


def replay(node: ReplayerNode, path, topics: Iterable[str] | None = None, rate: float = 1.0,
           loops: int = 1, publish_clock: bool = True, delay: float = 1.0,
           stop: threading.Event | None = None,
           on_ready: Callable[[], None] | None = None) -> ReplayResult:
    """Replay the bag at ``path`` through ``node``.

    Args:
        topics: only these topics (None: all).
        rate: playback speed factor (> 0); 2.0 plays twice as fast as recorded.
        loops: number of passes (0: until ``stop`` is set).
        publish_clock: publish /clock from log times (and skip a recorded /clock).
        delay: wall seconds at most to wait for subscribers to match before the first message.
        stop: set it to end the replay early (from a signal handler or another thread).
        on_ready: called once the publishers exist, before the first message.
    Raises:
        BagError: the file is not a readable MCAP bag; ValueError: bad rate/loops.
    """
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be a finite number > 0, got {rate}")
    if loops < 0:
        raise ValueError(f"loops must be >= 0, got {loops}")
    stop = stop or threading.Event()
    wanted = set(topics) if topics else None
    all_topics, _ = bag_topics(path)
    chosen = {t: i for t, i in all_topics.items() if wanted is None or t in wanted}
    result = ReplayResult(skipped_topics=node.prepare(chosen, publish_clock))
    if on_ready is not None:
        on_ready()
    deadline = time.monotonic() + max(0.0, delay)
    while time.monotonic() < deadline and not stop.is_set() and not (
            node.pubs and node.subscribers_matched()):
        stop.wait(0.02)   # discovery: give subscribers a chance to match the new publishers
    first_wall = None
    while not stop.is_set() and (loops == 0 or result.loops < loops):
        reader = BagReader(path)
        wall0 = t0 = None
        for m in reader.messages(node.pubs.keys()):
            if stop.is_set():
                break
            if t0 is None:
                wall0, t0 = time.monotonic(), m.log_time
                # measured from the first message's release, not from after its publish call
                # (which can take milliseconds on a new publisher): then no replay at rate r
                # can report less than its log span / r
                first_wall = wall0 if first_wall is None else first_wall
            target = wall0 + max(0, m.log_time - t0) / 1e9 / rate
            while not stop.is_set() and (wait := target - time.monotonic()) > 0:
                stop.wait(min(wait, 0.05))
            if publish_clock:
                node.publish_clock(m.log_time)
            node.pubs[m.topic].publish(m.data)
            result.published += 1
            result.wall_s = time.monotonic() - first_wall
        result.status = reader.status
        result.loops += 1
        if not reader.status.complete or reader.status.messages == 0:
            break   # a damaged bag is replayed once; looping an empty one would spin
        node.last_clock_ns = None   # a new loop restarts the clock
    result.stopped = stop.is_set()
    return result


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bag", help="MCAP bag to replay")
    parser.add_argument("--topics", nargs="+", metavar="TOPIC", help="replay only these")
    parser.add_argument("--rate", type=float, default=1.0, metavar="R",
                        help="playback speed factor (> 0, default 1)")
    parser.add_argument("--loop", action="store_true", help="replay again until Ctrl-C")
    parser.add_argument("--no-clock", action="store_true",
                        help="do not publish /clock (replay a recorded /clock as is)")
    parser.add_argument("--delay", type=float, default=1.0, metavar="S",
                        help="wait up to S wall seconds for subscribers before starting")


def _bad(text: str) -> int:
    return bad_input("replay", text)


def main(args: argparse.Namespace | None = None) -> int:
    """Replay; 0 if anything was replayed, 2 (one line on stderr) for bad input / nothing."""
    args, ros_args = tool_args(args, add_arguments, "replayer")
    if not (math.isfinite(args.rate) and args.rate > 0):
        return _bad(f"--rate must be a finite number > 0, got {args.rate}")
    if not (math.isfinite(args.delay) and args.delay >= 0):
        return _bad(f"--delay must be >= 0 seconds, got {args.delay}")
    try:
        topics, _ = bag_topics(args.bag)
    except BagError as e:
        return _bad(str(e))
    if args.topics:
        missing = sorted(set(args.topics) - set(topics))
        if len(missing) == len(set(args.topics)):
            return _bad(f"none of {' '.join(args.topics)} is in {args.bag}")
    if not topics:
        return _bad(f"{args.bag} holds no readable topics")

    node = None
    result = None
    with ros_tool_session(ros_args) as stop:
        try:
            node = ReplayerNode()
            result = replay(node, args.bag, args.topics, args.rate, 0 if args.loop else 1,
                            not args.no_clock, args.delay, stop)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        except BagError as e:
            return _bad(str(e))
        finally:
            if node is not None:
                node.destroy_node()
    if result is None or result.published == 0:
        where = f" ({result.status.describe()})" if result and result.status else ""
        return _bad(f"nothing replayed from {args.bag}{where}")
    st = result.status
    if st is not None and not st.complete and not result.stopped:
        print(f"sar replay: bag damaged, replayed what was readable: {st.describe()}",
              file=sys.stderr)
    print(f"sar replay: published {result.published} messages in {result.loops} pass(es)"
          + (", stopped" if result.stopped else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
