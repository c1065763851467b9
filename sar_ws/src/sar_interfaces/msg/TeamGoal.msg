# A goal announced by one robot to its team mates (carried by the radio relay only across
# live links). header.frame_id is the announcing robot's map frame (e.g. "r1/map"); a receiver
# that does not know how that frame relates to its own ignores the goal.
# With coordination "assignment" a robot also announces every team_announce_period s, so its
# team mates know where it is (their path costs from it) even while its goal stays the same.
std_msgs/Header header
string robot_id
geometry_msgs/Point goal        # (m) in header.frame_id
float32 radius                  # area the robot expects to cover around the goal (m); 0 = no
                                # goal claimed (the message reports position and crowded only)
bool victim                     # the goal is a victim this robot has in sight and is heading for
geometry_msgs/Point position    # (m) the announcing robot's pose estimate in header.frame_id
geometry_msgs/Point crowded     # (m) centre of the last region its percolator found crowded
                                # (P_find below threshold, eq. 4.12), in header.frame_id
float32 crowded_radius          # radius of that region (m); 0 = none remembered
