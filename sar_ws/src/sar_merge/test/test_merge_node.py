"""MergeNode through an executor: two maps on /ground/r1/map and /ground/r2/map, then the
merged map, alignments and per-robot global maps come out; oversized grids are refused;
lockstep acks."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rclpy")

from nav_msgs.msg import OccupancyGrid  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402

from sar_common.grid import GridMeta  # noqa: E402
from sar_common.messages import grid_to_msg, msg_to_grid, sec_to_time  # noqa: E402
from sar_common.qos import CLOCK_QOS, MAP_QOS, RELIABLE_QOS  # noqa: E402
from sar_common.ros_utils import spin_until  # noqa: E402
from sar_interfaces.msg import MapAlignmentArray, StepAck  # noqa: E402
from sar_merge.merge_node import MergeNode  # noqa: E402
from sar_merge.synthetic import demo_pair, is_correct  # noqa: E402


def _node(ctx, **params):
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return MergeNode(context=ctx, parameter_overrides=overrides)


def test_merges_two_maps_and_publishes(rclpy_context):
    ctx = rclpy_context
    node = _node(ctx, robot_ids=["r1", "r2"], merge_period=0.0, discover_robots=False)
    io = __import__("rclpy").create_node("io", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(io)
    got = {}
    io.create_subscription(OccupancyGrid, "/ground/merged_map",
                           lambda m: got.__setitem__("merged", m), MAP_QOS)
    io.create_subscription(MapAlignmentArray, "/ground/alignments",
                           lambda m: got.__setitem__("align", m), MAP_QOS)
    io.create_subscription(OccupancyGrid, "/ground/r2/global_map",
                           lambda m: got.__setitem__("r2", m), MAP_QOS)
    try:
        pr = demo_pair(41, density=0.4, overlap=0.7)
        p1 = io.create_publisher(OccupancyGrid, "/ground/r1/map", MAP_QOS)
        p2 = io.create_publisher(OccupancyGrid, "/ground/r2/map", MAP_QOS)
        ma = GridMeta(0.1, pr.meta_a.origin_x, pr.meta_a.origin_y, 0.0, "r1/map")
        mb = GridMeta(0.1, pr.meta_b.origin_x, pr.meta_b.origin_y, 0.0, "r2/map")
        p1.publish(grid_to_msg(pr.occ_a, ma))
        p2.publish(grid_to_msg(pr.occ_b, mb))

        def placed():
            a = got.get("align")
            return a is not None and any(x.robot_id == "r2" and x.accepted
                                         for x in a.alignments) and "merged" in got \
                and "r2" in got
        assert spin_until(ex, placed, timeout=20.0), got.keys()
        al = {x.robot_id: x for x in got["align"].alignments}
        assert al["r1"].method == "reference" and al["r1"].accepted
        r2 = al["r2"]
        assert r2.source_frame == "r2/map" and r2.target_frame == "global"
        assert is_correct((r2.x, r2.y, r2.theta), pr)
        assert r2.method in ("hybrid", "sift", "area") and r2.inlier_count >= 3
        assert got["align"].merges_accepted == 1 and got["align"].merges_rejected == 0
        merged, meta = msg_to_grid(got["merged"])
        assert got["merged"].header.frame_id == "global"
        assert (merged >= 0).sum() > (pr.occ_a >= 0).sum()
        assert got["r2"].header.frame_id == "r2/map"
    finally:
        ex.shutdown()
        io.destroy_node()
        node.destroy_node()


def test_oversized_grid_is_refused_without_crash(rclpy_context):
    ctx = rclpy_context
    node = _node(ctx, robot_ids=["r1", "r2"], merge_period=0.0, discover_robots=False,
                 max_grid_dim=200)
    io = __import__("rclpy").create_node("io2", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(io)
    try:
        pub = io.create_publisher(OccupancyGrid, "/ground/r2/map", MAP_QOS)
        small = io.create_publisher(OccupancyGrid, "/ground/r1/map", MAP_QOS)
        pub.publish(grid_to_msg(np.zeros((300, 300), np.int8), GridMeta(0.1)))
        small.publish(grid_to_msg(np.zeros((50, 50), np.int8), GridMeta(0.1)))
        assert spin_until(ex, lambda: "r1" in node.maps, timeout=10.0)
        spin_until(ex, lambda: False, timeout=0.5)  # give r2's message time to be handled
        assert "r2" not in node.maps
        assert node.dropped_maps == 1
    finally:
        ex.shutdown()
        io.destroy_node()
        node.destroy_node()


def test_lockstep_acks_every_clock_tick(rclpy_context):
    ctx = rclpy_context
    node = _node(ctx, robot_ids=["r1"], lockstep=True, discover_robots=False, input_lag=0.3)
    io = __import__("rclpy").create_node("io3", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(io)
    acks = []
    merges_at_ack = []

    def on_ack(msg):
        if msg.stamp.sec == 0 and msg.stamp.nanosec == 0:
            return   # the "ready" ack (stamped 0) it sends until the first tick
        acks.append(msg)
        merges_at_ack.append(node.last_merge)

    io.create_subscription(StepAck, "/sim/step_ack", on_ack, RELIABLE_QOS)
    try:
        clock = io.create_publisher(Clock, "/clock", CLOCK_QOS)
        maps = io.create_publisher(OccupancyGrid, "/ground/r1/map", MAP_QOS)
        pr = demo_pair(42)
        maps.publish(grid_to_msg(pr.occ_a, GridMeta(0.1, 0.0, 0.0, 0.0, "r1/map")))
        # lockstep: the map (stamped 0) waits until it is input_lag (0.3 s) old
        assert spin_until(ex, lambda: node.pending_maps == 1, timeout=10.0)
        assert "r1" not in node.maps
        assert spin_until(ex, lambda: clock.get_subscription_count() > 0, timeout=10.0)
        for k in (1, 2, 3, 4):
            clock.publish(Clock(clock=sec_to_time(0.1 * k)))
            assert spin_until(ex, lambda k=k: len(acks) >= k, timeout=10.0)
        assert [a.node for a in acks] == ["/merge"] * 4
        assert [a.stamp.nanosec for a in acks] == [100_000_000, 200_000_000, 300_000_000,
                                                   400_000_000]
        # the merge triggered by the released map ran at tick 0.3, before that tick's ack
        assert merges_at_ack[:2] == [None, None]
        assert merges_at_ack[2] == pytest.approx(0.3) and merges_at_ack[3] == pytest.approx(0.3)
    finally:
        ex.shutdown()
        io.destroy_node()
        node.destroy_node()


def test_lockstep_ready_waits_for_the_relay_to_subscribe_to_every_output(rclpy_context):
    """The global map publishers exist from the start, and the "ready" ack (stamped 0) comes
    only once something subscribes to each output: a publisher matched only at the first
    merge reached the relay after discovery, at a sim time that depended on load."""
    ctx = rclpy_context
    node = _node(ctx, robot_ids=["r1", "r2"], lockstep=True, discover_robots=False)
    io = __import__("rclpy").create_node("io4", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    ex.add_node(io)
    ready = []
    io.create_subscription(StepAck, "/sim/step_ack",
                           lambda m: ready.append(m) if m.stamp.sec == 0 else None,
                           RELIABLE_QOS)
    try:
        # the inputs LockstepReady already waited for: /clock and the relay's map publishers
        io.create_publisher(Clock, "/clock", CLOCK_QOS)
        for r in ("r1", "r2"):
            io.create_publisher(OccupancyGrid, f"/ground/{r}/map", MAP_QOS)
        for r in ("r1", "r2"):
            assert spin_until(ex, lambda r=r: io.count_publishers(f"/ground/{r}/global_map")
                              > 0, timeout=10.0)
        subs = [io.create_subscription(OccupancyGrid, "/ground/r1/global_map", lambda m: None,
                                       MAP_QOS),
                io.create_subscription(MapAlignmentArray, "/ground/alignments",
                                       lambda m: None, MAP_QOS)]
        # r2's global map has no subscriber yet: not ready (the timer ticks every 0.2 s)
        assert not spin_until(ex, lambda: len(ready) > 0, timeout=1.5)
        subs.append(io.create_subscription(OccupancyGrid, "/ground/r2/global_map",
                                           lambda m: None, MAP_QOS))
        assert spin_until(ex, lambda: len(ready) > 0, timeout=10.0)
        assert ready[0].node == "/merge"
    finally:
        ex.shutdown()
        io.destroy_node()
        node.destroy_node()
