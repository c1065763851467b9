#!/bin/bash
# usage: ab.sh OUTFILE ROUNDS SIMSEC ; alternates base (/tmp/perf/base = main) and new (/work/wt/perf)
OUT=$1; ROUNDS=${2:-3}; SIMS=${3:-60}
cd /work/wt/perf
export SAR_DOMAIN_RANGE=30-39 SAR_TEST_DOMAINS=30-39
pp() { local B=$1/sar_ws/src; echo "$B/sar_bringup:$B/sar_slam:$B/sar_merge:$B/sar_explore:$B/sar_sim:$B/sar_interfaces"; }
for r in $(seq 1 $ROUNDS); do
  for side in base new; do
    if [ $side = base ]; then T=/tmp/perf/base; else T=/work/wt/perf; fi
    P=$(pp $T)
    { echo "=== round $r $side $(cat /tmp/perf/base/COMMIT 2>/dev/null) $([ $side = new ] && git -C /work/wt/perf log --oneline -1 | cut -c1-60)"; date -u; uptime;
      ./sar exec -- bash -c "PYTHONPATH=$P:\$PYTHONPATH nice -n ${NICE:-5} python -m sar_bringup.cli bench mission --robots 3 --sim-seconds $SIMS --record --repeat 3"; uptime; } >> $OUT 2>&1
  done
done
