"""Pair an option's 3-robot missions with the baseline's (same family, strategy, seed; any
communication): time baseline / option (median of pairs, Wilcoxon), redundant coverage,
redundant search (where both rows have it), timeouts.

    ./sar exec -- python docs/results/bench_team/radio_25m/compare_arm.py BASELINE.jsonl ARM.jsonl
"""

import statistics as st
import sys
from pathlib import Path

from scipy.stats import wilcoxon

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from runs_log import team_rows as rows  # noqa: E402


def time_of(res: dict, limit: float = 600.0) -> float:
    return res["time_to_victim"] if res["success"] else limit


base, arm = rows(sys.argv[1]), rows(sys.argv[2])
groups = sorted({(f, s) for f, s, _ in arm}) + [("all", s) for s in
                                                sorted({s for _, s, _ in arm})]
search = all("search_redundant" in r for r in list(base.values()) + list(arm.values()))
print("| family | strategy | pairs | time base / option, median of pairs (p) | median t base / "
      "option (s) | redundant base / option | " + ("redundant search base / option | "
                                                  if search else "")
      + "path base / option (m) | timeouts base / option |")
print("|---|---|---|---|---|---|---|" + ("---|" if search else "") + "---|")
for fam, strat in groups:
    keys = [k for k in arm if k in base and k[1] == strat and (fam == "all" or k[0] == fam)]
    if not keys:
        continue
    tb = [time_of(base[k]) for k in keys]
    ta = [time_of(arm[k]) for k in keys]
    ratios = [b / a for b, a in zip(tb, ta, strict=True)]
    diff = [b - a for b, a in zip(tb, ta, strict=True) if abs(b - a) > 1e-9]
    p = wilcoxon(diff).pvalue if len(diff) >= 1 else float("nan")
    rb = st.median(base[k]["redundant_coverage"] for k in keys)
    ra = st.median(arm[k]["redundant_coverage"] for k in keys)
    pb = st.median(base[k]["path_length_total"] for k in keys)
    pa = st.median(arm[k]["path_length_total"] for k in keys)
    to_b = sum(not base[k]["success"] for k in keys)
    to_a = sum(not arm[k]["success"] for k in keys)
    sr = (f"{st.median(base[k]['search_redundant'] for k in keys):.0%} / "
          f"{st.median(arm[k]['search_redundant'] for k in keys):.0%} | ") if search else ""
    print(f"| {fam} | {strat} | {len(keys)} | {st.median(ratios):.2f} ({p:.3g}) | "
          f"{st.median(tb):.0f} / {st.median(ta):.0f} | {rb:.0%} / {ra:.0%} | {sr}"
          f"{pb:.0f} / {pa:.0f} | {to_b} / {to_a} |")
