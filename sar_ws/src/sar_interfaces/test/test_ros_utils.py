"""Executor and parameter helpers on a real rclpy node."""

import pytest

rclpy = pytest.importorskip("rclpy")
from rclpy.executors import SingleThreadedExecutor  # noqa: E402

from sar_common.ros_utils import (  # noqa: E402
    declare_parameters_from,
    report_unknown_parameters,
    spin_until,
)

pytestmark = pytest.mark.ros


def test_declare_and_report_unknown(rclpy_context):
    node = rclpy.create_node(
        "params_probe", context=rclpy_context, cli_args=[
            "--ros-args", "-p", "particles:=12", "-p", "partcles:=3", "-p", "use_sim_time:=true"],
        use_global_arguments=False)
    try:
        values = declare_parameters_from(node, {"particles": 30, "alpha1": 0.1},
                                         {"particles": "number of particles"})
        assert values == {"particles": 12, "alpha1": 0.1}
        assert node.describe_parameter("particles").description == "number of particles"
        assert report_unknown_parameters(node) == ["partcles"]
    finally:
        node.destroy_node()


def test_spin_until_times_out_and_succeeds(rclpy_context):
    node = rclpy.create_node("spin_probe", context=rclpy_context)
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    hits = []
    node.create_timer(0.01, lambda: hits.append(1))
    try:
        assert spin_until(ex, lambda: len(hits) >= 3, timeout=5.0)
        assert not spin_until(ex, lambda: False, timeout=0.2)
    finally:
        ex.shutdown()
        node.destroy_node()


_BUSY_NODE = """
import sys
from rclpy.node import Node
from std_msgs.msg import String
from sar_common.ros_utils import run_node


class Busy(Node):
    # publishes back to back, so a signal lands inside a callback nearly every time
    def __init__(self):
        super().__init__("busy")
        self.pub = self.create_publisher(String, "busy", 10)
        self.msg = String(data="x" * 100000)
        self.create_timer(0.001, self.on_timer)
        self.ticks = 0

    def on_timer(self):
        for _ in range(50):
            self.pub.publish(self.msg)
        self.ticks += 1
        if self.ticks == 20:
            print("busy", flush=True)


sys.exit(run_node(Busy, "busy"))
"""


@pytest.mark.parametrize("sig", ["SIGINT", "SIGTERM"])
def test_a_node_stopped_by_a_signal_mid_callback_exits_cleanly(ros_domain, source_tree_env, sig):
    """SIGINT / SIGTERM (how the launcher stops every node) while a callback publishes: the
    node leaves its spin loop between callbacks, exits 0 and logs no exception. (With rclpy's
    own signal handler the context was shut down under the running callback, whose publish
    then failed, logged as FATAL at the end of every mission.)"""
    import signal
    import subprocess
    import sys
    import time

    for attempt in range(3):
        proc = subprocess.Popen([sys.executable, "-c", _BUSY_NODE], env=source_tree_env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            line = proc.stdout.readline()      # bounded: the node prints it within 20 ticks
            assert line.strip() == "busy", (line, proc.stderr.read() if proc.poll() else "")
            time.sleep(0.05 * attempt)         # a different moment of the callback each try
            proc.send_signal(getattr(signal, sig))
            _, err = proc.communicate(timeout=20)
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.communicate()
        assert proc.returncode == 0, err
        assert "FATAL" not in err and "Exception" not in err and "Traceback" not in err, err
