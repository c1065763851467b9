# Ground-station map merging node (sar_merge/merge_node.py). Every parameter, its unit and
# its effect; `./sar bench merge` measures the merging ones. use_sim_time is set by the
# launcher. Reference: dissertation 4.2 (intensity + area keypoints, RANSAC, eq. 4.49 fusion).
merge:
  ros__parameters:
    # --- robots and topics ---
    robot_ids: ["r1", "r2", "r3"]   # subscribed from the start: /ground/<id>/map
    reference_robot: "r1"           # its map frame is the global frame
    global_frame: "global"          # frame_id of /ground/merged_map and of the alignments
    discover_robots: true           # also subscribe /ground/<id>/map topics found in the graph
    discovery_period: 2.0           # s, wall clock, between graph scans
    merge_period: 5.0               # s of sim time, minimum between merges (only if a map changed)
    lockstep: false                 # true: ack every /clock tick on /sim/step_ack after handling it
    input_lag: 1.0                  # lockstep: maps are merged from the first tick >= their stamp + input_lag (s), independent of delivery timing
    merge_latency: 2.0              # lockstep: a merge started at tick t runs in a worker thread and is published at the first tick >= t + merge_latency (s), so the robots do not wait for it; 0 = within the tick
    remerge_growth: 0.1             # re-estimate a robot's transforms only when its map holds 10 % more known cells than at their last estimate (fusion always uses the newest maps); 0 = on every change
    # --- safety: a faulty or hostile robot must not exhaust the station's memory ---
    max_grid_dim: 4096              # cells per side; larger grids are refused (logged once)
    max_cells: 16000000        # cells; larger grids are refused
    # --- fusion (4.2.4) ---
    fusion_mode: "weighted"         # "weighted": eq. 4.49 alpha/beta; "logodds": sum of log-odds
    robot_noise: [0.0]              # range-noise level per robot (order of robot_ids); gives the
                                    # eq. 4.49 weights by inverse variance; [0.0] = equal weights
    # --- keypoints (4.2.1, 4.2.2) ---
    keypoints: "hybrid"             # "hybrid" (SIFT + connected components), "sift" or "area"
    unknown_as: "free"              # how unknown cells are drawn for SIFT: "free" or "grey" (127)
    area_binarisation: "filled"     # "occupied" (threshold) or "filled" (enclosed not-free blobs)
    sift_ratio: 0.85                # Lowe ratio test, 0..1 (higher keeps more, noisier matches)
    max_work_dim: 256               # cells per side of the coarse copy used for keypoints/RANSAC
    # --- RANSAC (4.2.3) ---
    ransac_iterations: 3000         # two-point hypotheses (eqs. 4.44-4.46) per pair
    inlier_tolerance: 3.0           # cells at working resolution
    # --- verification before accepting ---
    agreement_tolerance: 1.5        # cells: a class within this distance counts as agreeing
    min_overlap_cells: 400          # fewer cells known in both maps = "no overlap"
    min_kappa: 0.8                  # chance-corrected agreement (Cohen kappa) to accept, 0..1
    ambiguity_ratio: 0.5            # reject if a different transform has this share of evidence
    symmetry_step_deg: 30.0         # rotations tried to detect symmetric places (0 = off)
    # --- exhaustive correlation search (extra candidates, verified like RANSAC's) ---
    correlation: true               # hybrid only; missions' SLAM maps need it (keypoints rarely match)
    correlation_step_deg: 3.0       # deg between rotations of B tried
    correlation_max_dim: 128        # cells per side of the grids the search runs on
    seed: 0                         # RANSAC / ICP seed: runs repeat exactly
    # --- stability of published alignments ---
    same_translation: 0.3           # m: a re-estimate this close to the published one is "the same"
    same_rotation: 0.0524           # rad (3 deg): likewise for rotation
    replace_margin: 0.1             # a different transform must be this much more confident
