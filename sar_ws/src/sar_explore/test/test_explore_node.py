"""ExploreNode through an executor: feed a map, a scan and a pose; receive cmd_vel, status,
goal, markers, team goal and the lockstep ack. Bad input is dropped without a crash."""

import math

import numpy as np
import pytest
from geometry_msgs.msg import PoseWithCovarianceStamped, Twist
from nav_msgs.msg import OccupancyGrid
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from sensor_msgs.msg import LaserScan
from visualization_msgs.msg import MarkerArray

from sar_common.grid import GridMeta
from sar_common.messages import grid_to_msg, sec_to_time, yaw_to_quaternion
from sar_common.qos import MAP_QOS, RELIABLE_QOS
from sar_common.ros_utils import spin_until
from sar_explore.explore_inputs import goal_into_frame
from sar_explore.explore_node import PARAMETERS, ExploreNode, config_from_parameters
from sar_interfaces.msg import (
    ExplorerStatus,
    MapAlignment,
    MapAlignmentArray,
    StepAck,
    TeamGoal,
)

pytestmark = pytest.mark.ros


def corridor():
    occ = np.full((40, 100), -1, dtype=np.int8)
    occ[:, 30:71] = 0
    return occ


def pose_msg(x, y, yaw, t, frame="r1/map"):
    m = PoseWithCovarianceStamped()
    m.header.frame_id = frame
    m.header.stamp = sec_to_time(t)
    m.pose.pose.position.x, m.pose.pose.position.y = float(x), float(y)
    m.pose.pose.orientation = yaw_to_quaternion(yaw)
    return m


def scan_msg(t):
    s = LaserScan()
    s.header.frame_id = "r1/laser"
    s.header.stamp = sec_to_time(t)
    s.angle_min, s.angle_increment = -math.pi, 2 * math.pi / 360
    s.angle_max = s.angle_min + 359 * s.angle_increment
    s.range_min, s.range_max = 0.05, 6.0
    s.ranges = [math.inf] * 360
    return s


def received_map(node) -> bool:
    """Lockstep: a map waits in the node until a pose old enough to use it arrives."""
    return node.inputs.pending_inputs > 0


@pytest.fixture
def harness(rclpy_context):
    from rclpy.node import Node

    node = ExploreNode(context=rclpy_context, namespace="r1",
                       parameter_overrides=[Parameter("lockstep", value=True),
                                            Parameter("input_lag", value=0.0),
                                            Parameter("scan_lag", value=0.0),
                                            Parameter("marker_period", value=0.0),
                                            Parameter("status_period", value=0.0)])
    peer = Node("peer", context=rclpy_context)
    got = {"cmd": [], "status": [], "ack": [], "markers": [], "team": []}
    peer.create_subscription(Twist, "/r1/cmd_vel", got["cmd"].append, RELIABLE_QOS)
    peer.create_subscription(ExplorerStatus, "/r1/explore/status", got["status"].append,
                             RELIABLE_QOS)
    peer.create_subscription(StepAck, "/sim/step_ack", got["ack"].append, RELIABLE_QOS)
    peer.create_subscription(MarkerArray, "/r1/explore/frontiers", got["markers"].append,
                             RELIABLE_QOS)
    peer.create_subscription(TeamGoal, "/r1/team_goal", got["team"].append, RELIABLE_QOS)
    pubs = {
        "map": peer.create_publisher(OccupancyGrid, "/r1/map", MAP_QOS),
        "pose": peer.create_publisher(PoseWithCovarianceStamped, "/r1/pose", RELIABLE_QOS),
        "scan": peer.create_publisher(LaserScan, "/r1/scan", RELIABLE_QOS),
        "team": peer.create_publisher(TeamGoal, "/r1/team_goals", RELIABLE_QOS),
        "align": peer.create_publisher(MapAlignmentArray, "/r1/alignments", MAP_QOS),
    }
    ex = SingleThreadedExecutor(context=rclpy_context)
    ex.add_node(node)
    ex.add_node(peer)
    assert spin_until(ex, lambda: pubs["pose"].get_subscription_count() > 0 and
                      node.count_publishers("/r1/map") > 0 and
                      pubs["scan"].get_subscription_count() > 0, 10.0)
    yield node, peer, pubs, got, ex
    ex.shutdown()
    node.destroy_node()
    peer.destroy_node()


def test_map_and_pose_give_cmd_vel_status_and_ack(harness):
    node, _, pubs, got, ex = harness
    pubs["map"].publish(grid_to_msg(corridor(), GridMeta(0.1, frame_id="r1/map")))
    assert spin_until(ex, lambda: received_map(node), 10.0)
    pubs["scan"].publish(scan_msg(0.1))
    assert spin_until(ex, lambda: node.inputs.latest_scan_stamp is not None, 10.0)
    for k in range(1, 4):
        pubs["pose"].publish(pose_msg(5.05, 2.05, 0.0, 0.1 * k))
        # (the "ready" ack, stamp 0, may come first: wait for this pose's own ack)
        assert spin_until(ex, lambda k=k: len(got["status"]) >= k and any(
            a.stamp.nanosec == 100_000_000 * k for a in got["ack"]), 10.0)
    assert len(got["cmd"]) >= 3
    st = got["status"][-1]
    assert st.state == "exploring" and st.robot_id == "r1" and st.strategy == "percolator"
    assert st.header.frame_id == "r1/map" and st.frontier_count == 2
    assert math.isnan(st.p_find)         # window not full yet
    ack = got["ack"][-1]
    assert ack.node == "/r1/explore" and ack.stamp.nanosec == 300_000_000
    # (with coordination "assignment" the position is announced from the first pose on,
    # before there is a goal: wait for the announcement of the goal)
    assert spin_until(ex, lambda: len(got["markers"]) > 0 and any(
        g.radius > 0 for g in got["team"]), 10.0)
    assert any(len(m.markers[1].points) > 0 for m in got["markers"])
    team = [g for g in got["team"] if g.radius > 0][-1]
    assert team.robot_id == "r1" and team.header.frame_id == "r1/map"
    assert (team.position.x, team.position.y) == pytest.approx((5.05, 2.05))
    # Commands stay within the configured limits.
    assert all(abs(c.linear.x) <= 0.5 + 1e-9 and abs(c.angular.z) <= 1.5 + 1e-9
               for c in got["cmd"])


