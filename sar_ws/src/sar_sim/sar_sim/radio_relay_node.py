"""The radio relay: the only path between robots and the ground station (DESIGN.md, "Topics").

It carries, across live links of the current ``/sim/radio`` graph only (link model in
``sar_sim.radio``):

* ``/rK/map`` -> ``/ground/rK/map`` while rK reaches the ground station;
* ``/ground/rK/global_map`` -> ``/rK/global_map`` and ``/ground/alignments`` ->
  ``/rK/alignments`` while rK reaches the ground station;
* ``/rK/team_goal`` -> ``/rJ/team_goals`` for every other robot J that K reaches (directly, or
  through relays when the graph is multi-hop).

Messages stay serialized (raw subscriptions and ``publish(bytes)``), so the relay costs one copy
per delivery whatever the message size. Each delivery is drawn against the route's probability
(product over hops of link quality times 1 - ``loss_probability``) by a seeded ``LossModel``.
Maps, global maps and alignments are latched state: the relay keeps the last one per topic and
hands it to a destination that has not got it yet whenever the graph says the link is up again
(on reconnection, or after a loss). Team goals are events and are not repeated.
Optionally messages take time: ``latency`` seconds per hop plus size / ``bandwidth`` (node clock,
so sim time under ``use_sim_time``); a message whose link is gone when it is due is lost, and a
newer map supersedes one still in flight to the same destination.
Counters of relayed / dropped (lost) / blocked (no link) messages go to ``/radio/status``.
"""

from __future__ import annotations

import functools
import heapq
import itertools
import math
import struct
import sys
from dataclasses import dataclass, field

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from nav_msgs.msg import OccupancyGrid
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from sar_common.messages import time_to_sec
from sar_common.qos import ACK_QOS, MAP_QOS, RELIABLE_QOS
from sar_common.ros_utils import LockstepReady, run_node
from sar_interfaces.msg import MapAlignmentArray, RadioGraph, RadioLink, StepAck, TeamGoal
from sar_sim.radio import GROUND, Link, LinkGraph, LossModel

STATUS_QOS = QoSProfile(depth=10)
GRAPH_HISTORY = 64  # graphs kept for late messages (32 s at the default radio_period)


def _compatible(sub: QoSProfile, offer: QoSProfile) -> bool:
    """Whether a subscription with ``sub`` connects to a publisher offering ``offer``."""
    if sub.reliability == ReliabilityPolicy.RELIABLE and \
            offer.reliability != ReliabilityPolicy.RELIABLE:
        return False
    return not (sub.durability == DurabilityPolicy.TRANSIENT_LOCAL
                and offer.durability != DurabilityPolicy.TRANSIENT_LOCAL)


def link_graph_to_msg(graph: LinkGraph, stamp=None, frame_id: str = "world") -> RadioGraph:
    """sar_sim.radio.LinkGraph -> sar_interfaces/RadioGraph (for the simulator's /sim/radio)."""
    msg = RadioGraph()
    msg.header.frame_id = frame_id
    if stamp is not None:
        msg.header.stamp = stamp
    msg.nodes = list(graph.nodes)
    msg.links = [RadioLink(a=lk.a, b=lk.b, distance=float(lk.distance),
                           quality=float(lk.quality), attenuation_db=float(lk.attenuation_db))
                 for lk in graph.links]
    msg.reachable_ground = sorted(graph.reachable_ground)
    msg.multi_hop = bool(graph.multi_hop)
    return msg


def msg_to_link_graph(msg: RadioGraph) -> LinkGraph:
    """sar_interfaces/RadioGraph -> LinkGraph, validated.

    ``reachable_ground`` is taken from the message (the simulator's verdict), links with
    quality 0 are dropped.

    Raises:
        ValueError: a link naming a node not in ``nodes``, a non-finite or out-of-range quality,
            or a robot in ``reachable_ground`` that is not a node.
    """
    nodes = list(msg.nodes)
    known = set(nodes)
    links = []
    for lk in msg.links:
        if lk.a not in known or lk.b not in known or lk.a == lk.b:
            raise ValueError(f"radio link {lk.a!r}-{lk.b!r} names unknown or identical nodes")
        q = float(lk.quality)
        if not (math.isfinite(q) and 0.0 <= q <= 1.0):
            raise ValueError(f"radio link {lk.a}-{lk.b} has quality {q}, expected 0..1")
        if q > 0.0:
            links.append(Link(lk.a, lk.b, float(lk.distance), q, float(lk.attenuation_db)))
    reach = set(msg.reachable_ground)
    if not reach <= known:
        raise ValueError(f"reachable_ground names unknown nodes {sorted(reach - known)}")
    return LinkGraph(tuple(nodes), tuple(links), frozenset(reach - {GROUND}), bool(msg.multi_hop))


