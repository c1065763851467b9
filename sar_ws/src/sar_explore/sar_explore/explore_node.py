"""ExploreNode: the ROS adapter around `explorer.Explorer` (one per robot namespace rK).

Subscribes (relative names): map, global_map (nav_msgs/OccupancyGrid, MAP_QOS), pose
(PoseWithCovarianceStamped in rK/map, RELIABLE), scan (LaserScan, sensor QoS), victim
(sar_interfaces/VictimDetection in the body frame), team_goals (TeamGoal, other robots' goals in
their map frames), alignments (MapAlignmentArray: each robot's transform to "global", used to
bring others' goals into this robot's frame).
Publishes: cmd_vel (Twist), explore/goal (PoseStamped), explore/status (ExplorerStatus),
explore/frontiers (MarkerArray), team_goal (TeamGoal, when the goal changes) and, in lockstep,
/sim/step_ack (StepAck) after the cmd_vel answering the pose stamped t_k.

Every decision is driven by a pose message and stamped with that pose's time, so a lockstep
run repeats exactly. Bad input (malformed grid, scan, non-finite pose, wrong frame) is logged
once per kind and dropped.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from geometry_msgs.msg import Point, PoseStamped, PoseWithCovarianceStamped, Twist
from nav_msgs.msg import OccupancyGrid
from rclpy.node import Node
from sensor_msgs.msg import LaserScan
from visualization_msgs.msg import Marker, MarkerArray

from sar_common.messages import msg_to_grid, quaternion_to_yaw, scan_to_clean, time_to_sec
from sar_common.qos import ACK_QOS, MAP_QOS, RELIABLE_QOS, sensor_qos
from sar_common.ros_utils import LockstepReady, declare_parameters_from, run_node
from sar_common.validation import GridValidationError, ScanValidationError
from sar_explore.explorer import Decision, Explorer, ExplorerConfig, ExplorerError
from sar_explore.path_cost import CostConfig
from sar_explore.path_follower import FollowerConfig
from sar_explore.percolator import PercolatorConfig
from sar_explore.utility import UtilityWeights
from sar_interfaces.msg import (
    ExplorerStatus,
    MapAlignmentArray,
    StepAck,
    TeamGoal,
    VictimDetection,
)

# name -> (default, description). Negative values mean "derive" where stated.
# deferred input kinds (see the _defer calls): 0 own map, 1 merged map, 2 alignments, 3 team
# goal, 4 victim; the own map and victims come straight from SLAM and the simulator, the
# others over the radio relay
LOCAL_INPUTS = (0, 4)


def split_due(deferred: list, t: float, input_lag: float, local_input_lag: float
              ) -> tuple[list, list]:
    """Lockstep input gating: the deferred (stamp s, kind, tie, apply) entries old enough to
    use at time t (the own map and victims after local_input_lag, the rest after input_lag),
    in (stamp, kind, tie) order, and the entries still waiting. The node and the
    experiments' core runner (sar_bringup.mission_core) both gate through this."""
    def is_due(e) -> bool:
        lag = local_input_lag if e[1] in LOCAL_INPUTS else input_lag
        return e[0] <= t - lag + 1e-9

    due = sorted((e for e in deferred if is_due(e)), key=lambda e: e[:3])
    return due, [e for e in deferred if not is_due(e)]


def gate_stamp(ts: float, kind: int, released_t: float | None, input_lag: float,
               local_input_lag: float, late_period: float) -> tuple[float, bool]:
    """The stamp a lockstep input is gated by (see `split_due`), and whether it came late.

    An input stamped `ts` that arrives when the pose it was due at (ts + lag) has already been
    handled -- the radio relay hands a latched map or alignment over when a link comes back,
    long after its stamp -- is gated as if stamped at the next multiple of `late_period` (the
    simulator's radio_period, when the relay hands such state over) at or after the last
    released pose `released_t` (the own map and victims, which do not pass the relay, are used
    at the next pose). Whether it arrived just before or just after the pose of that
    graph step, it is then used at the same pose, in the node and in the core runner."""
    lag = local_input_lag if kind in LOCAL_INPUTS else input_lag
    if released_t is None or ts > released_t - lag + 1e-9:
        return ts, False
    if kind in LOCAL_INPUTS:   # not over the relay: used at the next pose
        return ts, True
    if late_period <= 0:
        return released_t, True
    return math.ceil(released_t / late_period - 1e-6) * late_period, True


