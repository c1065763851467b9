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
import math
import sys
from dataclasses import dataclass

from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from nav_msgs.msg import OccupancyGrid
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

from sar_common.messages import header_stamp_ns, time_to_ns, time_to_sec
from sar_common.qos import ACK_QOS, MAP_QOS, RELIABLE_QOS
from sar_common.ros_utils import LockstepReady, run_node
from sar_interfaces.msg import MapAlignmentArray, RadioGraph, StepAck, TeamGoal
from sar_sim.radio import GROUND, Link, LinkGraph
from sar_sim.relay import COMPONENT_DEFAULTS as _RELAY
from sar_sim.relay import Delivery, relay_from_parameters
from sar_sim.sim_messages import link_graph_msg as link_graph_to_msg

__all__ = ["RadioRelayNode", "header_stamp_ns", "link_graph_to_msg", "main",
           "msg_to_link_graph"]

STATUS_QOS = QoSProfile(depth=10)


def _compatible(sub: QoSProfile, offer: QoSProfile) -> bool:
    """Whether a subscription with ``sub`` connects to a publisher offering ``offer``."""
    if sub.reliability == ReliabilityPolicy.RELIABLE and \
            offer.reliability != ReliabilityPolicy.RELIABLE:
        return False
    return not (sub.durability == DurabilityPolicy.TRANSIENT_LOCAL
                and offer.durability != DurabilityPolicy.TRANSIENT_LOCAL)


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


@dataclass
class _Source:
    """A relayed source topic's subscription (QoS may be renegotiated, see check_sources)."""

    source: str
    msg_type: type
    qos: QoSProfile
    sub: object = None


