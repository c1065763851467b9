# Parameters of the simulator node (sar_sim/sim_node.py), ROS 2 parameter-file layout.
# The launcher sets use_sim_time and the scenario; the sim itself runs on wall timers and is
# the graph's clock source.
sim:
  ros__parameters:
    scenario: ""                 # scenario YAML (world map, robots, victims, radio, seed)
    lockstep: true               # advance only when every consumer acked the last step
    real_time_factor: 1.0        # free-running pace (sim s per wall s); 0 = as fast as possible
    step_dt: 0.1                 # s; stamps are exact multiples (integer ns)
    # lockstep_consumers: ["/r1/slam", "/r1/explore", "/merge"]  # set by the launcher;
    #   left out here because rcl cannot type an empty list (default: none)
    # lockstep_radio_consumers: ["/radio_relay"]  # set by the launcher: ack only the steps
    #   that carry a /sim/radio graph (the relay acks the graphs it routes by)
    lockstep_timeout: 5.0        # wall s per step before advancing without the missing ones
    startup_timeout: 30.0        # wall s to wait for consumers to be discovered
    require_ready: false         # lockstep: also wait for a "ready" ack (stamp 0) from each consumer before step 1
    command_settle: 0.0          # wall s between the last ack and the step; 0 = at once (a step waits for the acked robots' cmd_vel anyway)
    cmd_timeout: 1.0             # sim s without cmd_vel after which a robot is stopped; 0 = never
    publish_ground_truth: true   # /rK/ground_truth (evaluation only)
    robots_block_lasers: true    # other robots appear in scans as discs
    radio_period: 0.5            # sim s between /sim/radio graphs (links re-evaluated twice a second)
    status_period: 1.0           # sim s between /sim/status diagnostics
    seed: -1                     # -1 = the scenario's seed
    max_steps: 0                 # 0 = no limit
