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
