"""The radio relay through an rclpy executor: messages pass while linked, stop when the link
drops, resume after; multi-hop; seeded loss; bad input."""

from __future__ import annotations

import signal
import subprocess
import sys

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticStatus
from nav_msgs.msg import OccupancyGrid
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message

from sar_common.grid import GridMeta
from sar_common.messages import grid_to_msg
from sar_common.qos import MAP_QOS, RELIABLE_QOS
from sar_common.ros_utils import spin_until
from sar_interfaces.msg import MapAlignment, MapAlignmentArray, RadioGraph, TeamGoal
from sar_sim.radio import GROUND, Link, LinkGraph, LossModel
from sar_sim.radio_relay_node import RadioRelayNode, link_graph_to_msg, msg_to_link_graph

ROBOTS = ("r1", "r2", "r3")


T = 5.0  # bounded wait for something that must happen (s)


def graph_msg(links, multi_hop=False, robots=ROBOTS) -> RadioGraph:
    g = LinkGraph.from_links([GROUND, *robots], [Link(a, b, 1.0, q, 0.0) for a, b, q in links],
                             multi_hop)
    return link_graph_to_msg(g)


def map_msg(marker: int, frame="r1/map") -> OccupancyGrid:
    occ = np.full((4, 5), marker, dtype=np.int8)
    return grid_to_msg(occ, GridMeta(0.1, 0.0, 0.0, 0.0, frame))


class Probe(Node):
    """Plays simulator, SLAM, explorer and merge node around the relay."""

    def __init__(self, context):
        super().__init__("probe", context=context)
        self.got: dict[str, list] = {}
        self.pubs = {
            "/sim/radio": self.create_publisher(RadioGraph, "/sim/radio", RELIABLE_QOS),
            "/r1/map": self.create_publisher(OccupancyGrid, "/r1/map", MAP_QOS),
            "/r1/team_goal": self.create_publisher(TeamGoal, "/r1/team_goal", RELIABLE_QOS),
            "/ground/r1/global_map": self.create_publisher(OccupancyGrid,
                                                           "/ground/r1/global_map", MAP_QOS),
            "/ground/alignments": self.create_publisher(MapAlignmentArray,
                                                        "/ground/alignments", MAP_QOS),
        }
        for topic, typ, qos in [("/ground/r1/map", OccupancyGrid, MAP_QOS),
                                ("/r1/global_map", OccupancyGrid, MAP_QOS),
                                ("/r1/alignments", MapAlignmentArray, MAP_QOS),
                                ("/r2/team_goals", TeamGoal, RELIABLE_QOS),
                                ("/r3/team_goals", TeamGoal, RELIABLE_QOS),
                                ("/radio/status", DiagnosticStatus, RELIABLE_QOS)]:
            self.got[topic] = []
            self.create_subscription(typ, topic, lambda m, t=topic: self.got[t].append(m), qos)

    def markers(self, topic: str) -> list[int]:
        return [int(m.data[0]) for m in self.got[topic]]


def goal(i: int) -> TeamGoal:
    g = TeamGoal(robot_id="r1", radius=1.0)
    g.header.frame_id = "r1/map"
    g.goal.x = float(i)
    return g


@pytest.fixture
def team(rclpy_context):
    made = []

    def make(**params):
        overrides = [Parameter("robot_ids", value=list(ROBOTS)),
                     Parameter("status_period", value=0.0)]
        overrides += [Parameter(k, value=v) for k, v in params.items()]
        relay = RadioRelayNode(context=rclpy_context, parameter_overrides=overrides)
        probe = Probe(rclpy_context)
        ex = SingleThreadedExecutor(context=rclpy_context)
        ex.add_node(relay)
        ex.add_node(probe)
        made.append((ex, relay, probe))
        # discovery: every probe publisher matched by the relay and back
        assert spin_until(ex, lambda: all(p.get_subscription_count() >= 1
                                          for p in probe.pubs.values())
                          and relay.count_subscribers("/ground/r1/map") >= 1
                          and relay.count_subscribers("/r3/team_goals") >= 1, T)
        return ex, relay, probe

    yield make
    for ex, relay, probe in made:
        ex.shutdown()
        relay.destroy_node()
        probe.destroy_node()


def send_graph(ex, relay, probe, msg: RadioGraph) -> None:
    # what the relay sees: float32 fields after a trip through CDR
    want = msg_to_link_graph(deserialize_message(serialize_message(msg), RadioGraph))
    probe.pubs["/sim/radio"].publish(msg)
    assert spin_until(ex, lambda: relay.graph == want, T), "relay did not take the new graph"


