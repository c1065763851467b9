# State of one robot's explorer, published on rK/explore/status.
std_msgs/Header header          # frame_id = the frame the goal is given in (e.g. "r1/map")
string robot_id
string state                    # "idle", "exploring", "leaving" (percolator triggered),
                                # "to_victim", "victim_reached", "explored", "recovering",
                                # "standby" (a team mate is heading for a victim it sees)
string strategy                 # "percolator", "nearest_frontier" or "utility"
float32 p_find                  # eq. 4.12, 0..1 (NaN before the first window is full)
float32 utility                 # utility of the chosen frontier (eq. 4.8, bits minus cost)
geometry_msgs/Point goal        # current goal in header.frame_id (m)
uint32 frontier_count           # frontier groups after the width filter
float32 distance_travelled      # path length driven so far, from the pose estimate (m)
bool using_global_map           # true when deciding on the merged map from the ground station
uint32 leave_events             # times the percolator's P_find fell below its threshold so far
uint32 late_inputs              # lockstep inputs that arrived after the pose due to use them
                                # so far: relayed state handed over when a link came back
                                # (used at its hand-over step) and late own maps / victims
uint32 late_local_inputs        # of them, own maps and victims: used at the next pose, so the
                                # run may not repeat (0 while delivery keeps within the lags)
uint32 stale_maps               # maps ignored as re-delivered or overtaken by a newer one so far
