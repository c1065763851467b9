#!/bin/bash
# issue 17 mate_wake_radius v2, more seeds; one mission at a time, niced
OUT=/work/wt/team/docs/results/bench_team/team_spread
FR="nice -n 5 /tmp/team17/frun2 python docs/results/bench_team/team_repeats/figure_runs.py"
W='{"mate_wake_radius": 3.0}'
export ROS_DOMAIN_ID=49
$FR fig5_9_same_world $OUT/v2_same_world 11 3 "$W" percolator
$FR fig5_9_worlds $OUT/v2_worlds 8 3 "$W" percolator
$FR fig5_9_same_world $OUT/v2_same_world 12 3 "$W" percolator