PARAMETERS: dict[str, tuple[object, str]] = {
    "robot_id": ("", "robot id (e.g. 'r1'); empty = the node's namespace"),
    "map_frame": ("", "this robot's map frame; empty = '<robot_id>/map'"),
    "lockstep": (False, "publish a StepAck on /sim/step_ack after each cmd_vel (lockstep sim)"),
    "local_input_lag": (0.3, "lockstep: the robot's own map and victim detections stamped t "
                             "are used from the first pose stamped >= t + local_input_lag (s)"),
    "input_lag": (1.0, "lockstep: what comes over the radio relay (merged maps, team goals, "
                       "alignments) stamped t is used from the first pose stamped >= t + "
                       "input_lag (s); the relay may hold a message until the next link "
                       "graph, so this must exceed the simulator's radio_period; decisions "
                       "do not depend on message delivery times"),
    "late_input_period": (0.5, "lockstep: an input that arrives after the pose due to use it "
                               "(latched state the relay hands over when a link comes back) "
                               "is used input_lag after the next multiple of this (s; the "
                               "simulator's radio_period)"),
    "scan_lag": (0.1, "lockstep: the safety check uses the newest scan stamped <= pose stamp - "
                      "scan_lag (s)"),
    "strategy": ("percolator", "'percolator' (dissertation 4.1, default), 'nearest_frontier' "
                 "(its baseline) or 'utility' (eq. 4.8 without the percolator)"),
    "cost_model": ("wavefront", "U_C: 'wavefront' (path cost on the inflated grid, m) or "
                   "'manhattan' (eq. 4.11, m)"),
    "robot_radius": (0.2, "robot footprint radius (m)"),
    "inflation_margin": (0.05, "clearance added to the radius for the lethal zone (m)"),
    "narrow_cost": (5.0, "extra cost factor of passages wider than the robot but narrower than "
                    "robot_radius + inflation_margin (0 = lethal)"),
    "unknown_mode": ("lethal", "planning through unknown cells: 'lethal', 'free' or 'cost'"),
    "unknown_cost_factor": (2.0, "cost multiplier per metre of unknown cells in 'cost' mode"),
    "clearance_radius": (0.6, "obstacle distance below which path cost rises (m)"),
    "clearance_weight": (4.0, "extra cost factor at the lethal edge, linear to 0 at "
                         "clearance_radius"),
    "region_radius": (1.0, "half side of the square region R of eq. 4.9 (m)"),
    "min_frontier_extent": (-1.0, "frontier groups spanning less are dropped (m); negative = "
                            "2 x (robot_radius + inflation_margin)"),
    "info_weight": (1.0, "weight of U_I (eq. 4.8)"),
    "cost_weight": (10.0, "weight of U_C (bits per metre, eq. 4.8)"),
    "team_reduction": (0.9, "share of U_I removed at a team mate's goal (0..1)"),
    "team_goal_radius": (3.0, "radius announced around this robot's goal (m)"),
    "team_goal_timeout": (30.0, "team mates' goals older than this are forgotten (s)"),
    "team_partition": (True, "frontiers nearer to a team mate's goal than to this robot count "
                             "as covered by it to partition_share (Voronoi split)"),
    "partition_share": (0.5, "coverage share (0..1) of frontiers on a team mate's side"),
    "stand_down_timeout": (60.0, "while a team mate heads for a victim it sees, stop for up "
                                 "to this long, then explore on (s); 0 = never stand down"),
    "percolator_window": (5.0, "dt of eq. 4.12 (s)"),
    "sensing_range": (6.0, "S_max of eq. 4.12 (m), the laser's maximum range"),
    "percolator_threshold": (-1.0, "P_find threshold; negative = p_c of percolation_lattice"),
    "percolation_lattice": ("site8", "'site8' (p_c = 0.407254, 8-neighbour moves as planned) "
                            "or 'site4' (p_c = 0.592746)"),
    "band_unknown": ("exclude", "unknown cells in the swept band of eq. 4.12: 'exclude' (free "
                     "share of the observed band cells), 'obstacle' or 'free'"),
    "percolator_min_travel": (0.3, "P_find is undefined below this travel in the window (m)"),
    "percolator_period": (0.5, "re-evaluate P_find at most this often (s)"),
    "leave_hysteresis": (0.05, "P_find must exceed threshold + this to stop leaving"),
    "leave_min_distance": (3.0, "while leaving, prefer frontiers at least this far (m)"),
    "crowded_radius": (-1.0, "radius of the region remembered as crowded where the "
                       "percolator fired (m); negative = sensing_range"),
    "crowded_memory": (120.0, "how long a crowded region is remembered (s)"),
    "crowded_gain_factor": (0.25, "U_I multiplier for frontiers inside a crowded region "
                            "(0..1)"),
    "use_cluster_estimate": (False, "scale U_I by the percolation-cluster estimate"),
    "cluster_radius": (1.5, "neighbourhood half side for the cluster estimate (m)"),
    "cluster_weight": (0.5, "weight w of the cluster factor (1 - w + w P), 0..1"),
    "v_max": (0.5, "forward speed limit (m/s)"),
    "w_max": (1.5, "turn rate limit (rad/s)"),
    "a_max": (1.0, "linear acceleration limit (m/s^2)"),
    "alpha_max": (3.0, "angular acceleration limit (rad/s^2)"),
    "lookahead": (0.6, "pure-pursuit look-ahead distance (m)"),
    "goal_tolerance": (0.3, "a frontier goal counts as reached within this (m)"),
    "frontier_reach": (0.5, "a frontier cell is reachable if a reachable cell lies this close "
                       "(m)"),
    "min_lookahead": (0.25, "look-ahead shrinks to the nearest scan return, not below this (m)"),
    "safety_distance": (0.05, "gap kept between footprint and obstacles in the latest scan, "
                        "ahead and along the predicted arc (m)"),
    "squeeze_distance": (0.02, "on a path through the planner's narrow cells (between the "
                         "bare radius and radius + margin), where the arc is not clear by "
                         "safety_distance, creep on at squeeze_speed if the footprint stays "
                         "this clear (m); >= safety_distance disables it"),
    "squeeze_speed": (0.08, "creep speed while squeezing through a tight passage (m/s)"),
    "blocked_timeout": (1.5, "blocked by the safety stop this long triggers recovery (s)"),
    "stuck_timeout": (5.0, "no path progress for this long triggers recovery (s)"),
    "backoff_time": (1.0, "recovery: back-off duration (s)"),
    "backoff_speed": (0.15, "recovery: back-off speed (m/s)"),
    "replan_period": (2.0, "re-plan and re-evaluate goals at least this often (s)"),
    "idle_replan_period": (0.5, "with no goal, look for one at most this often (s); a new map "
                                "triggers it at once"),
    "switch_margin": (50.0, "a new frontier must beat the current goal by this (bits)"),
    "goal_keep_radius": (1.5, "frontier cells this close to the goal are the same target (m)"),
    "min_goal_gain": (5.0, "a goal with U_I below this is used up (bits)"),
    "progress_timeout": (15.0, "goal blacklisted if its path cost has not dropped by "
                         "progress_min within this (s)"),
    "progress_min": (0.3, "least path-cost drop counted as progress (m)"),
    "blacklist_radius": (0.5, "blacklisted goals block candidates within this (m)"),
    "blacklist_timeout": (60.0, "how long a goal stays blacklisted (s)"),
    "max_recoveries": (2, "follower recoveries on one goal before it is blacklisted"),
    "narrow_fallback": (True, "with no reachable frontier, retry without the inflation margin "
                        "before reporting 'explored'"),
    "victim_approach_distance": (0.6, "drive straight at a victim within this (m)"),
    "search_range": (3.0, "victim sensor range: the edges of what it has covered from this "
                          "close are goal candidates too, uncovered free cells add "
                          "search_weight bits to U_I; 0 = plain occupancy frontiers (m)"),
    "search_team_map": (False, "free cells known only from team mates' maps count as not "
                               "covered by the victim sensor too"),
    "search_weight": (0.3, "U_I of a free cell the victim sensor has not covered, with "
                           "search_range > 0 (bits; an unknown cell counts 1)"),
    "trail_traversable": (True, "cells the robot's centre has passed through stay traversable "
                          "for the planner even where the inflation closes them"),
    "global_map_timeout": (30.0, "a merged map older than this is ignored (s)"),
    "free_below": (25, "occupancy below which a cell is free (0..100)"),
    "occupied_from": (65, "occupancy from which a cell is occupied (0..100)"),
    "marker_period": (1.0, "publish explore/frontiers at most this often (s)"),
}


