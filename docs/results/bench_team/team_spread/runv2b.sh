#!/bin/bash
# issue 17 mate_wake_radius v2, more seeds; one mission at a time, niced. Run as two batches:
# seeds same world 9, 10 / worlds 5, 7 (runv2b.log), then same world 11, 12 / worlds 8
# (runv2c.log).
OUT=/work/wt/team/docs/results/bench_team/team_spread
FR="nice -n 5 /tmp/team17/frun2 python docs/results/bench_team/team_repeats/figure_runs.py"
W='{"mate_wake_radius": 3.0}'
export ROS_DOMAIN_ID=49
for pair in same_world:9 worlds:5 same_world:10 worlds:7 same_world:11 worlds:8 same_world:12; do
  fig=${pair%%:*} seed=${pair##*:}
  $FR fig5_9_$fig $OUT/v2_$fig "$seed" 3 "$W" percolator
done
