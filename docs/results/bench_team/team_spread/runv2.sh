#!/bin/bash
# issue 17 mate_wake_radius v2 (own target exempt, commit 904b67e); one mission at a time, niced
OUT=/work/wt/team/docs/results/bench_team/team_spread
FR="nice -n 5 /tmp/team17/frun2 python docs/results/bench_team/team_repeats/figure_runs.py"
W='{"mate_wake_radius": 3.0}'
B="nice -n 5 /tmp/team17/frun2 python -m sar_bringup.cli bench team --families fetch_office --seeds 1 --robots 3 --strategies percolator --coordination utility_reduction --time-limit 600 --particles 5 --jobs 1"
export ROS_DOMAIN_ID=49
sw=(20 2 3 4 5 6 7 8)
wd=(10 6 15 1 4 2 3)
for i in 0 1 2 3 4 5 6 7; do
  $FR fig5_9_same_world $OUT/v2_same_world ${sw[$i]} 3 "$W" percolator
  [ $i -lt 7 ] && $FR fig5_9_worlds $OUT/v2_worlds ${wd[$i]} 3 "$W" percolator
done
for s in 1 2; do $B --first-seed $s --explore mate_wake_radius=3.0 --out $OUT/v2_fetch_after; done
