"""The radio relay's routing rules as a plain component (no rclpy, no messages).

`RadioRelay` decides which message reaches which destination topic, and when, across the live
links of the simulator's link graphs (``sar_sim.radio``): robot maps to the ground station,
merged maps and alignments back to the robots, team goals to every other robot a robot
reaches. Maps, merged maps and alignments are latched: the last one per source is handed to a
destination that missed it as soon as a graph says the link is up again. Team goals are
events. Each delivery is drawn against its route's probability by a seeded ``LossModel``.

Lockstep ordering (``order_by_stamp``): a message is routed by the newest graph stamped at or
before its own stamp; one newer than every graph seen waits for the next graph, one older than
the current graph is routed by the graph of its stamp (the last ``GRAPH_HISTORY`` are kept)
and then topped up as each newer graph did. So whether a message or its step's graph arrives
first does not matter.

Unlimited communication (``unlimited``, dissertation 5.2 / fig. 5.9): every route delivers
whatever the links; the graphs still order messages by stamp.

Optional delay: ``latency`` s per hop plus size / ``bandwidth``; a delivery whose link is gone
when due is lost, and a newer latched message supersedes one still in flight.

Store and forward (``store_and_forward``, off by default): robots carry latched state for
each other. Every radio node keeps the newest copy of each latched message it has seen (a
robot's map, a robot's global map, the alignments); on each graph, and when a message is
routed, a node takes a newer copy from any node it reaches over the graph's links (one hop
per graph, the whole chain with ``multi_hop``), each hand-over drawn against that hop's
delivery probability. A destination is handed a copy newer than the last it got. So a map
reaches the ground station through a team mate that later comes into range, and a merged map
goes back the same way; this is the dissertation's "robots exchange their maps when they
enter each other's communication range" (5.4) with the ground station doing the merging.
Team goals stay events (direct links only).

Payloads are opaque: the node relays serialized bytes, the in-process runner message objects;
each caller passes the payload's header stamp and size. ``radio_relay_node`` is the adapter.
"""

from __future__ import annotations

import heapq
import itertools
from dataclasses import dataclass, field

from sar_sim.radio import GROUND, LinkGraph, LossModel

GRAPH_HISTORY = 64  # graphs kept for late messages (32 s at the default radio_period)


@dataclass(frozen=True)
class Delivery:
    """A payload to publish on a destination topic."""

    topic: str
    payload: object


@dataclass(order=True)
class _InFlight:
    """A delivery that passed the loss draw and is due at ``due_ns``."""

    due_ns: int
    seq: int
    route: Route = field(compare=False)
    dest: str = field(compare=False)
    payload: object = field(compare=False)


@dataclass
class Route:
    """One source topic and the destinations the relay may hand its messages to."""

    source: str
    src_node: str
    latched: bool
    dests: dict[str, str]                 # destination topic -> destination radio node
    last: object = None
    last_size: int = 0
    fresh: set[str] = field(default_factory=set)   # destinations that already have `last`
    in_flight: dict[str, _InFlight] = field(default_factory=dict)
    # store and forward: radio node -> (version, payload) it holds; destination topic -> the
    # version it was handed
    version: int = 0
    copies: dict[str, tuple[int, object]] = field(default_factory=dict)
    handed: dict[str, int] = field(default_factory=dict)


@dataclass(frozen=True)
class _Held:
    stamp_ns: int
    seq: int
    source: str
    payload: object
    size: int


def relay_routes(robots: list[str]) -> list[Route]:
    """The relay's routes for a team (DESIGN.md, "Topics")."""
    routes = []
    for k in robots:
        routes.append(Route(f"/{k}/map", k, True, {f"/ground/{k}/map": GROUND}))
        routes.append(Route(f"/ground/{k}/global_map", GROUND, True, {f"/{k}/global_map": k}))
        routes.append(Route(f"/{k}/team_goal", k, False,
                            {f"/{j}/team_goals": j for j in robots if j != k}))
    routes.append(Route("/ground/alignments", GROUND, True,
                        {f"/{k}/alignments": k for k in robots}))
    return routes


