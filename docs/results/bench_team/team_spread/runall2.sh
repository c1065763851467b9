#!/bin/bash
# issue 17 mate_wake_radius, part 2 (fetch_office replaces willow_garage, whose 25 m
# missions end in 16-28 s before any wake matters); one mission at a time, niced
OUT=/work/wt/team/docs/results/bench_team/team_spread
FR="nice -n 5 /tmp/team17/frun python docs/results/bench_team/team_repeats/figure_runs.py"
W='{"mate_wake_radius": 3.0}'
B="nice -n 5 /tmp/team17/frun python -m sar_bringup.cli bench team --families fetch_office --seeds 1 --robots 3 --strategies percolator --coordination utility_reduction --time-limit 600 --particles 5 --jobs 1"
export ROS_DOMAIN_ID=46
while kill -0 30978 2>/dev/null; do sleep 5; done
sw=(5 6 7 8 9 10 11 12)
wd=(1 2 3 4 5 7 8 9)
for i in 0 1 2 3 4 5 6 7; do
  s=$((i+1))
  $B --first-seed $s --out $OUT/fetch_before
  $B --first-seed $s --explore mate_wake_radius=3.0 --out $OUT/fetch_after
  $FR fig5_9_same_world $OUT/same_world ${sw[$i]} 3 "$W" percolator
  $FR fig5_9_worlds $OUT/worlds ${wd[$i]} 3 "$W" percolator
done
