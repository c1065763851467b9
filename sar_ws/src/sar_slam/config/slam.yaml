# sar_slam: parameters of the per-robot SLAM node (sar_slam/slam_node.py, node name 'slam',
# one per robot namespace rK). One file serves every robot: the root key matches any namespace.
# use_sim_time is set by the launcher. All parameters are read once at start-up (read-only).
# Method: dissertation algorithm 3.2.1 (eqs. 3.1, 3.4-3.6, 3.14, 3.15, algorithm 3.3.1) with
# GMapping's scan-matching proposal and adaptive resampling (Grisetti et al. 2007).
/**/slam:
  ros__parameters:
    # number of particles N (>= 1)
    particles: 30
    # 'scan_match' (GMapping improved proposal) or 'odometry' (dissertation algorithm 3.2.1, motion model only)
    proposal: "scan_match"
    # odometry noise: rotation from rotation (algorithm 3.3.1, >= 0)
    alpha1: 0.05
    # odometry noise: rotation from translation (>= 0)
    alpha2: 0.01
    # odometry noise: translation from translation (>= 0)
    alpha3: 0.05
    # odometry noise: translation from rotation (>= 0)
    alpha4: 0.01
    # map cell size (m, > 0)
    resolution: 0.05
    # cells per side of a copy-on-write map tile (>= 4)
    tile_size: 64
    # laser pose in the body frame [x (m), y (m), yaw (rad)]
    laser_pose: [0.0, 0.0, 0.0]
    # returns beyond this range (m) only carve free space
    max_range_used: 5.9
    # filter update after this translation since the last one (m)
    linear_update: 0.5
    # filter update after this rotation since the last one (rad)
    angular_update: 0.3
    # filter update after this many s without one (<= 0: never)
    temporal_update: 3.0
    # resample when N_eff < threshold * N (0..1)
    resample_threshold: 0.5
    # exponent on the scan likelihood in the weights (> 0)
    likelihood_gain: 0.1
    # likelihood field: end-point error std (m)
    sigma_hit: 0.05
    # likelihood field: weight of the hit Gaussian
    z_hit: 0.95
    # likelihood field: weight of random returns
    z_rand: 0.05
    # likelihood field: distance cap (m)
    max_dist: 0.5
    # inverse sensor model P_free (eq. 3.15, < 0.5)
    p_free: 0.4
    # inverse sensor model P_occ (eq. 3.15, > 0.5)
    p_occ: 0.75
    # no-return beams carve free space up to max_range_used (false: eq. 3.15 prior for max-range readings)
    clear_no_return: true
    # scan matcher initial translation step (m)
    match_linear_step: 0.05
    # scan matcher initial rotation step (rad)
    match_angular_step: 0.05
    # scan matcher hill-climbing iterations
    match_iterations: 14
    # end points used for matching and weighting
    match_max_beams: 180
    # std of the proposal Gaussian around the match (m)
    proposal_sigma_xy: 0.005
    # std of the proposal Gaussian around the match (rad)
    proposal_sigma_theta: 0.002
    # mean per-beam log-likelihood gain needed to trust a match
    min_match_score: 1.0
    # odometry moving more than this between scans is ignored (m)
    max_odom_jump: 1.0
    # detect poor updates (warn_poor_update) and act on them (wide search, recovery_particles); ./sar slam turns it on
    recovery: false
    # particles after a poor update (0 = 2 x particles)
    recovery_particles: 0
    # updates a recovery lasts after the last poor one (>= 0)
    recovery_updates: 10
    # an update is poor when fewer particles than this fraction match (0..1)
    poor_match_fraction: 0.5
    # ... or when N_eff < this fraction of N (0..1)
    collapse_fraction: 0.05
    # ... or when the best match's per-beam gain < this ratio of the median of the last 20 good updates
    poor_gain_ratio: 0.75
    # failed matches are retried with initial steps this many times larger (0: no retry)
    wide_search: 4.0
    # seed of the filter's random generator (>= 0)
    seed: 0
    # reliable scan/odom QoS and a StepAck after every handled scan
    lockstep: false
    # begin at the odometry pose of the first scan (a restarted node keeps the map frame)
    start_at_odometry: true
    # minimum scan-time interval between map publications (s)
    map_publish_period: 1.0
    # odometry kept for interpolation (s)
    odom_buffer: 5.0
    # how long (s, scan time) a scan may wait for odometry at its stamp
    max_odom_wait: 0.3
