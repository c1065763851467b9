"""Record -> replay -> a subscriber gets the same decoded messages, with /clock from the bag;
pacing, looping, latched maps, truncated and bad bags."""

from __future__ import annotations

import argparse
import subprocess
import sys
import threading

import numpy as np
import pytest
from bag_tool_helpers import T, scan
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import LaserScan

from sar_bringup.bag import replayer
from sar_bringup.bag.recorder import RecorderNode
from sar_bringup.bag.replayer import ReplayerNode, replay
from sar_common.bag import BagReader, BagWriter, QosOffer
from sar_common.grid import GridMeta
from sar_common.messages import grid_to_msg, sec_to_time
from sar_common.qos import CLOCK_QOS, MAP_QOS, RELIABLE_QOS
from sar_common.ros_utils import spin_until


def odom(i: int) -> Odometry:
    m = Odometry(child_frame_id="r1/base_link")
    m.header.stamp = sec_to_time(0.1 * i)
    m.header.frame_id = "r1/odom"
    m.pose.pose.position.x = 0.05 * i
    return m


def grid(marker: int) -> OccupancyGrid:
    return grid_to_msg(np.full((20, 30), marker, dtype=np.int8),
                       GridMeta(0.1, 0.0, 0.0, 0.0, "r1/map"))


# deep reader queues: a fast replay must not overrun the test's own subscriptions
DEEP = QoSProfile(depth=200, reliability=ReliabilityPolicy.RELIABLE)


class Listener(Node):
    def __init__(self, context, name="listener", **kwargs):
        super().__init__(name, context=context, **kwargs)
        self.got: dict[str, list] = {"/r1/scan": [], "/r1/odom": [], "/r1/map": [], "/clock": []}
        for topic, typ, qos in [("/r1/scan", LaserScan, DEEP),
                                ("/r1/odom", Odometry, DEEP),
                                ("/r1/map", OccupancyGrid, MAP_QOS),
                                ("/clock", Clock, CLOCK_QOS)]:
            self.create_subscription(typ, topic, lambda m, t=topic: self.got[t].append(m), qos)


def synthetic_bag(path, n=20, dt_ns=50_000_000, map_every=10):
    """A bag with scans and odometry every dt and a latched map now and then."""
    with BagWriter(path, chunk_size=4096) as bag:
        bag.add_topic("/r1/scan", "sensor_msgs/msg/LaserScan", [QosOffer(depth=0)])
        bag.add_topic("/r1/odom", "nav_msgs/msg/Odometry", [QosOffer(depth=0)])
        bag.add_topic("/r1/map", "nav_msgs/msg/OccupancyGrid",
                      [QosOffer(depth=0, durability="transient_local")])
        for i in range(n):
            t = 5_000_000_000 + i * dt_ns
            bag.write("/r1/scan", serialize_message(scan(i)), t)
            bag.write("/r1/odom", serialize_message(odom(i)), t)
            if i % map_every == 0:
                bag.write("/r1/map", serialize_message(grid(i)), t)