def config_from_parameters(p: dict) -> ExplorerConfig:
    """Pack the node's parameter values into the core's settings object.

    Raises:
        ValueError (ExplorerError, PathCostError, ...): a value is out of range.
    """
    cost = CostConfig(robot_radius=float(p["robot_radius"]),
                      inflation_margin=float(p["inflation_margin"]),
                      unknown_mode=str(p["unknown_mode"]),
                      unknown_cost_factor=float(p["unknown_cost_factor"]),
                      clearance_radius=float(p["clearance_radius"]),
                      clearance_weight=float(p["clearance_weight"]),
                      narrow_cost=float(p["narrow_cost"]),
                      free_below=int(p["free_below"]), occupied_from=int(p["occupied_from"]))
    thr = float(p["percolator_threshold"])
    perc = PercolatorConfig(window_s=float(p["percolator_window"]),
                            robot_radius=float(p["robot_radius"]),
                            sensing_range=float(p["sensing_range"]),
                            threshold=thr if thr >= 0 else float("nan"),
                            lattice=str(p["percolation_lattice"]),
                            band_unknown=str(p["band_unknown"]),
                            min_travel_m=float(p["percolator_min_travel"]),
                            free_below=int(p["free_below"]),
                            occupied_from=int(p["occupied_from"]))
    follower = FollowerConfig(v_max=float(p["v_max"]), w_max=float(p["w_max"]),
                              a_max=float(p["a_max"]), alpha_max=float(p["alpha_max"]),
                              lookahead=float(p["lookahead"]),
                              min_lookahead=float(p["min_lookahead"]),
                              goal_tolerance=float(p["goal_tolerance"]),
                              robot_radius=float(p["robot_radius"]),
                              safety_distance=float(p["safety_distance"]),
                              squeeze_distance=float(p["squeeze_distance"]),
                              squeeze_speed=float(p["squeeze_speed"]),
                              blocked_timeout=float(p["blocked_timeout"]),
                              stuck_timeout=float(p["stuck_timeout"]),
                              backoff_time=float(p["backoff_time"]),
                              backoff_speed=float(p["backoff_speed"]))
    extent = float(p["min_frontier_extent"])
    return ExplorerConfig(
        strategy=str(p["strategy"]), cost_model=str(p["cost_model"]),
        region_radius=float(p["region_radius"]),
        min_frontier_extent=extent if extent >= 0 else float("nan"),
        weights=UtilityWeights(float(p["info_weight"]), float(p["cost_weight"]),
                               float(p["team_reduction"])),
        cost=cost, percolator=perc, follower=follower,
        team_goal_radius=float(p["team_goal_radius"]),
        goal_tolerance=float(p["goal_tolerance"]), frontier_reach=float(p["frontier_reach"]),
        min_goal_gain=float(p["min_goal_gain"]),
        replan_period=float(p["replan_period"]),
        idle_replan_period=float(p["idle_replan_period"]), switch_margin=float(p["switch_margin"]),
        goal_keep_radius=float(p["goal_keep_radius"]),
        progress_timeout=float(p["progress_timeout"]), progress_min=float(p["progress_min"]),
        blacklist_radius=float(p["blacklist_radius"]),
        blacklist_timeout=float(p["blacklist_timeout"]),
        max_recoveries=int(p["max_recoveries"]), narrow_fallback=bool(p["narrow_fallback"]),
        leave_hysteresis=float(p["leave_hysteresis"]),
        leave_min_distance=float(p["leave_min_distance"]),
        crowded_radius=(float(p["crowded_radius"]) if float(p["crowded_radius"]) >= 0
                        else float("nan")),
        crowded_memory=float(p["crowded_memory"]),
        crowded_gain_factor=float(p["crowded_gain_factor"]),
        use_cluster_estimate=bool(p["use_cluster_estimate"]),
        cluster_radius=float(p["cluster_radius"]), cluster_weight=float(p["cluster_weight"]),
        victim_approach_distance=float(p["victim_approach_distance"]),
        search_range=float(p["search_range"]), search_weight=float(p["search_weight"]),
        search_team_map=bool(p["search_team_map"]),
        trail_traversable=bool(p["trail_traversable"]),
        percolator_period=float(p["percolator_period"]),
        global_map_timeout=float(p["global_map_timeout"]),
        team_goal_timeout=float(p["team_goal_timeout"]),
        stand_down_timeout=float(p["stand_down_timeout"]),
        team_partition=bool(p["team_partition"]), partition_share=float(p["partition_share"]),
        free_below=int(p["free_below"]), occupied_from=int(p["occupied_from"]))


