# A victim seen by one robot's victim sensor (line of sight, within detection range).
# header.frame_id is the detecting robot's body frame, e.g. "r1/base_link";
# header.stamp is the sim time of the detection.
std_msgs/Header header
string robot_id                 # detecting robot, e.g. "r1"
string victim_id                # stable id of the victim within the scenario
geometry_msgs/Point position    # victim position in header.frame_id (m, REP 103: x forward, y left)
float32 range                   # distance from the body origin (m)
float32 bearing                 # angle from the body x axis, counter-clockwise positive (rad)
bool reached                    # true once the robot is within the "reached" distance
