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
