#!/bin/bash
# trace_ab.sh OUT ROUNDS: alternate base/new one 30 s traced mission each
OUT=$1; ROUNDS=${2:-2}; mkdir -p $OUT
cd /work/wt/perfgraph
export SAR_DOMAIN_RANGE=20-39
pp() { local B=$1/sar_ws/src; echo "$B/sar_bringup:$B/sar_slam:$B/sar_merge:$B/sar_explore:$B/sar_sim:$B/sar_interfaces"; }
for r in $(seq 1 $ROUNDS); do for side in base new; do
  d=$OUT/${side}_$r; mkdir -p $d; P=$(pp /tmp/pg_$side)
  { echo "=== $side $r"; uptime; SAR_TRACE_DIR=$d ./sar exec -- bash -c "PYTHONPATH=$P:\$PYTHONPATH nice -n 5 python -m sar_bringup.cli bench mission --robots 3 --sim-seconds 30 --record" | grep -E "real-time|CPU s per"; uptime; } >> $OUT/log.txt 2>&1
done; done