# name -> (default, description, read-only). The one list of the relay's parameters (also read
# by `./sar run --param` checking); the relay component's own take its defaults from
# `sar_sim.relay.COMPONENT_DEFAULTS`.
PARAMETERS: dict[str, tuple[object, str, bool]] = {
    "robot_ids": (["r1", "r2", "r3"], "robot namespaces to relay for (string array, e.g. "
                  "[r1, r2])", True),
    "loss_probability": (
        _RELAY["loss_probability"], "base probability in [0, 1) that a message is lost on a "
        "perfect hop; per hop delivery = link quality * (1 - loss_probability)", False),
    "seed": (_RELAY["seed"], "seed of the message-loss draws (>= 0)", True),
    "redeliver_latched": (
        _RELAY["redeliver_latched"], "hand the last map/global map/alignments to a destination "
        "that missed it (link down, or lost) as soon as the link is up again", False),
    "discovery_period": (0.5, "how often to check that source publishers' QoS match the "
                         "relay's subscriptions (wall s, > 0); mismatched ones are "
                         "resubscribed", False),
    "latency": (_RELAY["latency"], "delivery delay per radio hop (s, node clock; 0 = "
                "immediate)", False),
    "bandwidth": (_RELAY["bandwidth"], "link throughput (bytes/s) adding size/bandwidth to the "
                  "delay; 0 = unlimited", False),
    "order_by_stamp": (
        _RELAY["order_by_stamp"], "route a message by the newest /sim/radio graph stamped at or "
        "before its header stamp (held until that graph is known), so lockstep runs do not "
        "depend on whether a message or the step's graph arrives first", False),
    "lockstep": (False, "acknowledge every /sim/radio graph on /sim/step_ack (StepAck, stamp = "
                 "the graph's stamp) once it is handled, so a lockstep simulator can wait for "
                 "the relay", True),
    "unlimited": (_RELAY["unlimited"], "unlimited communication (dissertation 5.2, fig. 5.9): "
                  "deliver every message whatever the radio links (graphs still order them by "
                  "stamp)", True),
    "store_and_forward": (
        _RELAY["store_and_forward"], "robots carry latched state for each other: each radio "
        "node keeps the newest robot map, global map and alignments it has seen and hands them "
        "on over any live link (one hop per graph; the chain with multi_hop), so a map reaches "
        "the ground through a team mate that comes into range later (needs latency 0, "
        "bandwidth 0)", True),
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
        status_period = float(self.get_parameter("status_period").value)
        discovery_period = float(self.get_parameter("discovery_period").value)
        self.lockstep = bool(self.get_parameter("lockstep").value)
        self.relay = relay_from_parameters(robots, {
            name: self.get_parameter(name).value for name in _RELAY})
        if not discovery_period > 0:
            raise ValueError(f"discovery_period must be > 0, got {discovery_period}")
        self.robots = robots
        self.latency, self.bandwidth = self.relay.latency, self.relay.bandwidth
        self._warned: set[str] = set()
        self.sources: list[_Source] = []
        self._pubs: dict[str, object] = {}

        for route in self.relay.routes.values():
            msg_type, qos = (TeamGoal, RELIABLE_QOS) if not route.latched else (
                (MapAlignmentArray, MAP_QOS) if route.source.endswith("alignments")
                else (OccupancyGrid, MAP_QOS))
            for topic in route.dests:
                self._publisher(msg_type, topic, qos)
            src = _Source(route.source, msg_type, qos)
            self.sources.append(src)
            self._subscribe(src, qos)

        self.status_pub = self.create_publisher(DiagnosticStatus, "/radio/status", STATUS_QOS)
        self.ack_pub = self.create_publisher(StepAck, "/sim/step_ack", ACK_QOS) \
            if self.lockstep else None
        self.create_subscription(RadioGraph, "/sim/radio", self.on_radio_graph, RELIABLE_QOS)
        # Ready once the robots' SLAM maps and team goals are matched too, so the first map is
        # relayed at the step it was published, not after discovery (which varies with load),
        # and no early team goal is lost.
        self.ready = LockstepReady(self, self.ack_pub, ["/sim/radio"] + [
            t for r in robots for t in (f"/{r}/map", f"/{r}/team_goal")]) \
            if self.lockstep else None
        if status_period > 0:
            self.create_timer(status_period, self.publish_status)
        self.create_timer(discovery_period, self.check_sources,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        if self.latency > 0 or self.bandwidth > 0:
            self.create_timer(0.02, self.release_due)
        self.get_logger().info(f"relaying for {robots}, loss {self.relay.loss_probability}"
                               + (", store and forward" if self.relay.store_and_forward else ""))

    # -- setup ------------------------------------------------------------------------------
    def _subscribe(self, src: _Source, qos: QoSProfile) -> None:
        if src.sub is not None:
            self.destroy_subscription(src.sub)
        src.qos = qos
        src.sub = self.create_subscription(src.msg_type, src.source,
                                           functools.partial(self.on_message, src.source), qos,
                                           raw=True)

    def check_sources(self) -> None:
        """Resubscribe a source whose publishers offer a QoS the subscription cannot match.

        The subscriptions start with the contract's QoS (maps transient local, goals reliable);
        a publisher offering less (volatile, best effort) would otherwise be silently cut off.
        """
        for route in self.sources:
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

    # -- callbacks: the component routes, the node publishes -------------------------------
    @property
    def graph(self) -> LinkGraph | None:
        return self.relay.graph

    @property
    def counters(self) -> dict[str, dict[str, int]]:
        return self.relay.counters

    def _now_ns(self) -> int:
        return self.get_clock().now().nanoseconds

    def _publish(self, deliveries: list[Delivery]) -> None:
        for d in deliveries:
            self._pubs[d.topic].publish(d.payload)

    def on_radio_graph(self, msg: RadioGraph) -> None:
        """New link graph: route what it releases, top up latched destinations."""
        if self.ready is not None:
            self.ready.stop()
        try:
            graph = msg_to_link_graph(msg)
        except ValueError as e:
            self._warn_once(f"graph:{e}", f"ignoring malformed /sim/radio message: {e}")
            self._ack(msg)   # handled (by ignoring it): a bad graph must not stall lockstep
            return
        out, changed = self.relay.on_graph(time_to_ns(msg.header.stamp), graph, self._now_ns())
        self._publish(out)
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

    def on_message(self, source: str, data: bytes) -> None:
        """A serialized message on a source topic (routed by its header stamp)."""
        data = bytes(data)
        self._publish(self.relay.on_message(source, data, header_stamp_ns(data), len(data),
                                            self._now_ns()))

    def release_due(self) -> None:
        self._publish(self.relay.release_due(self._now_ns()))

    def in_flight(self) -> int:
        """Deliveries waiting for their due time."""
        return self.relay.in_flight()

    def totals(self) -> dict[str, int]:
        return self.relay.totals()

    def publish_status(self) -> None:
        tot = self.totals()
        st = DiagnosticStatus(level=DiagnosticStatus.OK, name=self.get_fully_qualified_name(),
                              hardware_id="sim_radio")
        st.message = (f"relayed {tot['relayed']}, dropped {tot['dropped']}, "
                      f"blocked {tot['blocked']}")
        values = [KeyValue(key=k, value=str(v)) for k, v in tot.items()]
        values.append(KeyValue(key="in_flight", value=str(self.relay.in_flight())))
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
