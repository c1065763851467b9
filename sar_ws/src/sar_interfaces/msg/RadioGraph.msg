# The current link graph of the simulated radio channel, published on /sim/radio.
# Only links that are up are listed. With multi-hop relaying, a robot reaches the ground
# station when a path of live links connects them (see `reachable_ground`).
std_msgs/Header header          # frame_id "world"; stamp = sim time
string[] nodes                  # every radio node, "ground" first
sar_interfaces/RadioLink[] links
string[] reachable_ground       # robot ids that currently reach "ground" (directly or by relay)
bool multi_hop                  # whether relaying through other robots is enabled