# The relay node's parameters that configure this component, with their defaults (the node
# declares them with these; `relay_from_parameters` fills in what a caller leaves out).
COMPONENT_DEFAULTS: dict[str, object] = {
    "loss_probability": 0.0, "seed": 0, "redeliver_latched": True, "latency": 0.0,
    "bandwidth": 0.0, "order_by_stamp": True, "unlimited": False, "store_and_forward": False}


def relay_from_parameters(robots: list[str], p: dict) -> RadioRelay:
    """The relay from the node's parameter values (missing ones take COMPONENT_DEFAULTS).

    Raises:
        ValueError: a value out of range.
    """
    v = {**COMPONENT_DEFAULTS, **{k: p[k] for k in COMPONENT_DEFAULTS if k in p}}
    return RadioRelay(robots, loss_probability=float(v["loss_probability"]),
                      seed=int(v["seed"]), redeliver_latched=bool(v["redeliver_latched"]),
                      latency=float(v["latency"]), bandwidth=float(v["bandwidth"]),
                      order_by_stamp=bool(v["order_by_stamp"]), unlimited=bool(v["unlimited"]),
                      store_and_forward=bool(v["store_and_forward"]))


def _topology(graph: LinkGraph) -> tuple:
    return (frozenset(frozenset((lk.a, lk.b)) for lk in graph.links), graph.reachable_ground)


