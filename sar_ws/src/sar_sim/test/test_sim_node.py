"""SimNode through an executor: lockstep handshake with a fake consumer, timeout path,
free-running mode, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

rclpy = pytest.importorskip("rclpy")

from geometry_msgs.msg import Twist  # noqa: E402
from nav_msgs.msg import OccupancyGrid, Odometry  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import LaserScan  # noqa: E402

from sar_common.grid import GridMeta  # noqa: E402
from sar_common.qos import CLOCK_QOS, MAP_QOS, RELIABLE_QOS, SCAN_QOS  # noqa: E402
from sar_common.ros_utils import spin_until  # noqa: E402
from sar_interfaces.msg import RadioGraph, StepAck, VictimDetection  # noqa: E402
from sar_sim.scenario import (  # noqa: E402
    RobotSpec,
    Scenario,
    ScenarioError,
    VictimSpec,
    save_scenario,
)
from sar_sim.sim_node import ACK_QOS, SimNode  # noqa: E402
from sar_sim.world import World, save_world  # noqa: E402

pytestmark = pytest.mark.ros
CONSUMER = "/fake/consumer"


@pytest.fixture
def scenario_path(tmp_path):
    occ = np.zeros((80, 80), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    world = World(occ, GridMeta(0.1, 0.0, 0.0, 0.0, "world"))
    world_yaml = save_world(tmp_path / "box.yaml", world)
    sc = Scenario(world_yaml, (RobotSpec("r1", 2.0, 4.0, 0.0), RobotSpec("r2", 6.0, 4.0, math.pi)),
                  (VictimSpec("v1", 3.0, 4.5),), {"range_m": 3.0}, seed=1, world=world)
    return save_scenario(tmp_path / "scenario.yaml", sc)


class FakeConsumer(Node):
    """Acks every scan of r1 after sending a cmd_vel, while `acking` is set."""

    def __init__(self, context, lockstep: bool = True) -> None:
        super().__init__("consumer", namespace="/fake", context=context)
        qos = RELIABLE_QOS if lockstep else SCAN_QOS
        self.acking = True
        self.scans: list[LaserScan] = []
        self.clocks: list[int] = []
        self.gt: list[Odometry] = []
        self.victims: list[VictimDetection] = []
        self.radio: list[RadioGraph] = []
        self.world_map: list[OccupancyGrid] = []
        self.cmd = (0.3, 0.0)
        self.ack_pub = self.create_publisher(StepAck, "/sim/step_ack", ACK_QOS)
        self.cmd_pub = self.create_publisher(Twist, "/r1/cmd_vel", qos)
        self.create_subscription(Clock, "/clock", self._on_clock, CLOCK_QOS)
        self.create_subscription(LaserScan, "/r1/scan", self._on_scan, qos)
        self.create_subscription(Odometry, "/r1/ground_truth", self.gt.append, qos)
        self.create_subscription(VictimDetection, "/r1/victim", self.victims.append,
                                 RELIABLE_QOS)
        self.create_subscription(RadioGraph, "/sim/radio", self.radio.append, RELIABLE_QOS)
        self.create_subscription(OccupancyGrid, "/sim/world_map", self.world_map.append,
                                 MAP_QOS)

    def _on_clock(self, msg: Clock) -> None:
        self.clocks.append(msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)

    def _on_scan(self, msg: LaserScan) -> None:
        self.scans.append(msg)
        if self.acking:
            t = Twist()
            t.linear.x, t.angular.z = self.cmd
            self.cmd_pub.publish(t)
            self.ack_pub.publish(StepAck(node=self.get_fully_qualified_name(), step=0,
                                         stamp=msg.header.stamp))


def _params(path, **kw):
    base = {"scenario": str(path), "lockstep": True, "lockstep_consumers": [CONSUMER],
            "lockstep_timeout": 1.0, "startup_timeout": 5.0, "command_settle": 0.002}
    base.update(kw)
    return [Parameter(k, value=v) for k, v in base.items()]


@pytest.fixture
def graph(rclpy_context):
    made = []

    def make(sim_kwargs, lockstep=True):
        consumer = FakeConsumer(rclpy_context, lockstep)
        sim = SimNode(context=rclpy_context, parameter_overrides=sim_kwargs)
        ex = SingleThreadedExecutor(context=rclpy_context)
        ex.add_node(consumer)
        ex.add_node(sim)
        made.append((ex, consumer, sim))
        return ex, consumer, sim

    yield make
    for ex, consumer, sim in made:
        ex.shutdown()
        sim.destroy_node()
        consumer.destroy_node()


def test_lockstep_handshake_and_timeout(graph, scenario_path) -> None:
    ex, consumer, sim = graph(_params(scenario_path))
    assert spin_until(ex, lambda: len(consumer.scans) >= 15, 20.0)
    # Scans: 360 beams, REP 117, stamped at exact multiples of step_dt, in order.
    s = consumer.scans[0]
    assert len(s.ranges) == 360 and s.header.frame_id == "r1/laser" and s.range_max == 6.0
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in consumer.scans]
    assert stamps[:15] == [k * 100_000_000 for k in range(1, 16)]
    assert consumer.clocks[:15] == stamps[:15]
    # The clock only advanced after an ack: never more steps than acks + 1.
    assert sim.sim.step_index <= len(consumer.scans) + 1
    assert spin_until(ex, lambda: consumer.gt and consumer.world_map and consumer.radio, 5.0)
    assert consumer.world_map[0].header.frame_id == "world"
    assert consumer.radio[0].nodes[0] == "ground"
    # The cmd_vel sent with each ack drove r1 forward (+x).
    assert spin_until(ex, lambda: consumer.gt[-1].pose.pose.position.x > 2.05, 5.0)
    assert consumer.victims and consumer.victims[0].victim_id == "v1"

    # Stop acking: the simulator waits (no step within a bounded window shorter than the
    # timeout) ...
    consumer.acking = False
    spin_until(ex, lambda: False, 0.1)  # let in-flight acks land
    held = sim.sim.step_index
    assert not spin_until(ex, lambda: sim.sim.step_index > held, 0.5)
    # ... then times out, gives up on the consumer and runs on without it.
    assert spin_until(ex, lambda: sim.sim.step_index > held + 5, 5.0)
    assert sim.alive[CONSUMER] is False and sim.missing_total == 1
    # Acking again brings it back: the simulator waits for it once more.
    consumer.acking = True
    assert spin_until(ex, lambda: sim.alive[CONSUMER], 5.0)
    n = len(consumer.scans)
    assert spin_until(ex, lambda: len(consumer.scans) >= n + 5, 5.0)
    assert sim.missing_total == 1


class FakeRelay(Node):
    """Acks /sim/radio graphs (not scans), like the radio relay with lockstep:=true, while
    `acking` is set."""

    def __init__(self, context) -> None:
        super().__init__("relay", namespace="/fake", context=context)
        self.acking = True
        self.graphs: list[int] = []
        self.ack_pub = self.create_publisher(StepAck, "/sim/step_ack", ACK_QOS)
        self.create_subscription(Clock, "/clock", lambda _m: None, CLOCK_QOS)
        self.create_subscription(RadioGraph, "/sim/radio", self._on_graph, RELIABLE_QOS)

    def _on_graph(self, msg: RadioGraph) -> None:
        self.graphs.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
        if self.acking:
            self.ack_pub.publish(StepAck(node=self.get_fully_qualified_name(), step=0,
                                         stamp=msg.header.stamp))


def test_unreadable_ack_bytes_are_dropped_and_stepping_goes_on(graph, scenario_path) -> None:
    """Bytes on /sim/step_ack that are no StepAck (published serialized) are warned about and
    dropped; the handshake with the real consumer goes on."""
    from rclpy.node import Node

    ex, consumer, sim = graph(_params(scenario_path))
    noise = Node("noise", context=consumer.context)
    pub = noise.create_publisher(StepAck, "/sim/step_ack", ACK_QOS)
    ex.add_node(noise)
    try:
        assert spin_until(ex, lambda: sim.sim.step_index >= 3, 20.0)
        for _ in range(5):
            pub.publish(b"\x00\x01\x00\x00" + b"\xff" * 9)
        start = sim.sim.step_index
        assert spin_until(ex, lambda: sim.sim.step_index >= start + 10, 10.0)
    finally:
        ex.remove_node(noise)
        noise.destroy_node()


def test_lockstep_radio_consumer_holds_only_graph_steps(graph, scenario_path,
                                                        rclpy_context) -> None:
    """A radio consumer is waited for on the steps that publish a graph (every radio_period
    = 5 steps, and step 1) and not on the others."""
    ex, consumer, sim = graph(_params(scenario_path,
                                      lockstep_radio_consumers=["/fake/relay"]))
    relay = FakeRelay(rclpy_context)
    ex.add_node(relay)
    try:
        assert spin_until(ex, lambda: len(consumer.scans) >= 12, 20.0)
        assert relay.graphs[:3] == [100_000_000, 500_000_000, 1_000_000_000]
        relay.acking = False
        # The next graph step (a multiple of 5) is where the simulator stops ...
        assert spin_until(ex, lambda: sim.sim.step_index % 5 == 0 and
                          sim.sim.step_index * 100_000_000 in relay.graphs, 5.0)
        held = sim.sim.step_index
        assert not spin_until(ex, lambda: sim.sim.step_index > held, 0.5)
        # ... until the relay acks that graph again.
        relay.acking = True
        relay.ack_pub.publish(StepAck(node=relay.get_fully_qualified_name(), step=0,
                                      stamp=consumer.scans[-1].header.stamp))
        assert spin_until(ex, lambda: sim.sim.step_index >= held + 6, 5.0)
        assert sim.missing_total == 0
    finally:
        ex.remove_node(relay)
        relay.destroy_node()


def test_lockstep_same_seed_same_scans(graph, scenario_path) -> None:
    runs = []
    for _ in range(2):
        ex, consumer, sim = graph(_params(scenario_path))
        assert spin_until(ex, lambda c=consumer: len(c.scans) >= 20, 20.0)
        runs.append([np.array(m.ranges) for m in consumer.scans[:20]])
        ex.remove_node(sim)  # stop it: its twin comes next on the same topics
        ex.remove_node(consumer)
    for a, b in zip(*runs, strict=True):
        assert np.array_equal(a, b)


def test_free_running_needs_no_acks_and_survives_bad_commands(graph, scenario_path) -> None:
    ex, consumer, sim = graph(_params(scenario_path, lockstep=False, real_time_factor=0.0,
                                      lockstep_consumers=[]), lockstep=False)
    consumer.acking = False
    assert spin_until(ex, lambda: sim.sim.step_index >= 30, 10.0)
    bad = consumer.create_publisher(Twist, "/r2/cmd_vel", RELIABLE_QOS)
    t = Twist()
    t.linear.x = float("nan")
    assert spin_until(ex, lambda: (bad.publish(t), sim.sim.bad_commands()["r2"] > 0)[1], 5.0)
    assert spin_until(ex, lambda: sim.sim.step_index >= 60, 10.0)  # still running


def test_free_running_keeps_the_real_time_factor(graph, scenario_path) -> None:
    import time

    ex, consumer, sim = graph(_params(scenario_path, lockstep=False, real_time_factor=20.0,
                                      lockstep_consumers=[]), lockstep=False)
    consumer.acking = False
    assert spin_until(ex, lambda: sim.sim.step_index >= 1, 5.0)
    t0, s0 = time.monotonic(), sim.sim.step_index
    assert spin_until(ex, lambda: sim.sim.step_index >= s0 + 40, 10.0)
    factor = (sim.sim.step_index - s0) * 0.1 / (time.monotonic() - t0)
    assert factor <= 20.0 * 1.15   # paced, not as fast as possible
    assert len(consumer.scans) > 0  # best-effort scans reach a sensor-data subscriber


def test_bad_scenario_is_a_one_line_error(rclpy_context, tmp_path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("world: nowhere.yaml\nrobots: [{id: r1, start: {x: 1, y: 1}}]\n")
    with pytest.raises(ScenarioError, match="world") as e:
        SimNode(context=rclpy_context, parameter_overrides=[Parameter("scenario", value=str(bad))])
    assert "\n" not in str(e.value)


def test_a_consumer_without_a_clock_subscription_is_discovered(rclpy_context,
                                                               scenario_path) -> None:
    """SLAM reads no clock (no /clock subscription): subscribing a robot's scan and publishing
    acks is enough, so the first step does not wait out `startup_timeout`."""
    from rclpy.node import Node

    node = Node("slam", namespace="r1", context=rclpy_context)
    node.create_publisher(StepAck, "/sim/step_ack", ACK_QOS)
    scans = []
    node.create_subscription(LaserScan, "/r1/scan", scans.append, RELIABLE_QOS)
    sim = SimNode(context=rclpy_context, parameter_overrides=_params(
        scenario_path, lockstep_consumers=["/r1/slam"], startup_timeout=60.0))
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    ex.add_node(sim)
    try:
        assert spin_until(ex, lambda: len(scans) >= 1, 20.0)   # stepped long before 60 s
        assert not sim._consumers_discovered()
    finally:
        ex.shutdown()
        sim.destroy_node()
        node.destroy_node()


def test_step_one_waits_for_a_ready_only_consumer(graph, scenario_path) -> None:
    """`ready_consumers` (the recorder of a mission): step 1 waits for its 'ready' ack; it acks
    no step, and the steps after the first do not wait for it."""
    ex, consumer, sim = graph(_params(scenario_path, ready_consumers=["/recorder"]))
    assert spin_until(ex, lambda: sim._consumers_discovered() == [], 5.0)
    # the consumer is there and would be stepped: without the recorder's ack nothing starts
    assert not spin_until(ex, lambda: sim.sim.step_index > 0, 1.0)
    recorder = Node("recorder", context=consumer.context)
    ready = recorder.create_publisher(StepAck, "/sim/step_ack", ACK_QOS)
    ex.add_node(recorder)
    try:
        assert spin_until(ex, lambda: (ready.publish(StepAck(node="/recorder", step=0)),
                                       sim.sim.step_index >= 1)[1], 5.0)
        assert spin_until(ex, lambda: sim.sim.step_index >= 20, 5.0)   # no acks from it
    finally:
        ex.remove_node(recorder)
        recorder.destroy_node()
