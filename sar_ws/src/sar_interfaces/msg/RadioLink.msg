# One direct radio link between two radio nodes ("ground" or a robot id such as "r1").
string a
string b
float32 distance                # straight-line distance between the two nodes (m)
float32 quality                 # 0 (no link) .. 1 (perfect); delivery probability before loss
float32 attenuation_db          # attenuation through occupied cells along the line of sight (dB)
