# Every robot's current alignment to the global frame, published on /ground/alignments.
std_msgs/Header header
sar_interfaces/MapAlignment[] alignments
uint32 merges_accepted          # merge attempts accepted since start
uint32 merges_rejected          # merge attempts rejected since start
