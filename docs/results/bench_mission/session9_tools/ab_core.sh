#!/bin/bash
# A/B of the in-process runner, 3 pairs alternated: before = BEFORE_DIR (a folder holding
# sar_sim/, sar_common/ and sar_slam/: this tree's packages with session 9's five changed files
# -- raycast.py, simulator.py, motion.py, scan_matcher.py, particle_filter.py -- at e685fab),
# after = this tree's build. usage: ab_core.sh BEFORE_DIR > ab_core.txt; then
# ./sar exec -- python summ_core.py ab_core.txt
here=$(dirname "$0")
for r in 1 2 3; do
  if [ $((r % 2)) -eq 1 ]; then order="before after"; else order="after before"; fi
  for w in $order; do
    if [ $w = before ]; then dir=$1; else dir=after; fi
    echo "== $w run $r $(uptime)"
    nice -n 5 ./sar exec -- python "$here/run_core.py" "$dir" --robots 3 --repeat 1 --breakdown 2>&1
  done
done
