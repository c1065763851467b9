"""Messages <-> `explore_inputs` types, one function per direction (no rclpy): the explore
node and the experiments' in-process runner convert through these, so the component sees the
same values in both.

An unstamped input (stamp 0) is gated by that stamp in lockstep (used at the next pose) and
aged from `now`, the receiver's clock: in `ExplorePort`, unless given, the latest stamp of the
robot's own scans and poses (the explore node reads no ROS clock, so /clock is not delivered
to it).
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point, PoseStamped, PoseWithCovarianceStamped, Twist
from nav_msgs.msg import OccupancyGrid
from sensor_msgs.msg import LaserScan
from visualization_msgs.msg import Marker

from sar_common.messages import (
    CdrWriter,
    MessageReadError,
    checked_scan,
    msg_to_grid,
    ns_to_time,
    stamped_pose_of,
    time_to_sec,
)
from sar_common.validation import CleanScan, GridValidationError
from sar_explore.explore_inputs import (
    ExploreInputs,
    ExploreStep,
    FrameAlignment,
    GridInput,
    PoseInput,
    TeamGoalInput,
    VictimInput,
)
from sar_explore.explorer import Decision
from sar_interfaces.msg import ExplorerStatus, MapAlignmentArray, TeamGoal, VictimDetection

# what the explore node publishes (relative names)
OUTPUT_TOPICS = frozenset({"cmd_vel", "explore/status", "explore/goal", "team_goal",
                           "explore/frontiers"})


def _stamp_or(stamp, now: float) -> float:
    t = time_to_sec(stamp)
    return t if t > 0.0 else now


def grid_input(msg: OccupancyGrid, now: float = 0.0) -> GridInput:
    """Raises GridValidationError for a malformed grid."""
    occ, meta = msg_to_grid(msg)
    return GridInput(time_to_sec(msg.header.stamp), _stamp_or(msg.header.stamp, now), occ, meta)


def scan_input(msg: LaserScan | bytes) -> tuple[float | None, CleanScan | None, str]:
    """(stamp s, cleaned scan or None, why not) of a LaserScan message or its serialized
    bytes (the node's raw subscription); the stamp is None when the bytes cannot be read."""
    scan, clean, error = checked_scan(msg)
    return (None if scan is None else scan.t), clean, error


def pose_input(msg: PoseWithCovarianceStamped | bytes, now: float = 0.0) -> PoseInput:
    """A pose message or its serialized bytes (the node's raw subscription)."""
    est = stamped_pose_of(msg, PoseWithCovarianceStamped)
    return PoseInput(est.stamp_ns, est.t if est.t > 0.0 else now, est.frame_id, est.pose)


def victim_input(msg: VictimDetection) -> VictimInput:
    return VictimInput(time_to_sec(msg.header.stamp), msg.victim_id, float(msg.position.x),
                       float(msg.position.y), bool(msg.reached))


def alignments_input(msg: MapAlignmentArray) -> tuple[float, list[FrameAlignment]]:
    return time_to_sec(msg.header.stamp), [
        FrameAlignment(a.robot_id, a.source_frame, float(a.x), float(a.y), float(a.theta),
                       bool(a.accepted)) for a in msg.alignments]


def team_goal_input(msg: TeamGoal, now: float = 0.0) -> TeamGoalInput:
    return TeamGoalInput(time_to_sec(msg.header.stamp), _stamp_or(msg.header.stamp, now),
                         msg.robot_id, msg.header.frame_id,
                         float(msg.goal.x), float(msg.goal.y), float(msg.radius),
                         bool(msg.victim), float(msg.position.x), float(msg.position.y),
                         float(msg.crowded.x), float(msg.crowded.y),
                         float(msg.crowded_radius))


# ----- outputs -------------------------------------------------------------------------------

def cmd_msg(step: ExploreStep) -> Twist:
    cmd = Twist()
    cmd.linear.x = step.v
    cmd.angular.z = step.w
    return cmd


def team_goal_msg(step: ExploreStep, robot_id: str, map_frame: str) -> TeamGoal:
    g = step.team_goal
    team = TeamGoal()
    team.header.stamp = ns_to_time(step.stamp_ns)
    team.header.frame_id = map_frame
    team.robot_id = robot_id
    team.goal = Point(x=g.x, y=g.y, z=0.0)
    team.radius = g.radius
    team.victim = g.victim
    team.position = Point(x=g.px, y=g.py, z=0.0)
    team.crowded = Point(x=g.crowded_x, y=g.crowded_y, z=0.0)
    team.crowded_radius = g.crowded_radius
    return team


def goal_msg(step: ExploreStep, map_frame: str) -> PoseStamped:
    goal = PoseStamped()
    goal.header.stamp = ns_to_time(step.stamp_ns)
    goal.header.frame_id = map_frame
    goal.pose.position.x, goal.pose.position.y = step.team_goal.x, step.team_goal.y
    goal.pose.orientation.w = 1.0
    return goal


def status_msg(dec: Decision, stamp_ns: int, robot_id: str, map_frame: str,
               late_inputs: int = 0, late_local_inputs: int = 0,
               stale_maps: int = 0) -> ExplorerStatus:
    s = dec.status
    out = ExplorerStatus()
    out.header.stamp = ns_to_time(stamp_ns)
    out.header.frame_id = map_frame
    out.robot_id = robot_id
    out.state = s.state
    out.strategy = s.strategy
    out.p_find = float(s.p_find)
    out.utility = float(s.utility)
    if s.goal is not None:
        out.goal = Point(x=float(s.goal[0]), y=float(s.goal[1]), z=0.0)
    out.frontier_count = int(s.frontier_count)
    out.distance_travelled = float(s.distance_travelled)
    out.using_global_map = bool(s.using_global_map)
    out.leave_events = int(s.leave_events)
    out.late_inputs = int(late_inputs)
    out.late_local_inputs = int(late_local_inputs)
    out.stale_maps = int(stale_maps)
    return out


def markers_msg(dec: Decision, stamp_ns: int, map_frame: str) -> bytes:
    """Frontier cells, the goal and the path as RViz/Foxglove markers: a serialized
    visualization_msgs/MarkerArray (a delete-all marker, then the frontier POINTS, the goal
    SPHERE and the path LINE_STRIP), written by `CdrWriter` without building a Point object
    per frontier cell (they were a quarter of the explore node's own CPU)."""
    markers = 2 + (dec.status.goal is not None) + (len(dec.path) > 0)
    w = CdrWriter().uint32(markers)
    w.marker(0, "", "", 0, Marker.ARROW, Marker.DELETEALL)
    frontiers = [np.asarray(g, np.float64).reshape(-1, 2) for g in dec.frontiers]
    w.marker(stamp_ns, map_frame, "frontiers", 0, Marker.POINTS, Marker.ADD,
             scale=(0.08, 0.08, 0.0), color=(0.1, 0.4, 1.0, 1.0),
             points_xy=np.concatenate(frontiers) if frontiers else None)
    if dec.status.goal is not None:
        gx, gy = map(float, dec.status.goal)
        w.marker(stamp_ns, map_frame, "goal", 1, Marker.SPHERE, Marker.ADD,
                 position=(gx, gy, 0.0), scale=(0.3, 0.3, 0.3), color=(1.0, 0.0, 0.0, 1.0))
    if len(dec.path):
        w.marker(stamp_ns, map_frame, "path", 2, Marker.LINE_STRIP, Marker.ADD,
                 scale=(0.04, 0.0, 0.0), color=(0.0, 0.8, 0.0, 1.0), points_xy=dec.path)
    return w.getvalue()


class ExplorePort:
    """The explore node's subscriptions and publications around one `ExploreInputs`:
    message in -> conversion -> component -> messages out. The node maps its topics onto
    these calls; the experiments' in-process runner calls the same on its bus.

    Malformed grids and scans are dropped with a warning (a malformed scan still counts as
    the laser's step: a pose waiting for it goes on without it; bytes that are no LaserScan
    at all have no stamp and are only warned about)."""

    def __init__(self, inputs: ExploreInputs) -> None:
        self.inputs = inputs
        self.latest_t = 0.0   # the receiver's clock: latest stamp of a scan or pose (s)

    def _now(self, now: float | None) -> float:
        return self.latest_t if now is None else now

    def on_map(self, msg: OccupancyGrid, now: float | None = None) -> None:
        try:
            self.inputs.on_map(grid_input(msg, self._now(now)))
        except GridValidationError as exc:
            self.inputs.warn(f"map:{type(exc).__name__}", f"map dropped: {exc}")

    def on_global_map(self, msg: OccupancyGrid, now: float | None = None) -> None:
        try:
            self.inputs.on_merged_map(grid_input(msg, self._now(now)))
        except GridValidationError as exc:
            self.inputs.warn(f"global:{type(exc).__name__}", f"global map dropped: {exc}")

    def on_scan(self, msg: LaserScan | bytes) -> list[ExploreStep]:
        stamp, clean, error = scan_input(msg)
        if clean is None:
            self.inputs.warn("scan", f"scan dropped: {error}")
        if stamp is None:
            return []
        self.latest_t = max(self.latest_t, stamp)
        return self.inputs.on_scan(stamp, clean)

    def on_victim(self, msg: VictimDetection) -> None:
        self.inputs.on_victim(victim_input(msg))

    def on_alignments(self, msg: MapAlignmentArray) -> None:
        self.inputs.on_alignments(*alignments_input(msg))

    def on_team_goal(self, msg: TeamGoal, now: float | None = None) -> None:
        self.inputs.on_team_goal(team_goal_input(msg, self._now(now)))

    def on_pose(self, msg: PoseWithCovarianceStamped | bytes, now: float | None = None
                ) -> list[ExploreStep]:
        try:
            pose = pose_input(msg, self._now(now))
        except MessageReadError as e:
            self.inputs.warn("pose", f"pose dropped: {e}")
            return []
        self.latest_t = max(self.latest_t, pose.t)
        return self.inputs.on_pose(pose)

    def outputs(self, step: ExploreStep, topics: frozenset[str] = OUTPUT_TOPICS
                ) -> list[tuple[str, object]]:
        """(relative topic, message) to publish for one step, in publication order; only
        `topics` are built. (The node publishes "cmd_vel", acks, then builds the rest:
        `explore_node.ExploreNode._publish`.)"""
        rid, frame = self.inputs.robot_id, self.inputs.map_frame
        out: list[tuple[str, object]] = ([("cmd_vel", cmd_msg(step))]
                                         if "cmd_vel" in topics else [])
        dec = step.decision
        if dec is None:
            return out
        if step.status_due and "explore/status" in topics:
            out.append(("explore/status", status_msg(dec, step.stamp_ns, rid, frame,
                                                     self.inputs.late_inputs,
                                                     self.inputs.late_local_inputs,
                                                     self.inputs.stale_maps)))
        if step.team_goal is not None:
            if "explore/goal" in topics and step.team_goal.radius > 0:
                out.append(("explore/goal", goal_msg(step, frame)))
            if "team_goal" in topics:
                out.append(("team_goal", team_goal_msg(step, rid, frame)))
        if step.markers_due and "explore/frontiers" in topics:
            out.append(("explore/frontiers", markers_msg(dec, step.stamp_ns, frame)))
        return out
