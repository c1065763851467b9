"""Paired figures of `ab.py`'s rows: per (family, robots, strategy, seed) the mission with
`blocked_passage_memory` off against on.

    ./sar exec -- python docs/results/bench_team/blocked_passages/compare.py ROWS.jsonl
"""

from __future__ import annotations

import json
import math
import sys
from collections import defaultdict

import numpy as np
from scipy.stats import wilcoxon

LIMIT = 600.0


def censored(r: dict) -> float:
    t = r.get("time_to_victim")
    ok = r.get("state") == "success" and t is not None and math.isfinite(float(t))
    return float(t) if ok else LIMIT


def main(path: str) -> None:
    pairs: dict[tuple, dict] = defaultdict(dict)
    for line in open(path):
        row = json.loads(line)
        c = row["config"]
        pairs[(c["family"], c["robots"], c["strategy"], row["seed"])][row["arm"]] = row["result"]
    done = {k: v for k, v in sorted(pairs.items()) if len(v) == 2}
    print("| family | robots | strategy | seed | off: time (s) | on: time (s) | off / on |")
    print("|---|---|---|---|---|---|---|")
    for (fam, n, strat, seed), arms in done.items():
        a, b = censored(arms["off"]), censored(arms["on"])
        print(f"| {fam} | {n} | {strat} | {seed} | {a:.1f} | {b:.1f} | {a / b:.2f} |")
    print()
    groups = {"all": list(done)}
    for key in done:
        groups.setdefault(f"{key[1]} robot(s) {key[2]}", []).append(key)
    print("| missions | pairs | changed | faster / slower | median off / on of changed | "
          "summed time off -> on (s) | Wilcoxon p | timeouts off / on | collisions off / on |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, keys in groups.items():
        off = np.array([censored(done[k]["off"]) for k in keys])
        on = np.array([censored(done[k]["on"]) for k in keys])
        ch = np.abs(off - on) > 1e-6
        faster, slower = int((on < off - 1e-6).sum()), int((on > off + 1e-6).sum())
        med = float(np.median(off[ch] / on[ch])) if ch.any() else 1.0
        p = float(wilcoxon(off[ch], on[ch]).pvalue) if ch.sum() >= 2 else math.nan
        to = (int((off >= LIMIT).sum()), int((on >= LIMIT).sum()))
        col = (sum(int(done[k]["off"].get("collisions") or 0) for k in keys),
               sum(int(done[k]["on"].get("collisions") or 0) for k in keys))
        print(f"| {name} | {len(keys)} | {int(ch.sum())} | {faster} / {slower} | {med:.3f} | "
              f"{off.sum():.0f} -> {on.sum():.0f} | {p:.3g} | {to[0]} / {to[1]} | "
              f"{col[0]} / {col[1]} |")


if __name__ == "__main__":
    main(sys.argv[1])
