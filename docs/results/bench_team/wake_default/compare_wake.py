"""Three-robot percolator teams with the wake (this folder) against size25_rotate's (wake off)
and its lone robots: time off / on, redundant coverage, speed-up from 1 to 3 robots.

    ./sar exec -- python docs/results/bench_team/wake_default/compare_wake.py \
        docs/results/bench_team/wake_default/runs.jsonl
"""

import json
import statistics as st
import sys

from scipy.stats import wilcoxon

BASE = "docs/results/bench_team/size25_rotate/runs.jsonl"


def rows(path: str, robots: int, strategy: str = "percolator") -> dict:
    out = {}
    for line in open(path):
        r = json.loads(line)
        c = r["config"]
        if (c["robots"] == robots and c["strategy"] == strategy
                and (robots == 1 or c.get("coordination") == "utility_reduction")
                and c.get("comm", "unlimited") == "unlimited"):
            out[(c["family"], r["seed"])] = r["result"]
    return out


def t(res: dict) -> float:
    return res["time_to_victim"] if res["success"] else 600.0


def p_of(diffs: list) -> float:
    diffs = [d for d in diffs if abs(d) > 1e-9]
    return wilcoxon(diffs).pvalue if diffs else float("nan")


off, on, lone = rows(BASE, 3), rows(sys.argv[1], 3), rows(BASE, 1)
print("| family | pairs | time off / on, median of pairs (p; pairs that differ) | median t off "
      "/ on (s) | redundant off -> on (p) | 1 -> 3 off / on | lone pairs |")
print("|---|---|---|---|---|---|---|")
for fam in sorted({k[0] for k in on}) + ["pooled"]:
    ks = [k for k in on if k in off and (fam == "pooled" or k[0] == fam)]
    dt = [t(off[k]) - t(on[k]) for k in ks]
    dr = [off[k]["redundant_coverage"] - on[k]["redundant_coverage"] for k in ks]
    lk = [k for k in ks if k in lone]
    up_off = st.median(t(lone[k]) / t(off[k]) for k in lk) if lk else float("nan")
    up_on = st.median(t(lone[k]) / t(on[k]) for k in lk) if lk else float("nan")
    print(f"| {fam} | {len(ks)} | {st.median(t(off[k]) / t(on[k]) for k in ks):.2f} "
          f"({p_of(dt):.3g}; {sum(abs(d) > 1e-9 for d in dt)} differ) | "
          f"{st.median(t(off[k]) for k in ks):.0f} / {st.median(t(on[k]) for k in ks):.0f} | "
          f"{st.median(off[k]['redundant_coverage'] for k in ks):.0%} -> "
          f"{st.median(on[k]['redundant_coverage'] for k in ks):.0%} ({p_of(dr):.2g}) | "
          f"{up_off:.2f} / {up_on:.2f} | {len(lk)} |")
