"""The radio relay's routing rules without ROS (`sar_sim.relay.RadioRelay`)."""

import pytest

from sar_sim.radio import GROUND, Link, LinkGraph
from sar_sim.relay import RadioRelay

S = 1_000_000_000


def graph(*pairs, reach=()):
    nodes = (GROUND, "r1", "r2")
    links = tuple(Link(a, b, 1.0, 1.0, 0.0) for a, b in pairs)
    return LinkGraph(nodes, links, frozenset(reach), False)


LINKED = graph((GROUND, "r1"), (GROUND, "r2"), ("r1", "r2"), reach=("r1", "r2"))
CUT = graph()


def topics(deliveries):
    return sorted(d.topic for d in deliveries)


def test_message_waits_for_the_graph_of_its_step():
    relay = RadioRelay(["r1", "r2"])
    assert relay.on_message("/r1/map", "m1", 1 * S) == [] and relay.held() == 1
    out, changed = relay.on_graph(1 * S, LINKED)
    assert changed and [(d.topic, d.payload) for d in out] == [("/ground/r1/map", "m1")]
    assert relay.held() == 0


def test_late_message_is_routed_by_the_graph_of_its_stamp():
    relay = RadioRelay(["r1", "r2"])
    relay.on_graph(1 * S, CUT)
    relay.on_graph(2 * S, LINKED)
    # stamped 1.5 s: the cut graph of 1 s routes it, then the 2 s graph tops it up (latched)
    out = relay.on_message("/r1/map", "m", int(1.5 * S))
    assert topics(out) == ["/ground/r1/map"]
    assert relay.counters["/r1/map->/ground/r1/map"] == {"relayed": 1, "dropped": 0,
                                                         "blocked": 1}
    # a team goal is an event: not repeated when the link comes back
    assert relay.on_message("/r1/team_goal", "g", int(1.5 * S)) == []


def test_latched_state_is_handed_over_when_the_link_returns():
    relay = RadioRelay(["r1", "r2"])
    relay.on_graph(1 * S, CUT)
    assert relay.on_message("/ground/alignments", "a", 1 * S) == []
    assert relay.on_message("/r1/team_goal", "g", 1 * S) == []
    out, _ = relay.on_graph(2 * S, LINKED)
    assert topics(out) == ["/r1/alignments", "/r2/alignments"]
    assert relay.on_graph(3 * S, LINKED)[0] == []       # fresh: not handed over twice


def test_delay_supersedes_and_loses_in_flight():
    relay = RadioRelay(["r1", "r2"], latency=0.3, bandwidth=1000.0)
    relay.on_graph(0, LINKED)
    assert relay.delay("/r1/map", "/ground/r1/map", 500) == pytest.approx(0.3 + 0.5)
    assert relay.on_message("/r1/map", "old", 0, size=500) == []
    assert relay.on_message("/r1/map", "new", 0, size=500) == []
    out = relay.release_due(int(0.8 * S))
    assert [d.payload for d in out] == ["new"]
    assert relay.counters["/r1/map->/ground/r1/map"]["dropped"] == 1
    relay.on_message("/r1/map", "cut", 0, size=500)
    relay.on_graph(int(0.9 * S), CUT)
    assert relay.release_due(2 * S) == [] and relay.in_flight() == 0


def test_bad_settings_are_refused():
    with pytest.raises(ValueError):
        RadioRelay(["r1", "r1"])
    with pytest.raises(ValueError):
        RadioRelay(["r1"], loss_probability=1.0)
    with pytest.raises(ValueError):
        RadioRelay(["r1"], latency=float("nan"))
    with pytest.raises(ValueError, match="store_and_forward"):
        RadioRelay(["r1"], store_and_forward=True, latency=0.1)
    with pytest.raises(ValueError, match="store_and_forward"):
        RadioRelay(["r1"], store_and_forward=True, redeliver_latched=False)


def graph3(*pairs, multi_hop=False):
    links = tuple(Link(a, b, 1.0, 1.0, 0.0) for a, b in pairs)
    return LinkGraph.from_links((GROUND, "r1", "r2", "r3"), links, multi_hop)


def payloads(deliveries):
    return sorted((d.topic, d.payload) for d in deliveries)


def test_store_and_forward_carries_a_map_to_the_ground_through_a_mate():
    plain = RadioRelay(["r1", "r2"])
    carry = RadioRelay(["r1", "r2"], store_and_forward=True)
    meet = graph3(("r1", "r2"))            # r2 meets r1 far from the station
    home = graph3((GROUND, "r1"))          # r1 comes into range, r2 is gone
    for relay in (plain, carry):
        relay.on_graph(1 * S, meet)
        assert relay.on_message("/r2/map", "m2", 1 * S) == []   # r2 never reaches the ground
    assert plain.on_graph(2 * S, home)[0] == []
    out, _ = carry.on_graph(2 * S, home)
    assert payloads(out) == [("/ground/r2/map", "m2")]
    assert carry.on_graph(3 * S, home)[0] == []                # handed over once
    # a newer map r1 never saw stays with r2; the station keeps the carried one
    carry.on_graph(4 * S, graph3())
    carry.on_message("/r2/map", "m2b", 4 * S)
    assert carry.on_graph(5 * S, home)[0] == []


def test_store_and_forward_brings_the_merged_map_back_and_keeps_direct_delivery():
    relay = RadioRelay(["r1", "r2", "r3"], store_and_forward=True)
    home = graph3((GROUND, "r1"))
    relay.on_graph(1 * S, home)
    # direct: delivered at once, as without carrying
    assert payloads(relay.on_message("/ground/r1/global_map", "g1", 1 * S)) == [
        ("/r1/global_map", "g1")]
    assert relay.on_message("/ground/r2/global_map", "g2", 1 * S) == []   # r1 now holds it
    out, _ = relay.on_graph(2 * S, graph3(("r1", "r3")))
    assert out == []                                 # r3 takes a copy for r2 but is not r2
    out, _ = relay.on_graph(3 * S, graph3(("r3", "r2")))
    assert payloads(out) == [("/r2/global_map", "g2")]


def test_store_and_forward_takes_one_hop_per_graph_unless_multi_hop():
    linked = ((GROUND, "r1"), ("r1", "r2"), ("r2", "r3"))
    for multi_hop, expected in ((False, [["/r1/alignments"], ["/r2/alignments"],
                                         ["/r3/alignments"]]),
                                (True, [["/r1/alignments", "/r2/alignments",
                                         "/r3/alignments"], [], []])):
        relay = RadioRelay(["r1", "r2", "r3"], store_and_forward=True)
        relay.on_graph(1 * S, graph3(multi_hop=multi_hop))
        relay.on_message("/ground/alignments", "a", 1 * S)   # the ground reaches nobody
        got = [topics(relay.on_graph(t * S, graph3(*linked, multi_hop=multi_hop))[0])
               for t in (2, 3, 4)]
        assert got == expected, multi_hop
