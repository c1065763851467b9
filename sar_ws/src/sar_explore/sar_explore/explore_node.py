"""ExploreNode: the ROS adapter around `explorer.Explorer` (one per robot namespace rK).

Subscribes (relative names): map, global_map (nav_msgs/OccupancyGrid, MAP_QOS), pose
(PoseWithCovarianceStamped in rK/map, RELIABLE), scan (LaserScan, sensor QoS), victim
(sar_interfaces/VictimDetection in the body frame), team_goals (TeamGoal, other robots' goals in
their map frames), alignments (MapAlignmentArray: each robot's transform to "global", used to
bring others' goals into this robot's frame).
Publishes: cmd_vel (Twist), explore/goal (PoseStamped), explore/status (ExplorerStatus),
explore/frontiers (MarkerArray), team_goal (TeamGoal, when the goal changes) and, in lockstep,
/sim/step_ack (StepAck) after the cmd_vel answering the pose stamped t_k.

A thin adapter: the input rules, the explorer and what a pose's decision puts out live in
`explore_inputs.ExploreInputs` (the experiments' runner calls the same component); messages
are converted by `explore_messages`, parameters come from `explore_settings`. Every decision
is driven by a pose message and stamped with that pose's time. The node reads no ROS clock:
an unstamped input is aged from the latest scan or pose stamp (`ExplorePort.latest_t`), so it
needs no /clock subscription (`use_sim_time` changes nothing). Bad input (malformed grid,
scan, non-finite pose, wrong frame) is logged once per kind and dropped.
"""

from __future__ import annotations

import sys

from geometry_msgs.msg import PoseStamped, PoseWithCovarianceStamped, Twist
from nav_msgs.msg import OccupancyGrid
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from visualization_msgs.msg import MarkerArray

from sar_common.messages import ns_to_time
from sar_common.qos import ACK_QOS, MAP_QOS, RELIABLE_QOS, sensor_qos
from sar_common.ros_utils import LockstepReady, declare_parameters_from, run_node
from sar_explore.explore_inputs import ExploreStep
from sar_explore.explore_messages import OUTPUT_TOPICS, ExplorePort
from sar_explore.explore_settings import PARAMETERS, config_from_parameters, inputs_from_parameters
from sar_interfaces.msg import (
    ExplorerStatus,
    MapAlignmentArray,
    StepAck,
    TeamGoal,
    VictimDetection,
)

__all__ = ["PARAMETERS", "ExploreNode", "config_from_parameters", "main"]


# Published before the lockstep ack / after it.
_CHAIN_OUTPUTS = frozenset({"cmd_vel"})
_LATER_OUTPUTS = OUTPUT_TOPICS - _CHAIN_OUTPUTS


class ExploreNode(Node):
    """Frontier explorer of one robot (node name "explore", namespace "/rK")."""

    def __init__(self, **kwargs) -> None:
        super().__init__("explore", **kwargs)
        defaults = {k: v[0] for k, v in PARAMETERS.items()}
        descriptions = {k: v[1] for k, v in PARAMETERS.items()}
        self.params = declare_parameters_from(self, defaults, descriptions)
        log = self.get_logger()
        self.inputs = inputs_from_parameters(self.params, self.get_namespace(),
                                             warn=log.warning, info=log.info)
        self.explorer = self.inputs.explorer
        self.robot_id = self.inputs.robot_id
        self.map_frame = self.inputs.map_frame
        self.lockstep = self.inputs.lockstep

        self.port = ExplorePort(self.inputs)
        self.pubs = {topic: self.create_publisher(kind, topic, RELIABLE_QOS) for topic, kind in (
            ("cmd_vel", Twist), ("explore/goal", PoseStamped),
            ("explore/status", ExplorerStatus), ("explore/frontiers", MarkerArray),
            ("team_goal", TeamGoal))}
        self.ack_pub = (self.create_publisher(StepAck, "/sim/step_ack", ACK_QOS)
                        if self.lockstep else None)
        # Ready once the relay's latched state for this robot has publishers too: matched
        # late, it would arrive at a load-dependent step (team_goals has none in a team of
        # one; the relay's endpoints are discovered together).
        self.ready = (LockstepReady(self, self.ack_pub,
                                    ["pose", "map", "global_map", "alignments"])
                      if self.lockstep else None)
        self.create_subscription(OccupancyGrid, "map", self.on_map, MAP_QOS)
        self.create_subscription(OccupancyGrid, "global_map", self.on_global_map, MAP_QOS)
        self.create_subscription(LaserScan, "scan", self.on_scan, sensor_qos(self.lockstep),
                                 raw=True)
        self.create_subscription(VictimDetection, "victim", self.on_victim, RELIABLE_QOS)
        self.create_subscription(TeamGoal, "team_goals", self.on_team_goal, RELIABLE_QOS)
        self.create_subscription(MapAlignmentArray, "alignments", self.on_alignments, MAP_QOS)
        # Created last: poses drive the decisions, everything else only updates state.
        # (raw: 10 a second, read without building the message's Python objects)
        self.create_subscription(PoseWithCovarianceStamped, "pose", self.on_pose, RELIABLE_QOS,
                                 raw=True)
        log.info(
            f"explorer for {self.robot_id} in {self.map_frame}: strategy "
            f"{self.explorer.cfg.strategy}, P_find threshold "
            f"{self.explorer.percolator.cfg.effective_threshold:.6f}, lockstep {self.lockstep}")

    # ----- inputs: the port converts and calls the component --------------------------------
    def on_map(self, msg: OccupancyGrid) -> None:
        self.port.on_map(msg)

    def on_global_map(self, msg: OccupancyGrid) -> None:
        self.port.on_global_map(msg)

    def on_scan(self, msg: LaserScan | bytes) -> None:
        self._publish(self.port.on_scan(msg))

    def on_victim(self, msg: VictimDetection) -> None:
        self.port.on_victim(msg)

    def on_alignments(self, msg: MapAlignmentArray) -> None:
        self.port.on_alignments(msg)

    def on_team_goal(self, msg: TeamGoal) -> None:
        self.port.on_team_goal(msg)

    def on_pose(self, msg: PoseWithCovarianceStamped | bytes) -> None:
        self._publish(self.port.on_pose(msg))

    # ----- outputs ------------------------------------------------------------------------
    def _publish(self, steps: list[ExploreStep]) -> None:
        if steps and self.ready is not None:
            self.ready.stop()
        for step in steps:
            # The simulator waits for the command and the ack only: the status, goals and
            # markers are built after them.
            for topic, msg in self.port.outputs(step, _CHAIN_OUTPUTS):
                self.pubs[topic].publish(msg)
            self._ack(step)
            for topic, msg in self.port.outputs(step, _LATER_OUTPUTS):
                self.pubs[topic].publish(msg)

    def _ack(self, step: ExploreStep) -> None:
        """Lockstep: the step stamped `stamp` is fully handled (cmd_vel already sent)."""
        if self.ack_pub is not None:
            self.ack_pub.publish(StepAck(node=self.get_fully_qualified_name(), step=0,
                                          stamp=ns_to_time(step.stamp_ns)))


def main(args=None) -> int:
    return run_node(ExploreNode, "explore", args)


if __name__ == "__main__":
    sys.exit(main())
