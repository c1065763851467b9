image: mission_ground_w14_s3_r2.png
mode: trinary
resolution: 0.05000000074505806
origin:
- -3.2
- -6.4
- 0.0
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