def transform_point(x: float, y: float, tx: float, ty: float, theta: float
                    ) -> tuple[float, float]:
    """p' = R(theta) p + t."""
    c, s = math.cos(theta), math.sin(theta)
    return c * x - s * y + tx, s * x + c * y + ty


def goal_into_frame(x: float, y: float, src: tuple[float, float, float],
                    dst: tuple[float, float, float]) -> tuple[float, float]:
    """A point in a source map frame into a destination map frame, both given by their
    transforms (x, y, theta) to the common global frame (MapAlignment convention)."""
    gx, gy = transform_point(x, y, *src)
    dx, dy = gx - dst[0], gy - dst[1]
    c, s = math.cos(-dst[2]), math.sin(-dst[2])
    return c * dx - s * dy, s * dx + c * dy


def team_goals_in_frame(team: dict, alignments: dict, map_frame: str, robot_id: str
                        ) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Team mates' goals in this robot's map frame.

    Args:
        team: robot id -> (x, y, radius, time, frame, victim) as announced.
        alignments: frame or robot id -> (x, y, theta) of that map frame in the global frame.

    Returns:
        (M, 3) rows (x, y, radius), (M,) victim flags, and the ids whose goal could not be
        converted yet (no alignment for its frame or this robot's).
    """
    rows, flags, skipped = [], [], []
    for rid, (x, y, r, _t, frame, victim) in team.items():
        if frame == map_frame:
            rows.append((x, y, r))
            flags.append(victim)
            continue
        src = alignments.get(frame) or alignments.get(rid)
        dst = alignments.get(map_frame) or alignments.get(robot_id)
        if src is None or dst is None:
            skipped.append(rid)
            continue
        rows.append((*goal_into_frame(x, y, src, dst), r))
        flags.append(victim)
    return (np.array(rows, dtype=float).reshape(-1, 3), np.array(flags, dtype=bool),
            skipped)


class ExploreNode(Node):
    """Frontier explorer of one robot (node name "explore", namespace "/rK")."""

    def __init__(self, **kwargs) -> None:
        super().__init__("explore", **kwargs)
        defaults = {k: v[0] for k, v in PARAMETERS.items()}
        descriptions = {k: v[1] for k, v in PARAMETERS.items()}
        self.params = declare_parameters_from(self, defaults, descriptions)
        self.robot_id = self.params["robot_id"] or self.get_namespace().strip("/") or "r1"
        self.map_frame = self.params["map_frame"] or f"{self.robot_id}/map"
        self.lockstep = bool(self.params["lockstep"])
        self.explorer = Explorer(config_from_parameters(self.params))
        self._warned: set[str] = set()
        self._scan = None
        self._pending_victims: list[tuple[float, float, bool]] = []
        # Lockstep: inputs wait here, keyed (stamp, kind, tie), until input_lag old.
        self.input_lag = float(self.params["input_lag"])
        self.local_input_lag = float(self.params["local_input_lag"])
        self.scan_lag = float(self.params["scan_lag"])
        self.late_input_period = float(self.params["late_input_period"])
        self._deferred: list[tuple[float, int, str, object]] = []
        self._release_t: float | None = None  # stamp of the last pose inputs were released at
        self.late_inputs = 0  # lockstep inputs that arrived after the pose due to use them
        self._pose_waiting: PoseWithCovarianceStamped | None = None  # for its safety scan
        self._scan_period: float | None = None
        self.scan_waits = 0
        self._scans: list[tuple[float, object]] = []
        self._poses: list[tuple[float, np.ndarray]] = []
        self._alignments: dict[str, tuple[float, float, float]] = {}
        self._team: dict[str, tuple[float, float, float, float, str]] = {}
        self._map_shape: tuple[int, int] | None = None
        self._last_marker_t = -math.inf
        self.decision: Decision | None = None

        self.cmd_pub = self.create_publisher(Twist, "cmd_vel", RELIABLE_QOS)
        self.goal_pub = self.create_publisher(PoseStamped, "explore/goal", RELIABLE_QOS)
        self.status_pub = self.create_publisher(ExplorerStatus, "explore/status", RELIABLE_QOS)
        self.marker_pub = self.create_publisher(MarkerArray, "explore/frontiers", RELIABLE_QOS)
        self.team_pub = self.create_publisher(TeamGoal, "team_goal", RELIABLE_QOS)
        self.ack_pub = (self.create_publisher(StepAck, "/sim/step_ack", ACK_QOS)
                        if self.lockstep else None)
        self.ready = (LockstepReady(self, self.ack_pub, ["pose", "map"])
                      if self.lockstep else None)
        self.create_subscription(OccupancyGrid, "map", self.on_map, MAP_QOS)
        self.create_subscription(OccupancyGrid, "global_map", self.on_global_map, MAP_QOS)
        self.create_subscription(LaserScan, "scan", self.on_scan, sensor_qos(self.lockstep))
        self.create_subscription(VictimDetection, "victim", self.on_victim, RELIABLE_QOS)
        self.create_subscription(TeamGoal, "team_goals", self.on_team_goal, RELIABLE_QOS)
        self.create_subscription(MapAlignmentArray, "alignments", self.on_alignments, MAP_QOS)
        # Created last: poses drive the decisions, everything else only updates state.
        self.create_subscription(PoseWithCovarianceStamped, "pose", self.on_pose, RELIABLE_QOS)
        self.get_logger().info(
            f"explorer for {self.robot_id} in {self.map_frame}: strategy "
            f"{self.explorer.cfg.strategy}, P_find threshold "
            f"{self.explorer.percolator.cfg.effective_threshold:.6f}, lockstep {self.lockstep}")

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)

    # ----- inputs -------------------------------------------------------------------------
    def _defer(self, stamp, kind: int, tie: str, apply) -> None:
        """Apply now (free-running) or when input_lag old (lockstep, see _release)."""
        if not self.lockstep:
            apply()
            return
        ts, late = gate_stamp(time_to_sec(stamp), kind, self._release_t, self.input_lag,
                              self.local_input_lag, self.late_input_period)
        if late:
            self.late_inputs += 1
            if kind in LOCAL_INPUTS:   # used at the next pose: the run may not repeat
                self._warn_once(f"late:{kind}", f"lockstep: an input of kind {kind} stamped "
                                f"{time_to_sec(stamp):.2f} s arrived after the pose at "
                                f"{self._release_t:.2f} s that was due to use it "
                                f"(local_input_lag {self.local_input_lag} s)")
        self._deferred.append((ts, kind, tie, apply))

    def _release(self, t: float) -> None:
        self._release_t = t if self._release_t is None else max(self._release_t, t)
        due, self._deferred = split_due(self._deferred, t, self.input_lag,
                                        self.local_input_lag)
        for _stamp, _kind, _tie, apply in due:
            apply()

    def _pose_at(self, t: float) -> np.ndarray | None:
        """The newest pose stamped <= t (poses arrive every step)."""
        best = None
        for tp, pose in self._poses:
            if tp <= t + 1e-9:
                best = pose
        return best

    def on_map(self, msg: OccupancyGrid) -> None:
        self._defer(msg.header.stamp, 0, "", lambda: self._apply_map(msg))

    def _apply_map(self, msg: OccupancyGrid) -> None:
        try:
            occ, meta = msg_to_grid(msg)
            self.explorer.set_map(occ, meta)
        except (GridValidationError, ExplorerError) as exc:
            self._warn_once(f"map:{type(exc).__name__}", f"map dropped: {exc}")
            return
        if self._map_shape is not None and self._map_shape != occ.shape:
            self.get_logger().info(f"map size changed {self._map_shape} -> {occ.shape}")
        self._map_shape = occ.shape

    def on_global_map(self, msg: OccupancyGrid) -> None:
        self._defer(msg.header.stamp, 1, "", lambda: self._apply_global_map(msg))

    def _apply_global_map(self, msg: OccupancyGrid) -> None:
        try:
            occ, meta = msg_to_grid(msg)
            if meta.frame_id and meta.frame_id != self.map_frame:
                raise ExplorerError(f"global map in frame '{meta.frame_id}', expected "
                                    f"'{self.map_frame}'")
            self.explorer.set_global_map(occ, meta, self._input_time(msg.header.stamp))
        except (GridValidationError, ExplorerError) as exc:
            self._warn_once(f"global:{type(exc).__name__}", f"global map dropped: {exc}")

    def on_scan(self, msg: LaserScan) -> None:
        try:
            clean = scan_to_clean(msg)
        except ScanValidationError as exc:
            self._warn_once("scan", f"scan dropped: {exc}")
            clean = None
        if not self.lockstep:
            if clean is not None:
                self._scan = clean
            return
        ts = time_to_sec(msg.header.stamp)
        if self._scans and ts > self._scans[-1][0] + 1e-9:
            self._scan_period = ts - self._scans[-1][0] if self._scan_period is None else \
                min(self._scan_period, ts - self._scans[-1][0])
        if clean is not None:
            self._scans = self._scans[-20:] + [(ts, clean)]
        waiting = self._pose_waiting
        if waiting is not None and ts >= time_to_sec(waiting.header.stamp) - self.scan_lag - 1e-9:
            self._pose_waiting = None
            self._handle_pose(waiting, force=True)

    def _safety_scan_missing(self, t: float) -> bool:
        """Lockstep: the scan the pose at t must use (stamped t - scan_lag) is due by the laser's
        rate but has not arrived yet (it travels on its own topic and may be overtaken)."""
        if not self._scans or self._scan_period is None:
            return False
        return self._scans[-1][0] + self._scan_period <= t - self.scan_lag + 1e-6

    def _input_time(self, stamp) -> float:
        """A message's stamp as its time (the node clock if unstamped)."""
        t = time_to_sec(stamp)
        return t if t > 0.0 else self._now()

    def on_victim(self, msg: VictimDetection) -> None:
        x, y = float(msg.position.x), float(msg.position.y)
        if not (math.isfinite(x) and math.isfinite(y)):
            self._warn_once("victim", "victim detection with a non-finite position dropped")
            return
        # Body frame -> map frame with the pose of the detection's step.
        tv = time_to_sec(msg.header.stamp)
        if self.lockstep:
            self._defer(msg.header.stamp, 4, msg.victim_id,
                        lambda: self._apply_victim(tv, x, y, bool(msg.reached)))
        else:
            self._pending_victims.append((x, y, bool(msg.reached)))

    def _apply_victim(self, tv: float, bx: float, by: float, reached: bool) -> None:
        pose = self._pose_at(tv)
        if pose is None:
            self._pending_victims.append((bx, by, reached))
            return
        c, s = math.cos(pose[2]), math.sin(pose[2])
        self.explorer.report_victim((pose[0] + c * bx - s * by, pose[1] + s * bx + c * by),
                                    reached)

    def on_alignments(self, msg: MapAlignmentArray) -> None:
        self._defer(msg.header.stamp, 2, "", lambda: self._apply_alignments(msg))

    def _apply_alignments(self, msg: MapAlignmentArray) -> None:
        for a in msg.alignments:
            vals = (float(a.x), float(a.y), float(a.theta))
            if a.accepted and all(math.isfinite(v) for v in vals):
                self._alignments[a.robot_id] = vals
                self._alignments[a.source_frame] = vals

    def on_team_goal(self, msg: TeamGoal) -> None:
        rid = msg.robot_id
        if rid == self.robot_id:
            return
        x, y, r = float(msg.goal.x), float(msg.goal.y), float(msg.radius)
        if not all(math.isfinite(v) for v in (x, y, r)):
            self._warn_once("team:nan", f"team goal of {rid} is not finite, dropped")
            return
        frame, victim = msg.header.frame_id, bool(msg.victim)
        stamp = msg.header.stamp
        self._defer(stamp, 3, rid, lambda: self._team.__setitem__(
            rid, (x, y, r, self._input_time(stamp), frame, victim)))

    # ----- the decision -------------------------------------------------------------------
    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _team_goals_here(self) -> tuple[np.ndarray, np.ndarray]:
        rows, victims, skipped = team_goals_in_frame(self._team, self._alignments,
                                                     self.map_frame, self.robot_id)
        for rid in skipped:
            self._warn_once(f"team:{rid}", f"goal of {rid} in '{self._team[rid][4]}' "
                            f"ignored: no alignment to convert it yet")
        return rows, victims

    def on_pose(self, msg: PoseWithCovarianceStamped) -> None:
        self._handle_pose(msg)

    def _handle_pose(self, msg: PoseWithCovarianceStamped, force: bool = False) -> None:
        frame = msg.header.frame_id
        if frame and frame != self.map_frame:
            self._warn_once("pose:frame", f"pose in frame '{frame}', expected "
                            f"'{self.map_frame}': dropped")
            return
        p = msg.pose.pose
        pose = np.array([p.position.x, p.position.y, quaternion_to_yaw(p.orientation)])
        t = time_to_sec(msg.header.stamp)
        if t <= 0.0:
            t = self._now()
        if self.lockstep:
            if self._pose_waiting is not None:   # a newer pose: go on with what is there
                waiting, self._pose_waiting = self._pose_waiting, None
                self._handle_pose(waiting, force=True)
            elif not force and self._safety_scan_missing(t):
                self._pose_waiting = msg         # handled when that scan arrives
                self.scan_waits += 1
                return
            if self.ready is not None:
                self.ready.stop()
            if np.all(np.isfinite(pose)):
                self._poses = self._poses[-50:] + [(t, pose.copy())]
            self._release(t)
            usable = [sc for ts, sc in self._scans if ts <= t - self.scan_lag + 1e-9]
            self._scan = usable[-1] if usable else None
        if np.all(np.isfinite(pose)):
            c, s = math.cos(pose[2]), math.sin(pose[2])
            for bx, by, reached in self._pending_victims:
                self.explorer.report_victim((pose[0] + c * bx - s * by,
                                             pose[1] + s * bx + c * by), reached)
            self._pending_victims.clear()
        if self._team:
            fresh = {k: v for k, v in self._team.items()
                     if t - v[3] <= self.explorer.cfg.team_goal_timeout}
            self._team = fresh
            rows, victims = self._team_goals_here()
            self.explorer.set_team_goals(rows, t, victims)
        try:
            dec = self.explorer.step(t, pose, self._scan)
        except (ValueError, IndexError) as exc:  # a defect, not bad input: stop, stay alive
            self._warn_once(f"step:{type(exc).__name__}", f"explorer step failed: {exc}")
            self.cmd_pub.publish(Twist())
            self._ack(msg.header.stamp)
            return
        self.decision = dec
        for w in dec.status.warnings:
            self._warn_once(f"status:{w.split('(')[0]}", w)
        cmd = Twist()
        cmd.linear.x = float(dec.command.v)
        cmd.angular.z = float(dec.command.w)
        self.cmd_pub.publish(cmd)
        self._ack(msg.header.stamp)
        self._publish_status(dec, msg.header.stamp)
        if dec.announce and dec.status.goal is not None:
            self._publish_goal(dec, msg.header.stamp)
        if t - self._last_marker_t >= float(self.params["marker_period"]) or \
                t < self._last_marker_t:
            self._last_marker_t = t
            self._publish_markers(dec, msg.header.stamp)

    # ----- outputs ------------------------------------------------------------------------
    def _ack(self, stamp) -> None:
        """Lockstep: the step stamped `stamp` is fully handled (cmd_vel already sent)."""
        if self.ack_pub is not None:
            ack = StepAck()
            ack.node = self.get_fully_qualified_name()
            ack.step = 0
            ack.stamp = stamp
            self.ack_pub.publish(ack)

    def _publish_status(self, dec: Decision, stamp) -> None:
        s = dec.status
        out = ExplorerStatus()
        out.header.stamp = stamp
        out.header.frame_id = self.map_frame
        out.robot_id = self.robot_id
        out.state = s.state
        out.strategy = s.strategy
        out.p_find = float(s.p_find)
        out.utility = float(s.utility)
        if s.goal is not None:
            out.goal = Point(x=float(s.goal[0]), y=float(s.goal[1]), z=0.0)
        out.frontier_count = int(s.frontier_count)
        out.distance_travelled = float(s.distance_travelled)
        out.using_global_map = bool(s.using_global_map)
        self.status_pub.publish(out)

    def _publish_goal(self, dec: Decision, stamp) -> None:
        gx, gy = dec.status.goal
        goal = PoseStamped()
        goal.header.stamp = stamp
        goal.header.frame_id = self.map_frame
        goal.pose.position.x, goal.pose.position.y = float(gx), float(gy)
        goal.pose.orientation.w = 1.0
        self.goal_pub.publish(goal)
        team = TeamGoal()
        team.header = goal.header
        team.robot_id = self.robot_id
        team.goal = Point(x=float(gx), y=float(gy), z=0.0)
        team.radius = float(self.explorer.cfg.team_goal_radius)
        team.victim = bool(dec.victim_goal)
        self.team_pub.publish(team)

    def _publish_markers(self, dec: Decision, stamp) -> None:
        arr = MarkerArray()
        clear = Marker()
        clear.action = Marker.DELETEALL
        arr.markers.append(clear)
        pts = Marker()
        pts.header.stamp = stamp
        pts.header.frame_id = self.map_frame
        pts.ns, pts.id, pts.type, pts.action = "frontiers", 0, Marker.POINTS, Marker.ADD
        pts.scale.x = pts.scale.y = 0.08
        pts.color.r, pts.color.g, pts.color.b, pts.color.a = 0.1, 0.4, 1.0, 1.0
        pts.pose.orientation.w = 1.0
        for group in dec.frontiers:
            pts.points.extend(Point(x=float(x), y=float(y), z=0.0) for x, y in group)
        arr.markers.append(pts)
        if dec.status.goal is not None:
            g = Marker()
            g.header = pts.header
            g.ns, g.id, g.type, g.action = "goal", 1, Marker.SPHERE, Marker.ADD
            g.pose.position.x, g.pose.position.y = map(float, dec.status.goal)
            g.pose.orientation.w = 1.0
            g.scale.x = g.scale.y = g.scale.z = 0.3
            g.color.r, g.color.a = 1.0, 1.0
            arr.markers.append(g)
        if len(dec.path):
            path = Marker()
            path.header = pts.header
            path.ns, path.id, path.type, path.action = "path", 2, Marker.LINE_STRIP, Marker.ADD
            path.scale.x = 0.04
            path.pose.orientation.w = 1.0
            path.color.g, path.color.a = 0.8, 1.0
            path.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in dec.path]
            arr.markers.append(path)
        self.marker_pub.publish(arr)


def main(args=None) -> int:
    return run_node(ExploreNode, "explore", args)


if __name__ == "__main__":
    sys.exit(main())