def test_bad_input_dropped_without_crash(harness):
    node, _, pubs, got, ex = harness
    bad = grid_to_msg(corridor(), GridMeta(0.1, frame_id="r1/map"))
    bad.info.width = 7                   # data length no longer matches
    pubs["map"].publish(bad)
    pubs["pose"].publish(pose_msg(1.0, 1.0, 0.0, 0.1))
    assert spin_until(ex, lambda: len(got["status"]) >= 1, 10.0)
    assert got["status"][-1].state == "idle"          # no map accepted
    assert got["cmd"][-1].linear.x == 0.0
    pubs["map"].publish(grid_to_msg(corridor(), GridMeta(0.1, frame_id="r1/map")))
    assert spin_until(ex, lambda: received_map(node), 10.0)
    pubs["pose"].publish(pose_msg(99.0, 1.0, 0.0, 0.2))           # outside the map
    assert spin_until(ex, lambda: len(got["status"]) >= 2, 10.0)
    assert got["status"][-1].state == "idle"
    pubs["pose"].publish(pose_msg(5.0, 2.0, 0.0, 0.3, frame="r2/map"))  # wrong frame
    pubs["pose"].publish(pose_msg(float("nan"), 2.0, 0.0, 0.4))
    assert spin_until(ex, lambda: len(got["status"]) >= 3, 10.0)
    assert got["status"][-1].state == "idle"
    big = np.full((60, 120), -1, dtype=np.int8)        # the map grows between messages
    big[:, 30:71] = 0
    pubs["map"].publish(grid_to_msg(big, GridMeta(0.1, frame_id="r1/map")))
    assert spin_until(ex, lambda: received_map(node), 10.0)
    pubs["pose"].publish(pose_msg(5.05, 2.05, 0.0, 0.5))
    assert spin_until(ex, lambda: len(got["status"]) >= 4, 10.0)
    assert got["status"][-1].state == "exploring"


def test_team_goal_converted_with_alignments(harness):
    node, _, pubs, _, ex = harness
    arr = MapAlignmentArray()
    for rid, x, theta in (("r1", 0.0, 0.0), ("r2", 10.0, math.pi / 2)):
        a = MapAlignment(robot_id=rid, source_frame=f"{rid}/map", target_frame="global",
                         x=x, y=0.0, theta=theta, accepted=True)
        arr.alignments.append(a)
    pubs["align"].publish(arr)
    tg = TeamGoal(robot_id="r2", radius=3.0, victim=True)
    tg.header.frame_id = "r2/map"
    tg.goal.x, tg.goal.y = 1.0, 2.0
    pubs["team"].publish(tg)
    assert spin_until(ex, lambda: node.inputs.pending_inputs == 2, 10.0)
    node.on_pose(pose_msg(0.0, 0.0, 0.0, 0.1))   # lockstep: both are applied at this pose
    assert node.inputs.pending_inputs == 0
    goals, victims = node.inputs.team_goals_here()
    # r2's (1, 2) rotated by 90 deg -> (-2, 1), shifted by (10, 0) -> (8, 1) in r1/map.
    np.testing.assert_allclose(goals, [[8.0, 1.0, 3.0]], atol=1e-9)
    assert victims.tolist() == [True]


def test_goal_into_frame_roundtrip_and_parameters():
    src, dst = (1.0, 2.0, 0.3), (-0.5, 4.0, -1.2)
    x, y = goal_into_frame(0.7, -1.1, src, dst)
    back = goal_into_frame(x, y, dst, src)
    assert back == pytest.approx((0.7, -1.1))
    defaults = {k: v[0] for k, v in PARAMETERS.items()}
    cfg = config_from_parameters(defaults)
    assert cfg.strategy == "percolator" and math.isnan(cfg.percolator.threshold)
    assert cfg.percolator.effective_threshold == pytest.approx(0.407254)
    bad = dict(defaults, strategy="spiral")
    with pytest.raises(ValueError):
        config_from_parameters(bad)
    assert all(desc for _, desc in PARAMETERS.values())


def test_parameter_file_documents_every_parameter_with_its_default():
    from pathlib import Path

    from sar_common.params import load_parameter_file

    path = Path(__file__).resolve().parents[1] / "config" / "explore.yaml"
    values = load_parameter_file(path, "explore", "r1")
    assert set(values) == set(PARAMETERS)
    for name, (default, _) in PARAMETERS.items():
        assert values[name] == default, name
    text = path.read_text()
    for name in PARAMETERS:           # a comment line precedes each entry
        lines = text.splitlines()
        i = next(k for k, line in enumerate(lines) if line.strip().startswith(f"{name}:"))
        assert lines[i - 1].strip().startswith("#"), name
