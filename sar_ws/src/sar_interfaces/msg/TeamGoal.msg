# A goal announced by one robot to its team mates (carried by the radio relay only across
# live links). header.frame_id is the announcing robot's map frame (e.g. "r1/map"); a receiver
# that does not know how that frame relates to its own ignores the goal.
std_msgs/Header header
string robot_id
geometry_msgs/Point goal        # (m) in header.frame_id
float32 radius                  # area the robot expects to cover around the goal (m)
bool victim                     # the goal is a victim this robot has in sight and is heading for