def test_record_then_replay_gives_the_same_messages(rclpy_context, tmp_path):
    ex = SingleThreadedExecutor(context=rclpy_context)
    src = Node("source", context=rclpy_context)
    pubs = {"/r1/scan": src.create_publisher(LaserScan, "/r1/scan", RELIABLE_QOS),
            "/r1/odom": src.create_publisher(Odometry, "/r1/odom", RELIABLE_QOS),
            "/r1/map": src.create_publisher(OccupancyGrid, "/r1/map", MAP_QOS)}
    out = tmp_path / "rec.mcap"
    rec = RecorderNode(context=rclpy_context, parameter_overrides=[
        Parameter("output", value=str(out)), Parameter("topics", value=list(pubs)),
        Parameter("poll_period", value=0.1)])
    for n in (src, rec):
        ex.add_node(n)
    assert spin_until(ex, lambda: len(rec.counts) == 3 and all(
        p.get_subscription_count() >= 1 for p in pubs.values()), T)
    for i in range(15):
        pubs["/r1/scan"].publish(scan(i))
        pubs["/r1/odom"].publish(odom(i))
        if i in (0, 9):
            pubs["/r1/map"].publish(grid(i))
    assert spin_until(ex, lambda: rec.counts["/r1/scan"] == 15 and rec.counts["/r1/odom"] == 15
                      and rec.counts["/r1/map"] == 2, T)
    rec.close()
    for n in (src, rec):
        ex.remove_node(n)
        n.destroy_node()
    recorded = BagReader(out).read_all()
    log_times = sorted({m.log_time for m in recorded})

    # replay in a thread while this thread spins a listener that runs on sim time
    listener = Listener(rclpy_context, parameter_overrides=[Parameter("use_sim_time",
                                                                      value=True)])
    rep = ReplayerNode(context=rclpy_context)
    ex.add_node(listener)
    result = {}
    worker = threading.Thread(target=lambda: result.update(r=replay(
        rep, out, rate=50.0, delay=T)))
    worker.start()
    try:
        assert spin_until(ex, lambda: not worker.is_alive(), 3 * T)
    finally:
        worker.join(timeout=T)
    r = result["r"]
    assert r.published == len(recorded) and r.status.complete and r.loops == 1
    assert spin_until(ex, lambda: len(listener.got["/r1/scan"]) == 15
                      and len(listener.got["/r1/odom"]) == 15 and listener.got["/r1/map"]
                      and listener.got["/clock"] and listener.get_clock().now().nanoseconds
                      == log_times[-1], T), ({k: len(v) for k, v in listener.got.items()},
                                              listener.get_clock().now().nanoseconds, log_times[-1])
    for topic, typ in [("/r1/scan", LaserScan), ("/r1/odom", Odometry)]:
        want = [deserialize_message(m.data, typ) for m in recorded if m.topic == topic]
        assert listener.got[topic] == want
    assert [s.ranges[0] for s in listener.got["/r1/scan"]] == pytest.approx(
        [1.0 + 0.01 * i for i in range(15)])
    # the map is latched again: a subscriber arriving after the replay still gets the last one
    late = Node("late", context=rclpy_context)
    maps = []
    late.create_subscription(OccupancyGrid, "/r1/map", maps.append, MAP_QOS)
    ex.add_node(late)
    assert spin_until(ex, lambda: len(maps) == 1, T)
    assert maps[0].data[0] == 9
    clock_ns = [c.clock.sec * 1_000_000_000 + c.clock.nanosec for c in listener.got["/clock"]]
    assert clock_ns == sorted(clock_ns) and set(clock_ns) <= set(log_times)
    assert clock_ns[-1] == log_times[-1]
    ex.shutdown()
    for n in (listener, rep, late):
        n.destroy_node()


def _run_replay(node, path, ex, **kw):
    out = {}
    worker = threading.Thread(target=lambda: out.update(r=replay(node, path, **kw)))
    worker.start()
    assert spin_until(ex, lambda: not worker.is_alive(), 3 * T)
    worker.join()
    return out["r"]