@dataclass(order=True)
class _InFlight:
    """A delivery that passed the loss draw and is due at ``due_ns`` (node clock)."""

    due_ns: int
    seq: int
    route: _Route = field(compare=False)
    dest: str = field(compare=False)
    data: bytes = field(compare=False)


@dataclass
class _Route:
    """One source topic and the destinations the relay may hand its messages to."""

    source: str
    src_node: str
    latched: bool
    msg_type: type
    qos: QoSProfile
    sub: object = None
    # latched routes: the one delivery per destination topic still in flight
    in_flight: dict[str, _InFlight] = field(default_factory=dict)
    # destination topic -> (destination radio node, publisher)
    dests: dict[str, tuple[str, object]] = field(default_factory=dict)
    last: bytes | None = None
    # destination topics that already have ``last``
    fresh: set[str] = field(default_factory=set)


def header_stamp_ns(data: bytes) -> int | None:
    """Header stamp (ns) of a serialized message whose first field is a std_msgs/Header
    (every relayed type: OccupancyGrid, TeamGoal, MapAlignmentArray): the CDR encapsulation
    (4 bytes, byte 1 = 1 for little endian) is followed by stamp.sec (int32) and
    stamp.nanosec (uint32). None for data too short to hold them."""
    if len(data) < 12:
        return None
    sec, nsec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, 4)
    return int(sec) * 1_000_000_000 + int(nsec)


def _topology(graph) -> frozenset:
    """The set of linked pairs of a link graph."""
    return frozenset(frozenset((lk.a, lk.b)) for lk in graph.links)


# name -> (default, description, read-only). The one list of the relay's parameters (also read
# by `./sar run --param` checking).
PARAMETERS: dict[str, tuple[object, str, bool]] = {
    "robot_ids": (["r1", "r2", "r3"], "robot namespaces to relay for (string array, e.g. "
                  "[r1, r2])", True),
    "loss_probability": (0.0, "base probability in [0, 1) that a message is lost on a perfect "
                         "hop; per hop delivery = link quality * (1 - loss_probability)", False),
    "seed": (0, "seed of the message-loss draws (>= 0)", True),
    "redeliver_latched": (True, "hand the last map/global map/alignments to a destination that "
                          "missed it (link down, or lost) as soon as the link is up again",
                          False),
    "discovery_period": (0.5, "how often to check that source publishers' QoS match the "
                         "relay's subscriptions (wall s, > 0); mismatched ones are "
                         "resubscribed", False),
    "latency": (0.0, "delivery delay per radio hop (s, node clock; 0 = immediate)", False),
    "bandwidth": (0.0, "link throughput (bytes/s) adding size/bandwidth to the delay; 0 = "
                  "unlimited", False),
    "order_by_stamp": (True, "route a message by the newest /sim/radio graph stamped at or "
                       "before its header stamp (held until that graph is known), so lockstep "
                       "runs do not depend on whether a message or the step's graph arrives "
                       "first", False),
    "lockstep": (False, "acknowledge every /sim/radio graph on /sim/step_ack (StepAck, stamp = "
                 "the graph's stamp) once it is handled, so a lockstep simulator can wait for "
                 "the relay", True),
    "status_period": (1.0, "period of the /radio/status diagnostics (s, node clock; 0 = only "
                      "after graph changes)", False),
}


