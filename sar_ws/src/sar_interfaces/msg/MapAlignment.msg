# The rigid transform from one robot's map frame into the ground station's global frame,
# as estimated by map merging. A point p in source_frame maps to
#   p_global = R(theta) * p + (x, y).
std_msgs/Header header          # frame_id = target_frame; stamp = sim time of the estimate
string robot_id                 # e.g. "r2"
string source_frame             # e.g. "r2/map"
string target_frame             # "global"
float64 x                       # translation (m)
float64 y                       # translation (m)
float64 theta                   # rotation (rad, counter-clockwise)
float32 confidence              # 0..1, from the map-agreement verification score
uint32 inlier_count             # RANSAC inliers supporting the transform
string method                   # "sift", "area", "hybrid", "reference" (the reference robot) or "chain"
bool accepted                   # false: rejected, the transform must not be used
string reason                   # why it was rejected, empty when accepted