def test_rate_loops_and_topic_filter(rclpy_context, tmp_path):
    path = tmp_path / "syn.mcap"
    synthetic_bag(path, n=21, dt_ns=50_000_000)      # 1.0 s of log time
    listener = Listener(rclpy_context)
    rep = ReplayerNode(context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(listener)
    r = _run_replay(rep, path, ex, topics=["/r1/scan"], rate=4.0, delay=T)
    assert r.published == 21 and set(rep.pubs) == {"/r1/scan"}
    # 1.0 s of bag at 4x: 0.25 s of wall time from first to last message (never less)
    assert 0.24 <= r.wall_s < 1.0
    assert spin_until(ex, lambda: len(listener.got["/r1/scan"]) == 21, T)
    assert listener.got["/r1/odom"] == []
    rep2 = ReplayerNode(context=rclpy_context)
    r = _run_replay(rep2, path, ex, topics=["/r1/odom"], rate=100.0, loops=2, delay=T)
    assert r.published == 42 and r.loops == 2
    assert spin_until(ex, lambda: len(listener.got["/r1/odom"]) == 42, T)
    xs = [o.pose.pose.position.x for o in listener.got["/r1/odom"]]
    assert xs[:21] == xs[21:]
    with pytest.raises(ValueError, match="rate"):
        replay(rep2, path, rate=0.0)
    ex.shutdown()
    for n in (listener, rep, rep2):
        n.destroy_node()


def test_truncated_bag_replays_its_prefix_and_says_where(rclpy_context, tmp_path,
                                                           source_tree_env):
    path = tmp_path / "syn.mcap"
    synthetic_bag(path, n=40)
    data = path.read_bytes()
    short = tmp_path / "short.mcap"
    short.write_bytes(data[:len(data) // 2])
    prefix = BagReader(short).read_all()
    assert 0 < len(prefix) < 100
    listener = Listener(rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(listener)
    proc = subprocess.Popen([sys.executable, "-m", "sar_bringup.bag.replayer", str(short),
                             "--rate", "20", "--delay", "5"], env=source_tree_env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        n_scans = sum(m.topic == "/r1/scan" for m in prefix)
        assert spin_until(ex, lambda: proc.poll() is not None
                          and len(listener.got["/r1/scan"]) == n_scans, 3 * T)
        out, err = proc.communicate(timeout=T)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        ex.shutdown()
        listener.destroy_node()
    assert proc.returncode == 0, err
    # the damage is a warning: on stderr, in one line (issue 16, finding 10)
    assert "replayed what was readable" in err and "stopped at byte" in err
    assert "replayed what was readable" not in out
    assert len([line for line in err.splitlines() if "damaged" in line]) == 1
    assert f"published {len(prefix)} messages" in out
    want = [deserialize_message(m.data, LaserScan) for m in prefix if m.topic == "/r1/scan"]
    assert listener.got["/r1/scan"] == want


def test_nothing_to_replay_is_a_one_line_error(tmp_path, capsys):
    parser = argparse.ArgumentParser()
    replayer.add_arguments(parser)
    good = tmp_path / "good.mcap"
    synthetic_bag(good, n=30)
    data = good.read_bytes()
    head = tmp_path / "head.mcap"
    head.write_bytes(data[:200])        # header only, no complete chunk
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"\x00" * 64)
    cases = [([str(tmp_path / "missing.mcap")], "cannot read"),
             ([str(junk)], "not an MCAP"),
             ([str(head)], "no readable topics"),
             ([str(good), "--rate", "0"], "--rate"),
             ([str(good), "--rate", "nan"], "--rate"),
             ([str(good), "--topics", "/nope"], "none of /nope")]
    for argv, text in cases:
        assert replayer.main(parser.parse_args(argv)) == 2, argv
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and text in err[0], (argv, err)


def test_topic_recorded_with_another_definition_is_not_replayed(rclpy_context, tmp_path):
    path = tmp_path / "old.mcap"
    with BagWriter(path) as bag:
        bag.add_topic("/r1/scan", "sensor_msgs/msg/LaserScan", [QosOffer()],
                      topic_type_hash="RIHS01_" + "0" * 64)   # not this build's LaserScan
        bag.add_topic("/r1/odom", "nav_msgs/msg/Odometry", [QosOffer()])
        bag.write("/r1/scan", serialize_message(scan(0)), 1)
        bag.write("/r1/odom", serialize_message(odom(0)), 1)
    rep = ReplayerNode(context=rclpy_context)
    try:
        r = replay(rep, path, rate=100.0, delay=0.0)
        assert r.skipped_topics == ["/r1/scan"] and set(rep.pubs) == {"/r1/odom"}
        assert r.published == 1
    finally:
        rep.destroy_node()
