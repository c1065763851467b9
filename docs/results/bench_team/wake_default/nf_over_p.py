"""NF / P time with three robots (median of pairs, Wilcoxon) per family: the percolator teams
of this folder (mate_wake_radius 3 m) against size25_rotate's nearest-frontier teams (made with
the wake off; nf_runs.jsonl shows 15 of 21 of them unchanged by it, median ratio 1.00).

    ./sar exec -- python docs/results/bench_team/wake_default/nf_over_p.py
"""
import json
import statistics as st

from scipy.stats import wilcoxon

ROOT = "docs/results/bench_team/"


def rows(path, strategy):
    out = {}
    for line in open(path):
        r = json.loads(line)
        c = r["config"]
        if (c["robots"] == 3 and c["strategy"] == strategy
                and c.get("coordination") == "utility_reduction"
                and c.get("comm", "unlimited") == "unlimited"):
            out[(c["family"], r["seed"])] = r["result"]
    return out


def t(res):
    return res["time_to_victim"] if res["success"] else 600.0


nf = rows(ROOT + "size25_rotate/runs.jsonl", "nearest_frontier")
p_off = rows(ROOT + "size25_rotate/runs.jsonl", "percolator")
p_on = rows(ROOT + "wake_default/runs.jsonl", "percolator")
print("| family | pairs | NF / P wake off (p) | NF / P wake on (p) |")
print("|---|---|---|---|")
for fam in sorted({k[0] for k in p_on}) + ["pooled"]:
    cells = []
    for p in (p_off, p_on):
        ks = [k for k in p if k in nf and (fam == "pooled" or k[0] == fam)]
        d = [t(nf[k]) - t(p[k]) for k in ks if abs(t(nf[k]) - t(p[k])) > 1e-9]
        pv = wilcoxon(d).pvalue if d else float("nan")
        cells.append(f"{st.median(t(nf[k]) / t(p[k]) for k in ks):.2f} ({pv:.2g})")
    print(f"| {fam} | {len(ks)} | {cells[0]} | {cells[1]} |")
