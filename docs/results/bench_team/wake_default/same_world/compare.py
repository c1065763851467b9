"""Three percolator robots on the section 5.2 world with the wake off / on (same seeds).

    ./sar exec -- python compare.py OFF.jsonl ON.jsonl docs/results/fig5_9_same_world/runs.jsonl
"""

import json
import statistics as st
import sys

from scipy.stats import wilcoxon

LIMIT = 900.0


def load(path: str) -> dict:
    return {r["seed"]: r["result"] for r in map(json.loads, open(path))}


def committed(path: str, robots: int) -> dict:
    return {r["seed"]: r["result"] for r in map(json.loads, open(path))
            if r["config"]["robots"] == robots and r["config"]["strategy"] == "percolator"}


def t(res: dict) -> float:
    return res["time_to_victim"] if res["success"] else LIMIT


off, on = load(sys.argv[1]), load(sys.argv[2])
team, lone = committed(sys.argv[3], 3), committed(sys.argv[3], 1)
ks = sorted(k for k in on if k in off)
same = sum(abs(t(off[k]) - t(team[k])) < 1e-9 for k in ks)
dt = [t(off[k]) - t(on[k]) for k in ks if abs(t(off[k]) - t(on[k])) > 1e-9]
dr = [off[k]["redundant_coverage"] - on[k]["redundant_coverage"] for k in ks]
print(f"pairs {len(ks)}; wake-off rerun = committed row (time) in {same}")
print(f"time off / on, median of pairs {st.median(t(off[k]) / t(on[k]) for k in ks):.2f} "
      f"(Wilcoxon p {wilcoxon(dt).pvalue:.3g}; on faster in "
      f"{sum(t(on[k]) < t(off[k]) for k in ks)}, slower in "
      f"{sum(t(on[k]) > t(off[k]) for k in ks)})")
print(f"median time {st.median(t(off[k]) for k in ks):.0f} -> "
      f"{st.median(t(on[k]) for k in ks):.0f} s; redundant "
      f"{st.median(off[k]['redundant_coverage'] for k in ks):.2f} -> "
      f"{st.median(on[k]['redundant_coverage'] for k in ks):.2f} (p {wilcoxon(dr).pvalue:.3g});"
      f" summed path {st.median(off[k]['path_length_total'] for k in ks):.0f} -> "
      f"{st.median(on[k]['path_length_total'] for k in ks):.0f} m")
print(f"1 -> 3 robots (committed lone rows) {st.median(t(lone[k]) / t(off[k]) for k in ks):.2f}"
      f" -> {st.median(t(lone[k]) / t(on[k]) for k in ks):.2f}")
