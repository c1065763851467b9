"""Compare two replays of the same bench rows (`../victim_watchdog/replay_rows.py` output).

    ./sar exec -- python docs/results/bench_team/approach_squeeze/compare.py BASE.jsonl ARM.jsonl

Pairs the rows both files hold (config and seed); timeouts count at the time limit.
"""
import json
import sys

import numpy as np
from scipy.stats import wilcoxon


def load(p):
    out = {}
    for r in map(json.loads, open(p)):
        out[(json.dumps(r["config"], sort_keys=True), r["seed"])] = r
    return out


def t(r):
    v = r["new"]["time_to_victim"]
    lim = r["config"].get("time_limit", 600.0)
    return lim if v is None or v != v else v


base, arm = load(sys.argv[1]), load(sys.argv[2])
keys = sorted(set(base) & set(arm))
b = np.array([t(base[k]) for k in keys])
a = np.array([t(arm[k]) for k in keys])
same = np.isclose(a, b)
print(f"pairs {len(keys)}; same {same.sum()}; arm faster {(a < b - 1e-9).sum()}, "
      f"slower {(a > b + 1e-9).sum()}")
tb = sum(base[k]["new"]["state"] != "success" for k in keys)
ta = sum(arm[k]["new"]["state"] != "success" for k in keys)
print(f"timeouts base {tb}, arm {ta}")
print(f"median time base {np.median(b):.1f} arm {np.median(a):.1f}; "
      f"mean {b.mean():.1f} / {a.mean():.1f}")
ch = ~same
if ch.any():
    r = b[ch] / a[ch]
    p = wilcoxon(b[ch], a[ch]).pvalue if ch.sum() > 1 else float("nan")
    print(f"changed pairs: median base/arm {np.median(r):.3f}, Wilcoxon p {p:.3g}; "
          f"summed time {b[ch].sum():.0f} -> {a[ch].sum():.0f} s")
print(f"all pairs median base/arm {np.median(b / a):.3f}")
for k in keys:
    if not np.isclose(t(base[k]), t(arm[k])):
        c = base[k]["config"]
        print(f"  {c['family']} s{base[k]['seed']} {c['robots']}r {c['strategy']} "
              f"start {c.get('swap_start', 1)}: {t(base[k]):.1f} -> {t(arm[k]):.1f}")