def test_pass_stop_resume(team):
    ex, relay, probe = team()
    linked = graph_msg([(GROUND, "r1", 1.0), ("r1", "r2", 1.0)])
    send_graph(ex, relay, probe, linked)

    probe.pubs["/r1/map"].publish(map_msg(1))
    assert spin_until(ex, lambda: probe.markers("/ground/r1/map") == [1], T)
    got = probe.got["/ground/r1/map"][0]
    assert (got.info.width, got.info.height, got.header.frame_id) == (5, 4, "r1/map")
    probe.pubs["/ground/r1/global_map"].publish(map_msg(7, frame="r1/map"))
    assert spin_until(ex, lambda: probe.markers("/r1/global_map") == [7], T)
    probe.pubs["/ground/alignments"].publish(MapAlignmentArray(
        alignments=[MapAlignment(robot_id="r1", confidence=0.9)]))
    assert spin_until(ex, lambda: len(probe.got["/r1/alignments"]) == 1, T)
    assert probe.got["/r1/alignments"][0].alignments[0].robot_id == "r1"

    # team goal: r2 is linked to r1, r3 is not
    probe.pubs["/r1/team_goal"].publish(goal(5))
    assert spin_until(ex, lambda: len(probe.got["/r2/team_goals"]) == 1, T)
    assert probe.got["/r2/team_goals"][0].goal.x == 5.0
    assert relay.counters["/r1/team_goal->/r3/team_goals"]["blocked"] == 1
    assert probe.got["/r3/team_goals"] == []

    # the link drops: nothing passes
    send_graph(ex, relay, probe, graph_msg([]))
    probe.pubs["/r1/map"].publish(map_msg(2))
    probe.pubs["/r1/map"].publish(map_msg(3))
    key = "/r1/map->/ground/r1/map"
    assert spin_until(ex, lambda: relay.counters[key]["blocked"] >= 1
                      and relay.graph is not None, T)
    assert spin_until(ex, lambda: probe.markers("/ground/r1/map") != [1], 0.3) is False
    probe.pubs["/r1/team_goal"].publish(goal(6))
    assert spin_until(ex, lambda: relay.counters["/r1/team_goal->/r2/team_goals"]["blocked"]
                      == 1, T)
    assert len(probe.got["/r2/team_goals"]) == 1

    # the link returns: the latest map is delivered again without a new publication
    send_graph(ex, relay, probe, linked)
    assert spin_until(ex, lambda: probe.markers("/ground/r1/map")[-1:] == [3], T)
    assert 2 not in probe.markers("/ground/r1/map")
    probe.pubs["/r1/map"].publish(map_msg(4))
    assert spin_until(ex, lambda: probe.markers("/ground/r1/map")[-1:] == [4], T), (
        probe.markers("/ground/r1/map"), relay.counters[key])
    # events are not repeated: goal 6 was published while cut off
    assert [g.goal.x for g in probe.got["/r2/team_goals"]] == [5.0]
    tot = relay.totals()
    assert tot["relayed"] >= 5 and tot["blocked"] >= 3 and tot["dropped"] == 0

    n_status = len(probe.got["/radio/status"])   # graph changes published some already
    relay.publish_status()
    assert spin_until(ex, lambda: len(probe.got["/radio/status"]) > n_status, T)
    values = {kv.key: kv.value for kv in probe.got["/radio/status"][-1].values}
    assert int(values["relayed"]) == tot["relayed"]
    assert values["reachable_ground"] == "r1"
    assert int(values[f"{key} relayed"]) == relay.counters[key]["relayed"]


def test_multi_hop_relaying(team):
    ex, relay, probe = team()
    chain = [(GROUND, "r2", 1.0), ("r2", "r1", 1.0), (GROUND, "r3", 1.0)]
    # without relaying, r1 is two hops away from the ground and one from r2 only
    send_graph(ex, relay, probe, graph_msg(chain, multi_hop=False))
    assert relay.graph.reachable_ground == {"r2", "r3"}
    probe.pubs["/r1/map"].publish(map_msg(1))
    probe.pubs["/r1/team_goal"].publish(goal(1))
    assert spin_until(ex, lambda: len(probe.got["/r2/team_goals"]) == 1, T)
    assert spin_until(ex, lambda: relay.counters["/r1/map->/ground/r1/map"]["blocked"] == 1, T)
    assert relay.counters["/r1/team_goal->/r3/team_goals"]["blocked"] == 1
    assert probe.got["/ground/r1/map"] == [] and probe.got["/r3/team_goals"] == []
    # with relaying, r1 reaches the ground via r2 and r3 via r2 and the ground station
    send_graph(ex, relay, probe, graph_msg(chain, multi_hop=True))
    assert relay.graph.reachable_ground == {"r1", "r2", "r3"}
    assert spin_until(ex, lambda: probe.markers("/ground/r1/map") == [1], T)  # redelivered
    probe.pubs["/r1/team_goal"].publish(goal(2))
    assert spin_until(ex, lambda: len(probe.got["/r3/team_goals"]) == 1, T)
    assert probe.got["/r3/team_goals"][0].goal.x == 2.0


