#!/bin/bash
# usage: ab.sh OUTDIR ROUNDS ; A = /tmp/pg_base (main), B = /tmp/pg_new; alternate base/new
OUT=$1; ROUNDS=${2:-3}
mkdir -p $OUT
cd /work/wt/perfgraph
export SAR_DOMAIN_RANGE=20-39 SAR_TEST_DOMAINS=20-39
pp() { local B=$1/sar_ws/src; echo "$B/sar_bringup:$B/sar_slam:$B/sar_merge:$B/sar_explore:$B/sar_sim:$B/sar_interfaces"; }
for r in $(seq 1 $ROUNDS); do
  for side in base new; do
    P=$(pp /tmp/pg_$side)
    { echo "=== round $r $side $(git -C /tmp/pg_$side log --oneline -1 | cut -c1-60)"; date -u; uptime;
      ./sar exec -- bash -c "PYTHONPATH=$P:\$PYTHONPATH nice -n 5 python -m sar_bringup.cli bench mission --robots 3 --sim-seconds 30 --record --repeat 3"; uptime; } >> $OUT/bench.txt 2>&1
  done
done
