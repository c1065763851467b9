#!/bin/bash
# issue 17 mate_wake_radius: paired runs, one mission at a time, niced
OUT=/work/wt/team/docs/results/bench_team/team_spread
FR="nice -n 5 /tmp/team17/frun python docs/results/bench_team/team_repeats/figure_runs.py"
W='{"mate_wake_radius": 3.0}'
B="nice -n 5 /tmp/team17/frun python -m sar_bringup.cli bench team --families willow_garage --seeds 1 --robots 3 --strategies percolator --coordination utility_reduction --time-limit 600 --particles 5 --jobs 1"
export ROS_DOMAIN_ID=46
sw=(20 2 3 4 5 6 7 8 9 10 11 12)
wd=(10 6 15 1 2 3 4 5 7 8 9 11)
for i in 0 1 2 3 4 5 6 7 8 9 10 11; do
  $FR fig5_9_same_world $OUT/same_world ${sw[$i]} 3 "$W" percolator
  $FR fig5_9_worlds $OUT/worlds ${wd[$i]} 3 "$W" percolator
  if [ $i -lt 8 ]; then
    s=$((i+1))
    $B --first-seed $s --out $OUT/willow_before
    $B --first-seed $s --explore mate_wake_radius=3.0 --out $OUT/willow_after
  fi
done
