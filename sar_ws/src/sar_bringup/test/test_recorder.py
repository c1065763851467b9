"""The recorder through an executor and as a process: topics, --all with late topics, latched
maps, clean stop on SIGINT, a killed recorder's readable prefix, bad input."""

from __future__ import annotations

import argparse
import shutil
import signal
import subprocess
import sys

import numpy as np
import pytest
from bag_tool_helpers import T, scan
from nav_msgs.msg import OccupancyGrid, Odometry
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rosbags.highlevel import AnyReader
from sensor_msgs.msg import LaserScan

from sar_bringup.bag import recorder
from sar_bringup.bag.recorder import RecorderNode
from sar_common.bag import BagError, BagReader, type_hash
from sar_common.grid import GridMeta
from sar_common.messages import grid_to_msg
from sar_common.qos import ACK_QOS, MAP_QOS, RELIABLE_QOS
from sar_common.ros_utils import spin_until
from sar_interfaces.msg import StepAck, TeamGoal


def grid(marker: int) -> OccupancyGrid:
    return grid_to_msg(np.full((30, 40), marker, dtype=np.int8), GridMeta(0.1, 1.0, 2.0, 0.0,
                                                                           "r1/map"))


@pytest.fixture
def graph(rclpy_context):
    ex = SingleThreadedExecutor(context=rclpy_context)
    nodes = []

    def add(node):
        nodes.append(node)
        ex.add_node(node)
        return node

    yield ex, add
    ex.shutdown()
    for n in nodes:
        if isinstance(n, RecorderNode):
            n.close()
        n.destroy_node()


def test_records_given_topics_with_qos_and_latched_map(graph, rclpy_context, tmp_path):
    ex, add = graph
    src = add(Node("source", context=rclpy_context))
    scan_pub = src.create_publisher(LaserScan, "/r1/scan", RELIABLE_QOS)
    map_pub = src.create_publisher(OccupancyGrid, "/r1/map", MAP_QOS)
    goal_pub = src.create_publisher(TeamGoal, "/r1/team_goal", RELIABLE_QOS)
    map_pub.publish(grid(42))          # before the recorder exists: transient local delivers it
    out = tmp_path / "rec.mcap"
    rec = add(RecorderNode(context=rclpy_context, parameter_overrides=[
        Parameter("output", value=str(out)),
        Parameter("topics", value=["/r1/scan", "/r1/map", "/r1/team_goal", "/never"]),
        Parameter("poll_period", value=0.1)]))
    assert spin_until(ex, lambda: len(rec.counts) == 3
                      and scan_pub.get_subscription_count() >= 1
                      and goal_pub.get_subscription_count() >= 1, T)
    assert spin_until(ex, lambda: rec.counts["/r1/map"] == 1, T)
    for i in range(20):
        scan_pub.publish(scan(i))
        if i % 5 == 0:
            goal_pub.publish(TeamGoal(robot_id="r1", radius=float(i)))
    assert spin_until(ex, lambda: rec.counts["/r1/scan"] == 20
                      and rec.counts["/r1/team_goal"] == 4, T)
    assert rec.missing() == ["/never"]
    rec.close()

    reader = BagReader(out)
    msgs = reader.read_all()
    assert reader.status.complete
    scans = [deserialize_message(m.data, LaserScan) for m in msgs if m.topic == "/r1/scan"]
    assert [round(s.ranges[0], 4) for s in scans] == [round(1.0 + 0.01 * i, 4)
                                                      for i in range(20)]
    maps = [deserialize_message(m.data, OccupancyGrid) for m in msgs if m.topic == "/r1/map"]
    assert len(maps) == 1 and maps[0].data[0] == 42 and maps[0].info.width == 40
    info = reader.topics["/r1/map"]
    # DDS discovery does not carry the history depth; rosbag2 records what it sees, as we do
    assert [(o.reliability, o.durability) for o in info.qos] == [("reliable", "transient_local")]
    assert reader.topics["/r1/scan"].qos[0].durability == "volatile"
    # the hash the middleware reports for the live publisher is the one we derive from files
    live = str(src.get_publishers_info_by_topic("/r1/scan")[0].topic_type_hash)
    assert info.type_hash == type_hash("nav_msgs/msg/OccupancyGrid")
    assert reader.topics["/r1/scan"].type_hash == live == type_hash("sensor_msgs/msg/LaserScan")
    assert all(m.log_time > 0 for m in msgs)
    with AnyReader([out]) as rb:   # independent reader
        assert sum(1 for _ in rb.messages()) == len(msgs) == 25


