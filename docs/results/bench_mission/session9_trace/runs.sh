#!/bin/bash
# runs.sh OUT: the default mission, 40 sim s, base then new, report.json kept
OUT=$1; mkdir -p $OUT
cd /work/wt/perfgraph
pp() { local B=$1/sar_ws/src; echo "$B/sar_bringup:$B/sar_slam:$B/sar_merge:$B/sar_explore:$B/sar_sim:$B/sar_interfaces"; }
for side in base new; do
  P=$(pp /tmp/pg_$side)
  { echo "=== run $side"; uptime; /usr/bin/time -f "wall %e s" ./sar exec -- bash -c "PYTHONPATH=$P:\$PYTHONPATH nice -n 5 python -m sar_bringup.cli run --time-limit 40 --quiet --domain-id 21 --out $OUT/run_$side"; uptime; } >> $OUT/runs.txt 2>&1
done
