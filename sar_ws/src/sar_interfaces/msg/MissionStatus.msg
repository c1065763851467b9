# Mission progress as judged by the mission monitor (against ground truth).
std_msgs/Header header
string state                    # "running", "success", "timeout", "aborted"
float64 elapsed                 # sim time since the mission started (s)
float64 time_limit              # (s)
string[] victims_found          # victim ids detected by any robot
string reached_by               # robot that reached a victim first, empty if none
float32 coverage                # share of the world's free area seen by any robot, 0..1
float32 redundant_coverage      # share of the covered free area seen by more than one robot, 0..1
float32 total_path_length       # summed over robots (m)
uint32 collisions
uint32 merges_accepted
uint32 merges_rejected