class RadioRelay:
    """Routing, loss, latched re-delivery and delay of the radio relay (module docstring).

    Raises:
        ValueError: bad robot ids, loss probability, latency or bandwidth, or store and
            forward with a delay or without latched re-delivery.
    """

    def __init__(self, robots: list[str], loss_probability: float = 0.0, seed: int = 0,
                 redeliver_latched: bool = True, latency: float = 0.0, bandwidth: float = 0.0,
                 order_by_stamp: bool = True, unlimited: bool = False,
                 store_and_forward: bool = False) -> None:
        bad = [r for r in robots if not r or r == GROUND or "/" in r]
        if bad or len(set(robots)) != len(robots):
            raise ValueError(f"robot_ids must be distinct names without '/' and not "
                             f"'{GROUND}', got {robots}")
        if not 0.0 <= loss_probability < 1.0:
            raise ValueError(f"loss_probability must be in [0, 1), got {loss_probability}")
        if not (latency >= 0 and bandwidth >= 0 and latency < float("inf")
                and bandwidth < float("inf")):
            raise ValueError(f"latency and bandwidth must be finite and >= 0, got "
                             f"{latency}, {bandwidth}")
        if store_and_forward and (latency > 0 or bandwidth > 0 or not redeliver_latched):
            raise ValueError("store_and_forward needs latency 0, bandwidth 0 and "
                             "redeliver_latched (a carried copy has no delay model)")
        self.robots = list(robots)
        self.loss_probability = float(loss_probability)
        self.redeliver_latched = bool(redeliver_latched)
        self.latency, self.bandwidth = float(latency), float(bandwidth)
        self.order_by_stamp = bool(order_by_stamp)
        self.unlimited = bool(unlimited)
        self.store_and_forward = bool(store_and_forward) and not self.unlimited
        self._reach: tuple[object, dict] = (None, {})   # (graph, (src, dst) -> probability)
        self.loss = LossModel(int(seed))
        self.routes: dict[str, Route] = {r.source: r for r in relay_routes(self.robots)}
        self.counters = {f"{r.source}->{d}": {"relayed": 0, "dropped": 0, "blocked": 0}
                         for r in self.routes.values() for d in r.dests}
        self.graph: LinkGraph | None = None
        self.graph_stamp_ns = -1
        self._graphs: list[tuple[int, LinkGraph]] = []
        self._held: list[_Held] = []
        self._held_seq = itertools.count()   # arrival order among equal stamps
        self._queue: list[_InFlight] = []
        self._seq = itertools.count()

    # ----- inputs ---------------------------------------------------------------------------
    def on_graph(self, stamp_ns: int, graph: LinkGraph, now_ns: int = 0
                 ) -> tuple[list[Delivery], bool]:
        """A new link graph: release the messages it routes and top up latched destinations
        that became reachable. Returns (deliveries, whether the topology changed)."""
        out: list[Delivery] = []
        changed = self.graph is None or _topology(graph) != _topology(self.graph)
        self._release_held(stamp_ns, False, now_ns, out)   # older messages: previous graph
        self.graph, self.graph_stamp_ns = graph, stamp_ns
        self._graphs = [x for x in self._graphs if x[0] < stamp_ns][-(GRAPH_HISTORY - 1):] + \
            [(stamp_ns, graph)]
        out += self.release_due(now_ns)
        if self.redeliver_latched:
            for route in self.routes.values():
                self._top_up(route, None, now_ns, out)
        self._release_held(stamp_ns, True, now_ns, out)    # the step's own: this graph
        return out, changed

    def on_message(self, source: str, payload: object, stamp_ns: int | None, size: int = 0,
                   now_ns: int = 0) -> list[Delivery]:
        """A message on a source topic (stamp None: unknown); returns the deliveries now."""
        out: list[Delivery] = []
        if self.order_by_stamp and stamp_ns is not None:
            if self.graph is None or stamp_ns > self.graph_stamp_ns:
                self._held.append(_Held(stamp_ns, next(self._held_seq), source, payload, size))
                return out
            if stamp_ns < self.graph_stamp_ns:
                self._route_late(self.routes[source], payload, size, stamp_ns, now_ns, out)
                return out
        self._route(self.routes[source], payload, size, None, now_ns, out)
        return out

    def release_due(self, now_ns: int) -> list[Delivery]:
        """Deliveries whose delay has passed; those whose link broke meanwhile are lost."""
        out: list[Delivery] = []
        while self._queue and self._queue[0].due_ns <= now_ns:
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
            self._hand_over(route, dest, item.payload, out)
        return out

    # ----- routing --------------------------------------------------------------------------
    def _route_late(self, route: Route, payload, size: int, ns: int, now_ns: int,
                    out: list) -> None:
        """Route by the graph of the message's stamp, then top latched state up as each newer
        graph did on arrival (the order a lockstep run without the overtaking would have)."""
        older = [g for s, g in self._graphs if s <= ns]
        self._route(route, payload, size, older[-1] if older else
                    (self._graphs[0][1] if self._graphs else None), now_ns, out)
        if route.latched and self.redeliver_latched:
            for _s, g in (x for x in self._graphs if x[0] > ns):
                self._top_up(route, g, now_ns, out)

    def _release_held(self, upto_ns: int, inclusive: bool, now_ns: int, out: list) -> None:
        def ready(h: _Held) -> bool:
            return h.stamp_ns < upto_ns or (inclusive and h.stamp_ns == upto_ns)

        due = sorted((h for h in self._held if ready(h)), key=lambda h: (h.stamp_ns, h.seq))
        if due:
            self._held = [h for h in self._held if not ready(h)]
            for h in due:
                self._route(self.routes[h.source], h.payload, h.size, None, now_ns, out)

    def _route(self, route: Route, payload, size: int, graph: LinkGraph | None, now_ns: int,
               out: list) -> None:
        route.last, route.last_size = payload, size
        if self.store_and_forward and route.latched:
            route.version += 1
            route.copies[route.src_node] = (route.version, payload)
            self._carry(route, graph, out)
            return
        route.fresh.clear()
        for dest in route.dests:
            self._deliver(route, dest, graph, now_ns, out)

    def _top_up(self, route: Route, graph: LinkGraph | None, now_ns: int, out: list) -> None:
        if self.store_and_forward and route.latched:
            self._carry(route, graph, out)
            return
        if route.latched and route.last is not None:
            for dest in route.dests:
                if (dest not in route.fresh and dest not in route.in_flight
                        and self._probability(route, dest, graph) > 0.0):
                    self._deliver(route, dest, graph, now_ns, out)

    def _carry(self, route: Route, graph: LinkGraph | None, out: list) -> None:
        """Store and forward on one graph: every node takes the newest copy it reaches (one
        draw per hop taken, newest holder first), then destinations get what is new to them."""
        g = graph if graph is not None else self.graph
        if g is None or not route.copies:
            return
        held = sorted(route.copies.items(), key=lambda kv: (-kv[1][0], kv[0]))
        for node in g.nodes:
            mine = route.copies.get(node, (0, None))[0]
            for holder, copy in held:
                if copy[0] <= mine:
                    break
                if holder == node:
                    continue
                p = self._reach_probability(g, holder, node)
                if p > 0.0 and self.loss.delivered(f"{route.source}:{holder}->{node}", p):
                    route.copies[node] = copy
                    break
        for dest, node in route.dests.items():
            version, payload = route.copies.get(node, (0, None))
            if version > route.handed.get(dest, 0):
                route.handed[dest] = version
                self._hand_over(route, dest, payload, out)

    def _reach_probability(self, g: LinkGraph, src: str, dst: str) -> float:
        """g.delivery_probability, remembered for the graph at hand (carrying asks it for
        every pair of nodes and latched route)."""
        if self._reach[0] is not g:
            self._reach = (g, {})
        memo = self._reach[1]
        p = memo.get((src, dst))
        if p is None:
            p = memo[(src, dst)] = g.delivery_probability(src, dst, self.loss_probability)
        return p

    def _probability(self, route: Route, dest: str, graph: LinkGraph | None = None) -> float:
        g = graph if graph is not None else self.graph
        if g is None:
            return 0.0
        if self.unlimited:   # every route delivers (the graphs still order by stamp)
            return 1.0
        dst_node = route.dests[dest]
        robot = dst_node if route.src_node == GROUND else route.src_node
        if (route.src_node == GROUND or dst_node == GROUND) and not g.reaches_ground(robot):
            return 0.0
        return g.delivery_probability(route.src_node, dst_node, self.loss_probability)

    def _deliver(self, route: Route, dest: str, graph: LinkGraph | None, now_ns: int,
                 out: list) -> None:
        key = f"{route.source}->{dest}"
        p = self._probability(route, dest, graph)
        if p <= 0.0:
            self.counters[key]["blocked"] += 1
            return
        if not self.loss.delivered(key, p):
            self.counters[key]["dropped"] += 1
            return
        delay = self._delay(route, dest, route.last_size, graph)
        if delay <= 0.0:
            self._hand_over(route, dest, route.last, out)
            return
        item = _InFlight(now_ns + int(round(delay * 1e9)), next(self._seq), route, dest,
                         route.last)
        if route.latched:
            route.in_flight[dest] = item   # an older one still in flight is superseded
        heapq.heappush(self._queue, item)

    def _delay(self, route: Route, dest: str, size: int, graph: LinkGraph | None) -> float:
        """latency per hop + size / bandwidth (s)."""
        if self.latency <= 0.0 and self.bandwidth <= 0.0:
            return 0.0
        g = graph if graph is not None else self.graph
        path = g.route(route.src_node, route.dests[dest], self.loss_probability) if g else None
        hops = len(path) - 1 if path else 1
        return self.latency * hops + (size / self.bandwidth if self.bandwidth > 0 else 0.0)

    def _hand_over(self, route: Route, dest: str, payload, out: list) -> None:
        out.append(Delivery(dest, payload))
        route.fresh.add(dest)
        self.counters[f"{route.source}->{dest}"]["relayed"] += 1

    # ----- status ---------------------------------------------------------------------------
    def held(self) -> int:
        """Messages waiting for the graph of their step."""
        return len(self._held)

    def delay(self, source: str, dest: str, size: int) -> float:
        """Delivery delay (s) of `size` bytes from `source` to `dest` under the current graph."""
        return self._delay(self.routes[source], dest, size, None)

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
