# sar_explore ExploreNode parameters (one robot; the launcher rewrites the root key per
# namespace, e.g. /r2/explore). Every value here equals the node's declared default;
# descriptions (with units) are the ParameterDescriptor texts (`ros2 param describe`).
# Equations refer to the dissertation, section 4.1. The P_find threshold default (-1)
# means p_c of the lattice: 0.407254 for free cells connected through corners (the
# planner's 8-neighbour moves), 0.592746 for 4-neighbour site percolation (eq. 4.4's
# 0.59): the share of free sites above which a spanning free cluster exists
# (Newman & Ziff 2000).
explore:
  ros__parameters:
    # robot id (e.g. 'r1'); empty = the node's namespace
    robot_id: ""
    # this robot's map frame; empty = '<robot_id>/map'
    map_frame: ""
    # publish a StepAck on /sim/step_ack after each cmd_vel (lockstep sim)
    lockstep: false
    # lockstep: the robot's own map and victim detections stamped t are used from the first pose >= t + local_input_lag (s)
    local_input_lag: 0.3
    # lockstep: merged maps, team goals and alignments (over the radio relay, which may hold a message until the next link graph: keep above the sim's radio_period) stamped t are used from the first pose >= t + input_lag (s)
    input_lag: 1.0
    # lockstep: an input that arrives after the pose due to use it (latched state the relay hands over when a link comes back) is used input_lag after the next multiple of this (s; the simulator's radio_period)
    late_input_period: 0.5
    # lockstep: the safety check uses the newest scan stamped <= pose stamp - scan_lag (s)
    scan_lag: 0.1
    # 'percolator' (dissertation 4.1, default), 'nearest_frontier' (its baseline) or 'utility' (eq. 4.8 without the percolator)
    strategy: "percolator"
    # U_C: 'wavefront' (path cost on the inflated grid, m) or 'manhattan' (eq. 4.11, m)
    cost_model: "wavefront"
    # robot footprint radius (m)
    robot_radius: 0.2
    # clearance added to the radius for the lethal zone (m)
    inflation_margin: 0.05
    # extra cost factor of passages wider than the robot but narrower than robot_radius + inflation_margin (0 = lethal).
    # sar_sim's generator guarantees the victim only a route for the bare radius and mapped obstacles come out a cell
    # thicker, so the way on often leads through such a gap (sim loop, seed 2: the victim's side of the map was cut off)
    narrow_cost: 5.0
    # planning through unknown cells: 'lethal', 'free' or 'cost'
    unknown_mode: "lethal"
    # cost multiplier per metre of unknown cells in 'cost' mode
    unknown_cost_factor: 2.0
    # obstacle distance below which path cost rises (m)
    clearance_radius: 0.6
    # extra cost factor at the lethal edge, linear to 0 at clearance_radius
    clearance_weight: 4.0
    # half side of the square region R of eq. 4.9 (m)
    region_radius: 1.0
    # frontier groups spanning less are dropped (m); negative = 2 x (robot_radius + inflation_margin)
    min_frontier_extent: -1.0
    # weight of U_I (eq. 4.8)
    info_weight: 1.0
    # weight of U_C (bits per metre, eq. 4.8)
    cost_weight: 10.0
    # share of U_I removed at a team mate's goal (0..1)
    team_reduction: 0.9
    # radius announced around this robot's goal (m)
    team_goal_radius: 3.0
    # team mates' goals older than this are forgotten (s)
    team_goal_timeout: 30.0
    # frontiers nearer to a team mate's goal than to this robot count as covered by it to partition_share (Voronoi split)
    team_partition: true
    # coverage share (0..1) of frontiers on a team mate's side
    partition_share: 0.5
    # utility_reduction: the Voronoi split's sites, 'goal' (team mates' announced goals, straight line) or 'position' (team mates' announced positions, path cost)
    partition_by: "goal"
    # while a team mate heads for a victim it sees, stop for up to this long, then explore on (s); 0 = never stand down
    stand_down_timeout: 60.0
    # dt of eq. 4.12 (s)
    percolator_window: 5.0
    # S_max of eq. 4.12 (m), the laser's maximum range
    sensing_range: 6.0
    # P_find threshold; negative = p_c of percolation_lattice
    percolator_threshold: -1.0
    # 'site8' (p_c = 0.407254, free cells connected through corners) or 'site4' (p_c = 0.592746, eq. 4.4's 2-D site value)
    percolation_lattice: "site8"
    # A_obstacle of eq. 4.12: 'exclude' (free share of the observed band cells), 'prior' (the dissertation's: summed
    # occupancy probability of the whole band, unknown cells at the prior 0.5), 'obstacle' or 'free'.
    # Measured along closed-loop 15 m missions (docs/results/bench_team/pfind_fix): the band's true free share is
    # 0.33-0.60 at densities 0.5-0.7; 'exclude' reads 0.81-0.86 there (never under p_c: the percolator explores as
    # 'utility'), 'prior' 0.60-0.66 (under 0.593 in 21-47 % of the evaluations at 0.7, 0-13 % at 0.5, 0-1 % at 0.3).
    # 'prior' with percolation_lattice 'site4' is eqs. 4.12 and 4.4 as written; its leaving measured slower there.
    band_unknown: "exclude"
    # P_find is undefined below this travel in the window (m)
    percolator_min_travel: 0.3
    # re-evaluate P_find at most this often (s)
    percolator_period: 0.5
    # P_find must exceed threshold + this to stop leaving
    leave_hysteresis: 0.05
    # while leaving, prefer frontiers at least this far (m)
    leave_min_distance: 3.0
    # radius of the region remembered as crowded where the percolator fired (m); negative = sensing_range
    crowded_radius: -1.0
    # how long a crowded region is remembered (s)
    crowded_memory: 120.0
    # U_I multiplier for frontiers inside a crowded region (0..1)
    crowded_gain_factor: 0.25
    # scale U_I by the percolation-cluster estimate
    use_cluster_estimate: false
    # neighbourhood half side for the cluster estimate (m)
    cluster_radius: 1.5
    # weight w of the cluster factor (1 - w + w P), 0..1
    cluster_weight: 0.5
    # forward speed limit (m/s)
    v_max: 0.5
    # turn rate limit (rad/s)
    w_max: 1.5
    # linear acceleration limit (m/s^2)
    a_max: 1.0
    # angular acceleration limit (rad/s^2)
    alpha_max: 3.0
    # pure-pursuit look-ahead distance (m)
    lookahead: 0.6
    # a frontier goal counts as reached within this (m)
    goal_tolerance: 0.3
    # a frontier cell is reachable if a reachable cell lies this close (m)
    frontier_reach: 0.5
    # look-ahead shrinks to the nearest scan return, not below this (m)
    min_lookahead: 0.25
    # gap kept between footprint and obstacles in the latest scan, ahead and along the predicted arc (m)
    safety_distance: 0.05
    # on a path through the planner's narrow cells (between the bare radius and radius + margin), where the arc is not clear by safety_distance, creep on at squeeze_speed if the footprint stays this clear (m); >= safety_distance disables it
    squeeze_distance: 0.02
    # creep speed while squeezing through a tight passage (m/s)
    squeeze_speed: 0.08
    # blocked by the safety stop this long triggers recovery (s)
    blocked_timeout: 1.5
    # no path progress for this long triggers recovery (s)
    stuck_timeout: 5.0
    # recovery: back-off duration (s)
    backoff_time: 1.0
    # recovery: back-off speed (m/s)
    backoff_speed: 0.15
    # re-plan and re-evaluate goals at least this often (s)
    replan_period: 2.0
    # with no goal, look for one at most this often (s); a new map triggers it at once
    idle_replan_period: 0.5
    # a new frontier must beat the current goal by this (bits)
    switch_margin: 50.0
    # frontier cells this close to the goal are the same target (m)
    goal_keep_radius: 1.5
    # a goal with U_I below this is used up (bits)
    min_goal_gain: 5.0
    # goal blacklisted if its path cost has not dropped by progress_min within this (s)
    progress_timeout: 15.0
    # least path-cost drop counted as progress (m)
    progress_min: 0.3
    # a goal set this close to the current one inherits its progress clock; 0 = a clock per goal cell (m)
    progress_region_radius: 0.0
    # blacklisted goals block candidates within this (m)
    blacklist_radius: 0.5
    # how long a goal stays blacklisted (s)
    blacklist_timeout: 60.0
    # a spot blacklisted again stays blacklisted this many times as long as the last time (>= 1; 1 = always blacklist_timeout)
    blacklist_growth: 1.0
    # follower recoveries on one goal before it is blacklisted
    max_recoveries: 2
    # a second follower recovery where one began before keeps plans off the spot ahead of the robot for this long (s); 0 = off
    blocked_passage_memory: 0.0
    # with no reachable frontier, retry without the inflation margin before reporting 'explored'
    narrow_fallback: true
    # drive straight at a victim within this (m)
    victim_approach_distance: 0.6
    # a victim approach that has not come progress_min nearer within this sets the victim aside for victim_retry_after and explores (s); 0 = never
    victim_progress_timeout: 40.0
    # how long a victim is set aside before the approach is tried again (s)
    victim_retry_after: 60.0
    # victim sensor range: the edges of what it has covered from this close are goal candidates too, uncovered free cells add search_weight bits to U_I; 0 = plain occupancy frontiers (m)
    search_range: 3.0
    # cells team mates' victim sensors covered (estimated from their announced positions, in line of sight on the map) count as searched; goals are then announced every team_announce_period
    team_search: false
    # a spot a team mate stood at (within goal_keep_radius of its claim) and left is blacklisted here as if reached here
    share_dead_ends: false
    # frontiers within this of where a team mate has driven (its announced positions) count as covered by it, linearly less with distance; goals are then announced every team_announce_period; 0 = off (m)
    mate_wake_radius: 3.0
    # U_I counts only unknown cells reachable through unknown cells from known-free ones (not those behind mapped walls)
    observable_gain: false
    # U_I of a frontier cell is at most the size of the unknown region it opens onto (an enclosed pocket gives no more bits than its cells)
    pocket_gain: false
    # U_I of a free cell the victim sensor has not covered, with search_range > 0 (bits; an unknown cell counts 1)
    search_weight: 0.3
    # free cells known only from team mates' maps count as not covered by the victim sensor too
    search_team_map: false
    # cells the robot's centre has passed through stay traversable for the planner even where the inflation closes them
    # (a robot that slipped through a gap just wider than itself is not walled in by the inflation afterwards)
    trail_traversable: true
    # a merged map older than this is ignored (s)
    global_map_timeout: 30.0
    # occupancy below which a cell is free (0..100)
    free_below: 25
    # occupancy from which a cell is occupied (0..100)
    occupied_from: 65
    # publish explore/frontiers at most this often (s)
    marker_period: 1.0
    # publish explore/status when its content (but the distance travelled) changes and at least this often (s); 0 = every step
    status_period: 1.0
    # how the team divides the work: 'assignment' (greedy assignment of frontiers over path costs from team mates' announced positions, Burgard et al. 2005) or 'utility_reduction' (the dissertation's reduction near team mates' goals, the earlier behaviour)
    coordination: "utility_reduction"
    # assignment: team mates heard within this are agents of the assignment; older ones count by their last claim (s)
    contact_age: 10.0
    # assignment: claims older than contact_age fade linearly to 0 at this age (s)
    claim_memory: 120.0
    # assignment or team_search: announce the goal (or the position) at least this often (s)
    team_announce_period: 2.0
    # frontiers in regions team mates' percolators found crowded get crowded_gain_factor too
    share_crowded: true
    # while leaving a crowded region (U_I alone), skip frontiers a team mate covers (near its goal, on its side, assigned to it) when any other remains
    leave_own_side: false
    # while leaving a crowded region, score the frontiers at least leave_min_distance away by 'gain' (U_I alone, ignoring the cost: section 4.1.2) or 'utility' (U_I - U_C, eq. 4.8)
    leave_score: "gain"