def test_store_and_forward_carries_a_map_through_a_mate(team):
    ex, relay, probe = team(store_and_forward=True)
    assert relay.relay.store_and_forward
    # r1 meets r2 far from the station: r2 takes a copy of r1's map
    send_graph(ex, relay, probe, graph_msg([("r1", "r2", 1.0)]))
    probe.pubs["/r1/map"].publish(map_msg(1))
    assert spin_until(ex, lambda: relay.relay.routes["/r1/map"].copies.get("r2") is not None, T)
    assert probe.got["/ground/r1/map"] == []
    # r2 reaches the station without r1: it hands r1's map over
    send_graph(ex, relay, probe, graph_msg([(GROUND, "r2", 1.0)]))
    assert spin_until(ex, lambda: probe.markers("/ground/r1/map") == [1], T)


def test_seeded_loss_follows_the_loss_model(team):
    ex, relay, probe = team(loss_probability=0.5, seed=3, redeliver_latched=False)
    send_graph(ex, relay, probe, graph_msg([("r1", "r2", 0.5)]))
    n = 30
    for i in range(n):
        probe.pubs["/r1/team_goal"].publish(goal(i))
        c = relay.counters["/r1/team_goal->/r2/team_goals"]
        assert spin_until(ex, lambda i=i, c=c: c["relayed"] + c["dropped"] == i + 1, T)
    model = LossModel(3)
    expect = [i for i in range(n) if model.delivered("/r1/team_goal->/r2/team_goals", 0.25)]
    assert 0 < len(expect) < n
    assert spin_until(ex, lambda: len(probe.got["/r2/team_goals"]) == len(expect), T)
    assert [int(g.goal.x) for g in probe.got["/r2/team_goals"]] == expect
    assert relay.counters["/r1/team_goal->/r2/team_goals"]["dropped"] == n - len(expect)


def test_bad_input_is_dropped(team, rclpy_context):
    ex, relay, probe = team()
    linked = graph_msg([(GROUND, "r1", 1.0)])
    send_graph(ex, relay, probe, linked)
    before = relay.graph
    bad = graph_msg([(GROUND, "r1", 1.0)])
    bad.links[0].quality = float("nan")
    unknown = graph_msg([(GROUND, "r1", 1.0)])
    unknown.links[0].b = "r9"
    for msg in (bad, unknown):
        probe.pubs["/sim/radio"].publish(msg)
    # a good graph after the bad ones proves they were handled (and ignored)
    cut = graph_msg([])
    probe.pubs["/sim/radio"].publish(cut)
    assert spin_until(ex, lambda: relay.graph == msg_to_link_graph(cut), T)
    assert before != relay.graph
    with pytest.raises(ValueError, match="quality"):
        msg_to_link_graph(bad)
    with pytest.raises(ValueError, match="r9"):
        msg_to_link_graph(unknown)
    with pytest.raises(ValueError, match="robot_ids"):
        RadioRelayNode(context=rclpy_context,
                       parameter_overrides=[Parameter("robot_ids", value=["r1", "ground"])])
    with pytest.raises(ValueError, match="loss_probability"):
        RadioRelayNode(context=rclpy_context,
                       parameter_overrides=[Parameter("loss_probability", value=1.5)])


