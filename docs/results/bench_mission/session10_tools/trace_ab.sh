#!/bin/bash
# trace_ab.sh OUT ROUNDS SIMSEC: alternate base/new, one traced bench mission each
OUT=$1; ROUNDS=${2:-2}; SIMS=${3:-30}; mkdir -p $OUT
cd /work/wt/perf
export SAR_DOMAIN_RANGE=30-39
pp() { local B=$1/sar_ws/src; echo "$(dirname $0):$B/sar_bringup:$B/sar_slam:$B/sar_merge:$B/sar_explore:$B/sar_sim:$B/sar_interfaces"; }
for r in $(seq 1 $ROUNDS); do for side in base new; do
  if [ $side = base ]; then T=/tmp/perf/base; else T=/work/wt/perf; fi
  d=$OUT/${side}_$r; mkdir -p $d; P=$(pp $T)
  { echo "=== $side $r"; date -u; uptime; SAR_TRACE_DIR=$d ./sar exec -- bash -c "PYTHONPATH=$P:\$PYTHONPATH nice -n 5 python -m sar_bringup.cli bench mission --robots 3 --sim-seconds $SIMS --record" | grep -E "real-time|CPU s per"; uptime; ./sar exec -- python $(dirname $0)/analyze.py $d; } >> $OUT/log.txt 2>&1
done; done