def test_all_picks_up_topics_that_appear_later(graph, rclpy_context, tmp_path):
    ex, add = graph
    out = tmp_path / "all.mcap"
    rec = add(RecorderNode(context=rclpy_context, parameter_overrides=[
        Parameter("output", value=str(out)), Parameter("all", value=True),
        Parameter("exclude", value=["/r3/skipped"]), Parameter("poll_period", value=0.1)]))
    late = add(Node("late", context=rclpy_context))
    skipped = late.create_publisher(TeamGoal, "/r3/skipped", RELIABLE_QOS)
    pub = late.create_publisher(TeamGoal, "/r3/team_goal", RELIABLE_QOS)
    assert spin_until(ex, lambda: "/r3/team_goal" in rec.counts
                      and pub.get_subscription_count() >= 1, T)
    skipped.publish(TeamGoal(robot_id="no"))
    pub.publish(TeamGoal(robot_id="r3"))
    assert spin_until(ex, lambda: rec.counts["/r3/team_goal"] == 1, T)
    assert "/r3/skipped" not in rec.counts and skipped.get_subscription_count() == 0
    rec.close()
    got = [m for m in BagReader(out).messages(["/r3/team_goal"])]
    assert len(got) == 1 and deserialize_message(got[0].data, TeamGoal).robot_id == "r3"
    assert "/r3/skipped" not in BagReader(out).topics


def test_ready_topics_announce_the_recorder_until_their_first_message(graph, rclpy_context,
                                                                     tmp_path):
    """A lockstep simulator listing /recorder in ready_consumers starts only on its ready ack:
    sent once every ready topic is recorded, stopped by the first message of one."""
    ex, add = graph
    src = add(Node("source", context=rclpy_context))
    acks: list[StepAck] = []
    src.create_subscription(StepAck, "/sim/step_ack", acks.append, ACK_QOS)
    rec = add(RecorderNode(context=rclpy_context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "ready.mcap")), Parameter("all", value=True),
        Parameter("exclude", value=["/sim/step_ack"]),
        Parameter("ready_topics", value=["/r1/scan", "/r1/odom"]),
        Parameter("poll_period", value=0.1)]))
    scan_pub = src.create_publisher(LaserScan, "/r1/scan", RELIABLE_QOS)
    # /r1/odom has no publisher yet: not ready, whatever else it records
    assert spin_until(ex, lambda: "/r1/scan" in rec.counts, T)
    assert not spin_until(ex, lambda: acks, 0.6)
    src.create_publisher(Odometry, "/r1/odom", RELIABLE_QOS)
    assert spin_until(ex, lambda: len(acks) >= 2, T)
    assert {(a.node, a.stamp.sec, a.stamp.nanosec) for a in acks} == {("/recorder", 0, 0)}
    assert "/r1/odom" in rec.counts
    assert spin_until(ex, lambda: scan_pub.get_subscription_count() >= 1, T)
    scan_pub.publish(scan(0))
    assert spin_until(ex, lambda: rec.counts["/r1/scan"] == 1, T)
    assert rec._ready is None   # the simulator has started: no more ready acks
    rec.close()
    got = BagReader(tmp_path / "ready.mcap").messages(["/r1/scan", "/r1/odom"])
    assert [m.topic for m in got] == ["/r1/scan"]


def test_bad_parameters_and_arguments(rclpy_context, tmp_path, capsys):
    with pytest.raises(ValueError, match="nothing to record"):
        RecorderNode(context=rclpy_context,
                     parameter_overrides=[Parameter("output", value=str(tmp_path / "x.mcap"))])
    (tmp_path / "old.mcap").write_bytes(b"")
    with pytest.raises(BagError, match="exists"):
        RecorderNode(context=rclpy_context, parameter_overrides=[
            Parameter("output", value=str(tmp_path / "old.mcap")), Parameter("all", value=True)])
    with pytest.raises(ValueError, match="ready_topics must be recorded"):
        RecorderNode(context=rclpy_context, parameter_overrides=[
            Parameter("output", value=str(tmp_path / "y.mcap")),
            Parameter("topics", value=["/r1/odom"]), Parameter("ready_topics", value=["/r1/scan"])])
    parser = argparse.ArgumentParser()
    recorder.add_arguments(parser)
    for argv, text in [([], "--topics"), (["--topics", "scan"], "absolute"),
                       (["--all", "--ready-topics", "scan"], "absolute"),
                       (["--topics", "/a", "--exclude", "/b"], "needs --all"),
                       (["--all", "--duration", "0"], "duration"),
                       (["--all", "-o", str(tmp_path / "old.mcap")], "exists"),
                       (["--all", "-o", str(tmp_path / "no" / "x.mcap")], "does not exist")]:
        assert recorder.main(parser.parse_args(argv)) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and text in err[0]