class RadioRelayNode(Node):
    """Relays robot <-> ground and robot <-> robot topics across live radio links only."""

    def __init__(self, **kwargs) -> None:
        super().__init__("radio_relay", **kwargs)
        for name, (default, text, read_only) in PARAMETERS.items():
            self.declare_parameter(name, default, ParameterDescriptor(description=text,
                                                                      read_only=read_only))
        robots = [str(r) for r in self.get_parameter("robot_ids").value]
        self.loss_probability = float(self.get_parameter("loss_probability").value)
        seed = int(self.get_parameter("seed").value)
        self.redeliver_latched = bool(self.get_parameter("redeliver_latched").value)
        status_period = float(self.get_parameter("status_period").value)
        discovery_period = float(self.get_parameter("discovery_period").value)
        self.lockstep = bool(self.get_parameter("lockstep").value)
        self.order_by_stamp = bool(self.get_parameter("order_by_stamp").value)
        self.graph_stamp_ns = -1
        # Recent graphs by stamp: a message that arrives after a newer graph (another
        # publisher's message overtook it) is still routed by the graph of its own step.
        self._graphs: list[tuple[int, LinkGraph]] = []
        self._held: list[tuple[int, int, _Route, bytes]] = []
        self._held_seq = itertools.count()   # arrival order among equal stamps
        self.latency = float(self.get_parameter("latency").value)
        self.bandwidth = float(self.get_parameter("bandwidth").value)
        if not (math.isfinite(self.latency) and self.latency >= 0
                and math.isfinite(self.bandwidth) and self.bandwidth >= 0):
            raise ValueError(f"latency and bandwidth must be finite and >= 0, got "
                             f"{self.latency}, {self.bandwidth}")
        self._queue: list[_InFlight] = []
        self._seq = itertools.count()
        if not discovery_period > 0:
            raise ValueError(f"discovery_period must be > 0, got {discovery_period}")
        bad = [r for r in robots if not r or r == GROUND or "/" in r]
        if bad or len(set(robots)) != len(robots):
            raise ValueError(f"robot_ids must be distinct names without '/' and not "
                             f"'{GROUND}', got {robots}")
        if not 0.0 <= self.loss_probability < 1.0:
            raise ValueError(f"loss_probability must be in [0, 1), got {self.loss_probability}")
        self.robots = robots
        self.loss = LossModel(seed)
        self.graph: LinkGraph | None = None
        self.counters: dict[str, dict[str, int]] = {}
        self._warned: set[str] = set()
        self._routes: list[_Route] = []
        self._pubs: dict[str, object] = {}

        for k in robots:
            self._add_route(f"/{k}/map", k, OccupancyGrid, MAP_QOS, latched=True,
                            dests=[(f"/ground/{k}/map", GROUND)])
            self._add_route(f"/ground/{k}/global_map", GROUND, OccupancyGrid, MAP_QOS,
                            latched=True, dests=[(f"/{k}/global_map", k)])
            self._add_route(f"/{k}/team_goal", k, TeamGoal, RELIABLE_QOS, latched=False,
                            dests=[(f"/{j}/team_goals", j) for j in robots if j != k])
        self._add_route("/ground/alignments", GROUND, MapAlignmentArray, MAP_QOS, latched=True,
                        dests=[(f"/{k}/alignments", k) for k in robots])

        self.status_pub = self.create_publisher(DiagnosticStatus, "/radio/status", STATUS_QOS)
        self.ack_pub = self.create_publisher(StepAck, "/sim/step_ack", ACK_QOS) \
            if self.lockstep else None
        self.create_subscription(RadioGraph, "/sim/radio", self.on_radio_graph, RELIABLE_QOS)
        self.ready = LockstepReady(self, self.ack_pub, ["/sim/radio"]) if self.lockstep \
            else None
        if status_period > 0:
            self.create_timer(status_period, self.publish_status)
        self.create_timer(discovery_period, self.check_sources,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        if self.latency > 0 or self.bandwidth > 0:
            self.create_timer(0.02, self.release_due)
        self.get_logger().info(f"relaying for {robots}, loss {self.loss_probability}")

    # -- setup ------------------------------------------------------------------------------
    def _add_route(self, source: str, src_node: str, msg_type, qos: QoSProfile, latched: bool,
                   dests: list[tuple[str, str]]) -> None:
        # Publishers are shared by topic: /rJ/team_goals is fed by every other robot's route.
        route = _Route(source, src_node, latched, msg_type, qos)
        for topic, node in dests:
            route.dests[topic] = (node, self._publisher(msg_type, topic, qos))
            self.counters[f"{source}->{topic}"] = {"relayed": 0, "dropped": 0, "blocked": 0}
        self._routes.append(route)
        self._subscribe(route, qos)

    def _subscribe(self, route: _Route, qos: QoSProfile) -> None:
        if route.sub is not None:
            self.destroy_subscription(route.sub)
        route.qos = qos
        route.sub = self.create_subscription(route.msg_type, route.source,
                                             functools.partial(self.on_message, route), qos,
                                             raw=True)

    def check_sources(self) -> None:
        """Resubscribe a source whose publishers offer a QoS the subscription cannot match.

        The subscriptions start with the contract's QoS (maps transient local, goals reliable);
        a publisher offering less (volatile, best effort) would otherwise be silently cut off.
        """
        for route in self._routes:
            offers = [i.qos_profile for i in self.get_publishers_info_by_topic(route.source)]
            if not offers or all(_compatible(route.qos, o) for o in offers):
                continue
            qos = QoSProfile(
                depth=route.qos.depth, history=route.qos.history,
                reliability=ReliabilityPolicy.RELIABLE if all(
                    o.reliability == ReliabilityPolicy.RELIABLE for o in offers)
                else ReliabilityPolicy.BEST_EFFORT,
                durability=DurabilityPolicy.TRANSIENT_LOCAL if all(
                    o.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offers)
                else DurabilityPolicy.VOLATILE)
            self._warn_once(f"qos:{route.source}:{qos.reliability}:{qos.durability}",
                            f"{route.source} is published with a QoS the relay's subscription "
                            f"cannot match; resubscribing {qos.reliability.name.lower()}, "
                            f"{qos.durability.name.lower()}")
            self._subscribe(route, qos)

    def _publisher(self, msg_type, topic: str, qos: QoSProfile):
        if topic not in self._pubs:
            self._pubs[topic] = self.create_publisher(msg_type, topic, qos)
        return self._pubs[topic]

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)

    # -- callbacks --------------------------------------------------------------------------
    def on_radio_graph(self, msg: RadioGraph) -> None:
        """New link graph: remember it, then top up latched destinations that became reachable."""
        if self.ready is not None:
            self.ready.stop()
        try:
            graph = msg_to_link_graph(msg)
        except ValueError as e:
            self._warn_once(f"graph:{e}", f"ignoring malformed /sim/radio message: {e}")
            self._ack(msg)   # handled (by ignoring it): a bad graph must not stall lockstep
            return
        # a change of topology, not of the distances and qualities every step brings
        changed = self.graph is None or (_topology(graph), graph.reachable_ground) != (
            _topology(self.graph), self.graph.reachable_ground)
        g_ns = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        self._release_held(g_ns, inclusive=False)   # older messages: the previous graph
        self.graph = graph
        self.graph_stamp_ns = g_ns
        self._graphs = [x for x in self._graphs if x[0] < g_ns][-(GRAPH_HISTORY - 1):] + \
            [(g_ns, graph)]
        self.release_due()
        if self.redeliver_latched:
            for route in self._routes:
                if route.latched and route.last is not None:
                    for topic in route.dests:
                        if (topic not in route.fresh and topic not in route.in_flight
                                and self._probability(route, topic) > 0.0):
                            self._deliver(route, topic)
        self._release_held(g_ns, inclusive=True)    # the step's own messages: this graph
        if changed:
            self.get_logger().debug(
                f"radio graph at t={time_to_sec(msg.header.stamp):.1f}: "
                f"{len(graph.links)} links, ground reached by {sorted(graph.reachable_ground)}")
            self.publish_status()
        self._ack(msg)

    def _ack(self, msg: RadioGraph) -> None:
        if self.ack_pub is not None:
            self.ack_pub.publish(StepAck(node=self.get_fully_qualified_name(), step=0,
                                         stamp=msg.header.stamp))

    def on_message(self, route: _Route, data: bytes) -> None:
        """A message on a source topic: route it by the newest link graph stamped at or before
        the message's own stamp (so a message and the graph of the same step meet in the same
        order whichever arrives first, as in a lockstep run); a message newer than every
        graph seen waits here for the next graph."""
        if self.order_by_stamp:
            ns = header_stamp_ns(data)
            if ns is not None and (self.graph is None or ns > self.graph_stamp_ns):
                self._held.append((ns, next(self._held_seq), route, bytes(data)))
                return
            if ns is not None and ns < self.graph_stamp_ns:
                self._route_late(route, data, ns)
                return
        self._route(route, data)

    def _route_late(self, route: _Route, data: bytes, ns: int) -> None:
        """A message stamped before the current graph: route it by the graph of its stamp,
        then top latched state up as each newer graph did on arrival (the order a lockstep
        run without the overtaking would have had)."""
        older = [g for s, g in self._graphs if s <= ns]
        self._route(route, data, older[-1] if older else
                    (self._graphs[0][1] if self._graphs else None))
        if route.latched and self.redeliver_latched:
            for _s, g in (x for x in self._graphs if x[0] > ns):
                for topic in route.dests:
                    if (topic not in route.fresh and topic not in route.in_flight
                            and self._probability(route, topic, g) > 0.0):
                        self._deliver(route, topic, g)

    def _release_held(self, upto_ns: int, inclusive: bool) -> None:
        due = sorted(h for h in self._held if h[0] < upto_ns or (inclusive and h[0] == upto_ns))
        if not due:
            return
        self._held = [h for h in self._held if not (h[0] < upto_ns
                                                    or (inclusive and h[0] == upto_ns))]
        for _ns, _k, route, data in due:
            self._route(route, data)

    def _route(self, route: _Route, data: bytes, graph: LinkGraph | None = None) -> None:
        """Hand a message to each destination reachable under `graph` (default the current
        one)."""
        route.last = bytes(data)
        route.fresh.clear()
        for topic in route.dests:
            self._deliver(route, topic, graph)

    # -- relay logic ------------------------------------------------------------------------
    def _probability(self, route: _Route, dest_topic: str, graph: LinkGraph | None = None
                     ) -> float:
        """Delivery probability of ``route`` to ``dest_topic`` under ``graph`` (default the
        current one)."""
        g = graph if graph is not None else self.graph
        if g is None:
            return 0.0
        dst_node = route.dests[dest_topic][0]
        robot = dst_node if route.src_node == GROUND else route.src_node
        if (route.src_node == GROUND or dst_node == GROUND) and not g.reaches_ground(robot):
            return 0.0
        return g.delivery_probability(route.src_node, dst_node, self.loss_probability)

    def _deliver(self, route: _Route, dest_topic: str, graph: LinkGraph | None = None
                 ) -> None:
        key = f"{route.source}->{dest_topic}"
        p = self._probability(route, dest_topic, graph)
        if p <= 0.0:
            self.counters[key]["blocked"] += 1
            return
        if not self.loss.delivered(key, p):
            self.counters[key]["dropped"] += 1
            return
        delay = self._delay(route, dest_topic, len(route.last), graph)
        if delay <= 0.0:
            self._publish(route, dest_topic, route.last)
            return
        item = _InFlight(self.get_clock().now().nanoseconds + int(round(delay * 1e9)),
                         next(self._seq), route, dest_topic, route.last)
        if route.latched:
            route.in_flight[dest_topic] = item   # an older one still in flight is superseded
        heapq.heappush(self._queue, item)

    def _delay(self, route: _Route, dest_topic: str, size: int,
               graph: LinkGraph | None = None) -> float:
        """latency per hop + size / bandwidth (s)."""
        if self.latency <= 0.0 and self.bandwidth <= 0.0:
            return 0.0
        g = graph if graph is not None else self.graph
        path = g.route(route.src_node, route.dests[dest_topic][0],
                       self.loss_probability) if g else None
        hops = len(path) - 1 if path else 1
        return self.latency * hops + (size / self.bandwidth if self.bandwidth > 0 else 0.0)

    def _publish(self, route: _Route, dest_topic: str, data: bytes) -> None:
        route.dests[dest_topic][1].publish(data)
        route.fresh.add(dest_topic)
        self.counters[f"{route.source}->{dest_topic}"]["relayed"] += 1

    def release_due(self) -> None:
        """Hand over the deliveries that are due; those whose link broke meanwhile are lost."""
        now = self.get_clock().now().nanoseconds
        while self._queue and self._queue[0].due_ns <= now:
            item = heapq.heappop(self._queue)
            route, dest = item.route, item.dest
            key = f"{route.source}->{dest}"
            if route.latched:
                if route.in_flight.get(dest) is not item:
                    self.counters[key]["dropped"] += 1     # superseded by a newer message
                    continue
                del route.in_flight[dest]
            if self._probability(route, dest) <= 0.0:
                self.counters[key]["dropped"] += 1         # the link went down in flight
                continue
            self._publish(route, dest, item.data)

    def in_flight(self) -> int:
        """Deliveries waiting for their due time."""
        return len(self._queue)

    def totals(self) -> dict[str, int]:
        """Summed counters over every route: relayed, dropped (lost), blocked (no link)."""
        out = {"relayed": 0, "dropped": 0, "blocked": 0}
        for c in self.counters.values():
            for k in out:
                out[k] += c[k]
        return out

    def publish_status(self) -> None:
        tot = self.totals()
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name=self.get_fully_qualified_name(),
                              hardware_id="sim_radio")
        st.message = (f"relayed {tot['relayed']}, dropped {tot['dropped']}, "
                      f"blocked {tot['blocked']}")
        values = [KeyValue(key=k, value=str(v)) for k, v in tot.items()]
        values.append(KeyValue(key="in_flight", value=str(len(self._queue))))
        g = self.graph
        values.append(KeyValue(key="reachable_ground",
                               value=",".join(sorted(g.reachable_ground)) if g else ""))
        values.append(KeyValue(key="links", value=",".join(
            f"{lk.a}-{lk.b}:{lk.quality:.2f}" for lk in g.links) if g else ""))
        for key, c in self.counters.items():
            values += [KeyValue(key=f"{key} {k}", value=str(v)) for k, v in c.items()]
        st.values = values
        self.status_pub.publish(st)


def main(args=None) -> int:
    return run_node(RadioRelayNode, "radio_relay", args)


if __name__ == "__main__":
    sys.exit(main())
