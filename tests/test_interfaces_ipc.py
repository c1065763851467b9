"""Every custom message crosses a process boundary intact (publisher in a child process)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from sar_common.qos import RELIABLE_QOS  # noqa: E402
from sar_common.ros_utils import spin_until  # noqa: E402

pytestmark = pytest.mark.ros

# One sample per message type; the child builds the same samples from this source.
SAMPLES = textwrap.dedent('''
    from builtin_interfaces.msg import Time
    from geometry_msgs.msg import Point
    from sar_interfaces import msg as m

    def samples():
        t = Time(sec=12, nanosec=500)
        link = m.RadioLink(a="ground", b="r1", distance=4.5, quality=0.75, attenuation_db=3.0)
        al = m.MapAlignment(robot_id="r2", source_frame="r2/map", target_frame="global",
                            x=1.5, y=-2.25, theta=0.5, confidence=0.9, inlier_count=42,
                            method="hybrid", accepted=True, reason="")
        al.header.stamp = t
        return {
            "VictimDetection": m.VictimDetection(robot_id="r1", victim_id="v0",
                position=Point(x=1.0, y=2.0), range=2.5, bearing=0.1, reached=True),
            "RadioLink": link,
            "RadioGraph": m.RadioGraph(nodes=["ground", "r1"], links=[link],
                reachable_ground=["r1"], multi_hop=True),
            "MapAlignment": al,
            "MapAlignmentArray": m.MapAlignmentArray(alignments=[al, al],
                merges_accepted=3, merges_rejected=1),
            "ExplorerStatus": m.ExplorerStatus(robot_id="r3", state="leaving",
                strategy="percolator", p_find=0.4, utility=12.5, goal=Point(x=3.0),
                frontier_count=7, distance_travelled=10.5, using_global_map=True),
            "MissionStatus": m.MissionStatus(state="success", elapsed=99.5, time_limit=600.0,
                victims_found=["v0"], reached_by="r2", coverage=0.5, redundant_coverage=0.1,
                total_path_length=50.0, collisions=0, merges_accepted=2, merges_rejected=1),
            "TeamGoal": m.TeamGoal(robot_id="r1", goal=Point(x=5.0, y=6.0), radius=1.5),
            "StepAck": m.StepAck(node="/r1/slam", step=7, stamp=t),
        }
''')

CHILD = SAMPLES + textwrap.dedent('''
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from sar_common.qos import RELIABLE_QOS
    rclpy.init()
    node = rclpy.create_node("ipc_publisher")
    msgs = samples()
    pubs = {k: node.create_publisher(type(v), "ipc/" + k, RELIABLE_QOS) for k, v in msgs.items()}
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    def tick():
        for k, v in msgs.items():
            pubs[k].publish(v)
    node.create_timer(0.1, tick)
    try:
        ex.spin()
    except (KeyboardInterrupt, Exception):
        pass
''')


def test_every_custom_message_between_processes(rclpy_context):
    namespace: dict = {}
    exec(SAMPLES, namespace)  # noqa: S102 - the same sample builder the child runs
    expected = namespace["samples"]()
    node = rclpy.create_node("ipc_subscriber", context=rclpy_context)
    received: dict = {}
    for name, sample in expected.items():
        node.create_subscription(type(sample), "ipc/" + name,
                                 lambda msg, n=name: received.setdefault(n, msg), RELIABLE_QOS)
    executor = SingleThreadedExecutor(context=rclpy_context)
    executor.add_node(node)
    child = subprocess.Popen([sys.executable, "-c", CHILD])
    try:
        ok = spin_until(executor, lambda: len(received) == len(expected), timeout=30.0)
        assert ok, f"missing: {sorted(set(expected) - set(received))}"
        for name, sample in expected.items():
            # float32 fields: compare with the sample as it reads back from its own CDR bytes
            local = deserialize_message(serialize_message(sample), type(sample))
            assert received[name] == local, name
    finally:
        child.terminate()
        child.wait(timeout=10)
        executor.shutdown()
        node.destroy_node()