def _start(args, tmp_path, env):
    return subprocess.Popen([sys.executable, "-m", "sar_bringup.bag.recorder", *args],
                            env=env, cwd=tmp_path, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)


def on_disk(path, tmp_path) -> int:
    """Messages a reader finds in the file right now (read from a copy)."""
    if not path.exists():
        return 0
    copy = tmp_path / "peek.mcap"
    shutil.copy(path, copy)
    try:
        reader = BagReader(copy)
    except BagError:      # not even the magic written yet
        return 0
    return len(reader.read_all())


def _stop(proc, sig) -> str:
    proc.send_signal(sig)
    try:
        out, _ = proc.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
    return out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_process_stops_cleanly_on_signal(rclpy_context, tmp_path, sig, source_tree_env):
    out = tmp_path / "run.mcap"
    proc = _start(["-o", str(out), "--topics", "/r1/scan", "--flush-period", "0.1"], tmp_path,
                   source_tree_env)
    src = Node("source", context=rclpy_context)
    pub = src.create_publisher(LaserScan, "/r1/scan", RELIABLE_QOS)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(src)
    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() >= 1, 20.0), "no recorder"
        for i in range(10):
            pub.publish(scan(i))
        # stop only once the recorder has them (flushed to disk within 0.1 s)
        assert spin_until(ex, lambda: on_disk(out, tmp_path) == 10, T, step=0.05)
    finally:
        text = _stop(proc, sig)
        ex.shutdown()
        src.destroy_node()
    assert proc.returncode == 0, text
    assert "wrote" in text
    reader = BagReader(out)
    msgs = reader.read_all()
    assert reader.status.complete, reader.status.describe()
    # a reliable subscription that matched before publishing receives everything
    assert len(msgs) == 10 and "wrote 10 messages" in text, text


def test_killed_recorder_leaves_a_readable_prefix(rclpy_context, tmp_path, source_tree_env):
    out = tmp_path / "killed.mcap"
    proc = _start(["-o", str(out), "--topics", "/r1/scan", "--flush-period", "0.2"], tmp_path,
                   source_tree_env)
    src = Node("source", context=rclpy_context)
    pub = src.create_publisher(LaserScan, "/r1/scan", RELIABLE_QOS)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(src)
    sent = 0

    def publish_and_count() -> int:
        nonlocal sent
        pub.publish(scan(sent))
        sent += 1
        return on_disk(out, tmp_path)

    try:
        assert spin_until(ex, lambda: pub.get_subscription_count() >= 1, 20.0), "no recorder"
        assert spin_until(ex, lambda: publish_and_count() >= 5, T, step=0.02)
    finally:
        proc.kill()        # SIGKILL: no chance to finalise
        proc.communicate(timeout=15)
        ex.shutdown()
        src.destroy_node()
    reader = BagReader(out)
    msgs = reader.read_all()
    assert not reader.status.complete
    assert 5 <= len(msgs) <= sent
    ranges = [deserialize_message(m.data, LaserScan).ranges[0] for m in msgs]
    assert ranges == sorted(ranges)             # in order, no gaps at the front
    assert "writer did not finish" in reader.status.reason or "truncated" in reader.status.reason


def test_write_errors_stop_recording_without_crashing(graph, rclpy_context, tmp_path):
    ex, add = graph
    src = add(Node("source", context=rclpy_context))
    pub = src.create_publisher(TeamGoal, "/r1/team_goal", RELIABLE_QOS)
    rec = add(RecorderNode(context=rclpy_context, parameter_overrides=[
        Parameter("output", value=str(tmp_path / "full.mcap")),
        Parameter("topics", value=["/r1/team_goal"]), Parameter("poll_period", value=0.1)]))
    assert spin_until(ex, lambda: pub.get_subscription_count() >= 1, T)

    def disk_full(*_a, **_k):
        raise OSError(28, "No space left on device")

    rec.bag.write = disk_full
    pub.publish(TeamGoal(robot_id="r1"))
    assert spin_until(ex, lambda: rec.failed is not None, T)
    assert "No space left" in rec.failed and rec.counts["/r1/team_goal"] == 0
    pub.publish(TeamGoal(robot_id="r1"))      # later messages are dropped quietly
    assert spin_until(ex, lambda: False, 0.2) is False
    assert rec.counts["/r1/team_goal"] == 0
