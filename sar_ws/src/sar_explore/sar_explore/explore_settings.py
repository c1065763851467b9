"""The explore node's parameters (name -> default, description) and how they become the
explorer's settings and its input component; no rclpy. The node declares them, the
experiments' in-process runner layers the same defaults and files."""

from __future__ import annotations

from collections.abc import Callable

from sar_explore.explore_inputs import ExploreInputs
from sar_explore.explorer import ExplorerConfig
from sar_explore.path_cost import CostConfig
from sar_explore.path_follower import FollowerConfig
from sar_explore.percolator import PercolatorConfig
from sar_explore.utility import UtilityWeights

# name -> (default, description). Negative values mean "derive" where stated.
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
    "partition_by": ("goal", "utility_reduction: the Voronoi split's sites, 'goal' (team mates' "
                             "announced goals, straight line) or 'position' (team mates' "
                             "announced positions, path cost)"),
    "stand_down_timeout": (60.0, "while a team mate heads for a victim it sees, stop for up "
                                 "to this long, then explore on (s); 0 = never stand down"),
    "percolator_window": (5.0, "dt of eq. 4.12 (s)"),
    "sensing_range": (6.0, "S_max of eq. 4.12 (m), the laser's maximum range"),
    "percolator_threshold": (-1.0, "P_find threshold; negative = p_c of percolation_lattice"),
    "percolation_lattice": ("site8", "'site8' (p_c = 0.407254, free cells connected through "
                            "corners) or 'site4' (p_c = 0.592746, eq. 4.4's 2-D site value)"),
    "band_unknown": ("exclude", "A_obstacle of eq. 4.12: 'exclude' (free share of the observed "
                     "band cells), 'prior' (the dissertation's: summed occupancy probability "
                     "of the whole band, unknown cells at the prior 0.5), 'obstacle' or "
                     "'free'"),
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
    "progress_region_radius": (0.0, "a goal set this close to the current one inherits its "
                               "progress clock; 0 = a clock per goal cell (m)"),
    "blacklist_radius": (0.5, "blacklisted goals block candidates within this (m)"),
    "blacklist_timeout": (60.0, "how long a goal stays blacklisted (s)"),
    "blacklist_growth": (1.0, "a spot blacklisted again stays blacklisted this many times as "
                              "long as the last time (>= 1; 1 = always blacklist_timeout)"),
    "max_recoveries": (2, "follower recoveries on one goal before it is blacklisted"),
    "blocked_passage_memory": (0.0, "a second follower recovery where one began before "
                                      "keeps plans off the spot ahead of the robot for this "
                                      "long (s); 0 = off"),
    "narrow_fallback": (True, "with no reachable frontier, retry without the inflation margin "
                        "before reporting 'explored'"),
    "victim_approach_distance": (0.6, "drive straight at a victim within this (m)"),
    "victim_progress_timeout": (40.0, "a victim approach that has not come progress_min "
                                      "nearer within this sets the victim aside for "
                                      "victim_retry_after and explores (s); 0 = never"),
    "victim_retry_after": (60.0, "how long a victim is set aside before the approach is "
                                 "tried again (s)"),
    "search_range": (3.0, "victim sensor range: the edges of what it has covered from this "
                          "close are goal candidates too, uncovered free cells add "
                          "search_weight bits to U_I; 0 = plain occupancy frontiers (m)"),
    "search_team_map": (False, "free cells known only from team mates' maps count as not "
                               "covered by the victim sensor too"),
    "team_search": (False, "cells team mates' victim sensors covered (estimated from their "
                           "announced positions, in line of sight on the map) count as "
                           "searched; goals are then announced every team_announce_period"),
    "share_dead_ends": (False, "a spot a team mate stood at (within goal_keep_radius of its "
                               "claim) and left is blacklisted here as if reached here"),
    "mate_wake_radius": (3.0, "frontiers within this of where a team mate has driven (its "
                              "announced positions) count as covered by it, linearly less "
                              "with distance; goals are then announced every "
                              "team_announce_period; 0 = off (m)"),
    "observable_gain": (False, "U_I counts only unknown cells reachable through unknown "
                               "cells from known-free ones (not those behind mapped walls)"),
    "pocket_gain": (False, "U_I of a frontier cell is at most the size of the unknown region "
                           "it opens onto (an enclosed pocket gives no more bits than its "
                           "cells)"),
    "search_weight": (0.3, "U_I of a free cell the victim sensor has not covered, with "
                           "search_range > 0 (bits; an unknown cell counts 1)"),
    "trail_traversable": (True, "cells the robot's centre has passed through stay traversable "
                          "for the planner even where the inflation closes them"),
    "global_map_timeout": (30.0, "a merged map older than this is ignored (s)"),
    "free_below": (25, "occupancy below which a cell is free (0..100)"),
    "occupied_from": (65, "occupancy from which a cell is occupied (0..100)"),
    "marker_period": (1.0, "publish explore/frontiers at most this often (s)"),
    "status_period": (1.0, "publish explore/status when its content (but the distance "
                           "travelled) changes and at least this often (s); 0 = every step"),
    "coordination": ("utility_reduction", "how the team divides the work: 'assignment' (greedy "
                     "assignment of frontiers over path costs from team mates' announced "
                     "positions, Burgard et al. 2005) or 'utility_reduction' (the "
                     "dissertation's reduction near team mates' goals, the earlier behaviour)"),
    "contact_age": (10.0, "assignment: team mates heard within this are agents of the "
                          "assignment; older ones count by their last claim (s)"),
    "claim_memory": (120.0, "assignment: claims older than contact_age fade linearly to 0 at "
                            "this age (s)"),
    "team_announce_period": (2.0, "assignment or team_search: announce the goal (or the "
                                  "position) at least this often (s)"),
    "share_crowded": (True, "frontiers in regions team mates' percolators found crowded get "
                            "crowded_gain_factor too"),
    "leave_own_side": (False, "while leaving a crowded region (U_I alone), skip frontiers a "
                              "team mate covers (near its goal, on its side, assigned to it) "
                              "when any other remains"),
    "leave_score": ("gain", "while leaving a crowded region, score the frontiers at least "
                            "leave_min_distance away by 'gain' (U_I alone, ignoring the cost: "
                            "section 4.1.2) or 'utility' (U_I - U_C, eq. 4.8)"),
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
        progress_region_radius=float(p["progress_region_radius"]),
        blacklist_radius=float(p["blacklist_radius"]),
        blacklist_timeout=float(p["blacklist_timeout"]),
        blacklist_growth=float(p["blacklist_growth"]),
        max_recoveries=int(p["max_recoveries"]), narrow_fallback=bool(p["narrow_fallback"]),
        blocked_passage_memory=float(p["blocked_passage_memory"]),
        leave_hysteresis=float(p["leave_hysteresis"]),
        leave_min_distance=float(p["leave_min_distance"]),
        crowded_radius=(float(p["crowded_radius"]) if float(p["crowded_radius"]) >= 0
                        else float("nan")),
        crowded_memory=float(p["crowded_memory"]),
        crowded_gain_factor=float(p["crowded_gain_factor"]),
        use_cluster_estimate=bool(p["use_cluster_estimate"]),
        cluster_radius=float(p["cluster_radius"]), cluster_weight=float(p["cluster_weight"]),
        victim_approach_distance=float(p["victim_approach_distance"]),
        victim_progress_timeout=float(p["victim_progress_timeout"]),
        victim_retry_after=float(p["victim_retry_after"]),
        search_range=float(p["search_range"]), search_weight=float(p["search_weight"]),
        search_team_map=bool(p["search_team_map"]), team_search=bool(p["team_search"]),
        share_dead_ends=bool(p["share_dead_ends"]),
        observable_gain=bool(p["observable_gain"]),
        pocket_gain=bool(p["pocket_gain"]),
        mate_wake_radius=float(p["mate_wake_radius"]),
        trail_traversable=bool(p["trail_traversable"]),
        percolator_period=float(p["percolator_period"]),
        global_map_timeout=float(p["global_map_timeout"]),
        team_goal_timeout=float(p["team_goal_timeout"]),
        stand_down_timeout=float(p["stand_down_timeout"]),
        team_partition=bool(p["team_partition"]), partition_share=float(p["partition_share"]),
        partition_by=str(p["partition_by"]),
        free_below=int(p["free_below"]), occupied_from=int(p["occupied_from"]),
        coordination=str(p["coordination"]), contact_age=float(p["contact_age"]),
        claim_memory=float(p["claim_memory"]),
        team_announce_period=float(p["team_announce_period"]),
        share_crowded=bool(p["share_crowded"]),
        leave_own_side=bool(p["leave_own_side"]), leave_score=str(p["leave_score"]))


def inputs_from_parameters(p: dict, namespace: str = "",
                           warn: Callable[[str], None] | None = None,
                           info: Callable[[str], None] | None = None) -> ExploreInputs:
    """The explorer with the node's input rules, from the node's parameter values.

    Raises:
        ValueError: a value is out of range.
    """
    robot_id = p["robot_id"] or namespace.strip("/") or "r1"
    extra = {k: f for k, f in (("warn", warn), ("info", info)) if f is not None}
    return ExploreInputs(config_from_parameters(p), robot_id,
                         p["map_frame"] or f"{robot_id}/map", bool(p["lockstep"]),
                         input_lag=float(p["input_lag"]),
                         local_input_lag=float(p["local_input_lag"]),
                         scan_lag=float(p["scan_lag"]),
                         late_input_period=float(p["late_input_period"]),
                         marker_period=float(p["marker_period"]),
                         status_period=float(p["status_period"]), **extra)