def test_relay_as_its_own_process(rclpy_context, ros_domain, source_tree_env):
    proc = subprocess.Popen(
        [sys.executable, "-m", "sar_sim.radio_relay_node", "--ros-args",
         "-p", "robot_ids:=[r1]", "-p", "status_period:=0.2"],
        env=source_tree_env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    probe = Probe(rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(probe)
    try:
        assert spin_until(ex, lambda: probe.pubs["/sim/radio"].get_subscription_count() >= 1
                          and probe.pubs["/r1/map"].get_subscription_count() >= 1
                          and probe.count_publishers("/ground/r1/map") >= 1, 20.0)
        # resend the graph until the relay's status shows it (no fixed sleep for it to arrive)
        ok = spin_until(ex, lambda: (probe.pubs["/sim/radio"].publish(
            graph_msg([(GROUND, "r1", 1.0)], robots=("r1",))) or any(
            kv.key == "reachable_ground" and kv.value == "r1"
            for st in probe.got["/radio/status"] for kv in st.values)), T)
        assert ok, "relay process never reported the link"
        probe.pubs["/r1/map"].publish(map_msg(9))
        assert spin_until(ex, lambda: probe.markers("/ground/r1/map") == [9], T)
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            out, _ = proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, _ = proc.communicate()
        ex.shutdown()
        probe.destroy_node()
    assert proc.returncode == 0, out


def test_source_published_with_another_qos_is_resubscribed(team, rclpy_context):
    from rclpy.qos import DurabilityPolicy

    ex, relay, probe = team(discovery_period=0.1)
    send_graph(ex, relay, probe, graph_msg([(GROUND, "r1", 1.0)]))
    merge = Node("merge", context=rclpy_context)
    volatile = merge.create_publisher(MapAlignmentArray, "/ground/alignments", RELIABLE_QOS)
    ex.add_node(merge)
    try:
        route = next(r for r in relay.sources if r.source == "/ground/alignments")
        assert route.qos.durability == DurabilityPolicy.TRANSIENT_LOCAL   # the contract's
        # a volatile publisher cannot reach a transient-local subscription: the relay adapts
        assert spin_until(ex, lambda: route.qos.durability == DurabilityPolicy.VOLATILE
                          and volatile.get_subscription_count() >= 1, T)
        volatile.publish(MapAlignmentArray(alignments=[MapAlignment(robot_id="r1")]))
        assert spin_until(ex, lambda: len(probe.got["/r1/alignments"]) == 1, T)
    finally:
        ex.remove_node(merge)
        merge.destroy_node()


def test_lockstep_acks_every_graph_after_handling_it(team, rclpy_context):
    from sar_common.messages import sec_to_time
    from sar_interfaces.msg import StepAck

    ex, relay, probe = team(lockstep=True)
    acks = []
    probe.create_subscription(StepAck, "/sim/step_ack", acks.append, RELIABLE_QOS)
    assert spin_until(ex, lambda: relay.ack_pub.get_subscription_count() >= 1, T)
    probe.pubs["/r1/map"].publish(map_msg(5))            # no graph yet: held back
    assert spin_until(ex, lambda: relay.relay.held() == 1, T)
    for k, links in enumerate([[], [(GROUND, "r1", 1.0)]], start=1):
        msg = graph_msg(links)
        msg.header.stamp = sec_to_time(0.1 * k)
        probe.pubs["/sim/radio"].publish(msg)
        assert spin_until(ex, lambda k=k: len(acks) == k, T)
        assert acks[-1].node == "/radio_relay"
        assert (acks[-1].stamp.sec, acks[-1].stamp.nanosec) == (msg.header.stamp.sec,
                                                                 msg.header.stamp.nanosec)
        if k == 1:   # routed by the first graph, which has no link
            assert relay.counters["/r1/map->/ground/r1/map"]["blocked"] == 1
            assert relay.relay.held() == 0
    # by the time the step that restored the link was acknowledged, the map was handed over
    assert relay.counters["/r1/map->/ground/r1/map"]["relayed"] == 1
    assert spin_until(ex, lambda: probe.markers("/ground/r1/map") == [5], T)


def test_latency_supersede_and_loss_in_flight(team):
    import time

    ex, relay, probe = team(latency=0.3, bandwidth=10000.0)
    linked = graph_msg([(GROUND, "r1", 1.0), ("r1", "r2", 1.0)])
    send_graph(ex, relay, probe, linked)
    # delay = 0.3 s per hop + size / bandwidth
    assert relay.relay.delay("/r1/map", "/ground/r1/map", 5000) == pytest.approx(0.3 + 0.5)
    key = "/r1/map->/ground/r1/map"

    t0 = time.monotonic()
    probe.pubs["/r1/map"].publish(map_msg(1))
    assert spin_until(ex, lambda: relay.in_flight() == 1, T)
    assert probe.got["/ground/r1/map"] == []
    assert spin_until(ex, lambda: probe.markers("/ground/r1/map") == [1], T)
    assert time.monotonic() - t0 >= 0.3

    # a newer map overtakes one still in flight; only the newer one arrives
    probe.pubs["/r1/map"].publish(map_msg(2))
    assert spin_until(ex, lambda: relay.in_flight() == 1, T)
    probe.pubs["/r1/map"].publish(map_msg(3))
    assert spin_until(ex, lambda: probe.markers("/ground/r1/map")[-1:] == [3], T)
    assert probe.markers("/ground/r1/map") == [1, 3]
    assert relay.counters[key]["dropped"] == 1 and relay.in_flight() == 0

    # the link breaks while a map is in flight: it is lost, and resent when the link returns
    probe.pubs["/r1/map"].publish(map_msg(4))
    assert spin_until(ex, lambda: relay.in_flight() == 1, T)
    send_graph(ex, relay, probe, graph_msg([]))
    assert spin_until(ex, lambda: relay.in_flight() == 0, T)
    assert relay.counters[key]["dropped"] == 2 and probe.markers("/ground/r1/map")[-1] == 3
    send_graph(ex, relay, probe, linked)
    assert spin_until(ex, lambda: probe.markers("/ground/r1/map")[-1:] == [4], T)

    # team goals are delayed too
    probe.pubs["/r1/team_goal"].publish(goal(8))
    assert spin_until(ex, lambda: relay.in_flight() == 1, T)
    assert spin_until(ex, lambda: len(probe.got["/r2/team_goals"]) == 1, T)


def test_a_message_is_routed_by_the_graph_of_its_own_step(team):
    """A map stamped t that arrives before the graph stamped t waits for it: the link that
    graph says is down blocks it (arrival order must not decide, lockstep runs repeat)."""
    from sar_common.messages import sec_to_time
    from sar_sim.radio_relay_node import header_stamp_ns

    ex, relay, probe = team()
    up = graph_msg([(GROUND, "r1", 1.0)])
    up.header.stamp = sec_to_time(1.0)
    send_graph(ex, relay, probe, up)
    key = "/r1/map->/ground/r1/map"
    early = map_msg(3)
    early.header.stamp = sec_to_time(1.5)
    assert header_stamp_ns(serialize_message(early)) == 1_500_000_000
    probe.pubs["/r1/map"].publish(early)
    assert spin_until(ex, lambda: relay.relay.held() == 1, T)
    assert relay.counters[key]["relayed"] == 0
    down = graph_msg([])
    down.header.stamp = sec_to_time(1.5)
    send_graph(ex, relay, probe, down)
    assert relay.relay.held() == 0 and relay.counters[key]["blocked"] == 1
    assert relay.counters[key]["relayed"] == 0
    back = graph_msg([(GROUND, "r1", 1.0)])
    back.header.stamp = sec_to_time(2.0)
    send_graph(ex, relay, probe, back)            # the latched map is topped up now
    assert spin_until(ex, lambda: probe.markers("/ground/r1/map") == [3], T)


def test_a_late_message_is_routed_by_the_graph_of_its_stamp(team):
    """A team goal stamped 39.9 s that reaches the relay after the graph stamped 40.0 s (another
    publisher's message overtook it) is routed by the graph of 39.5 s, as in a run where it
    came first: blocked there even though the newer graph links r1 to r2 (seen in a default
    mission: the late goal reached r2 in one run and not in the other). A late latched map is
    topped up as the newer graph did on arrival."""
    from sar_common.messages import sec_to_time

    ex, relay, probe = team()
    apart = graph_msg([(GROUND, "r1", 1.0)])
    apart.header.stamp = sec_to_time(39.5)
    send_graph(ex, relay, probe, apart)
    linked = graph_msg([(GROUND, "r1", 1.0), ("r1", "r2", 1.0)])
    linked.header.stamp = sec_to_time(40.0)
    send_graph(ex, relay, probe, linked)
    key = "/r1/team_goal->/r2/team_goals"
    late = goal(7)
    late.header.stamp = sec_to_time(39.9)
    probe.pubs["/r1/team_goal"].publish(late)
    assert spin_until(ex, lambda: relay.counters[key]["blocked"] == 1, T)
    assert relay.counters[key]["relayed"] == 0 and relay.relay.held() == 0
    on_time = goal(8)
    on_time.header.stamp = sec_to_time(40.0)
    probe.pubs["/r1/team_goal"].publish(on_time)
    assert spin_until(ex, lambda: [g.goal.x for g in probe.got["/r2/team_goals"]] == [8.0], T)

    # r1 out of the ground's reach at 40.5 and back at 41.0; a map stamped 40.2 arrives late
    gone = graph_msg([])
    gone.header.stamp = sec_to_time(40.5)
    send_graph(ex, relay, probe, gone)
    back = graph_msg([(GROUND, "r1", 1.0)])
    back.header.stamp = sec_to_time(41.0)
    send_graph(ex, relay, probe, back)
    m = map_msg(5)
    m.header.stamp = sec_to_time(40.2)   # graph 40.0: r1 reaches the ground, delivered
    probe.pubs["/r1/map"].publish(m)
    assert spin_until(ex, lambda: probe.markers("/ground/r1/map") == [5], T)
    assert relay.counters["/r1/map->/ground/r1/map"]["relayed"] == 1
