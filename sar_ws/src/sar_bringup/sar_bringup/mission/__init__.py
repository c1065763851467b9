"""Running a mission as a ROS graph: `./sar run`, the launcher, the node graph, the live
view, the report and the mission figures measured against ground truth."""
