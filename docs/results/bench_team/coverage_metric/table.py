"""Per family: median coverage and redundant coverage of `replay.py`'s rows by the mapping
before session 20 (old) and the current one (new), and whether the replays kept the recorded
time to the victim.

    ./sar exec -- python docs/results/bench_team/coverage_metric/table.py OUT.jsonl
"""

from __future__ import annotations

import json
import math
import sys
from collections import defaultdict

import numpy as np


def main(path: str) -> None:
    rows = [json.loads(line) for line in open(path)]
    fam: dict[str, list[dict]] = defaultdict(list)
    for r in rows:
        fam[r["config"]["family"]].append(r)
    print("| family | missions | same time as recorded | coverage old -> new | "
          "redundant old -> new (median) | redundant new - old, median (range) |")
    print("|---|---|---|---|---|---|")
    groups = sorted(fam.items()) + [("all", rows)]
    for name, rs in groups:
        same = sum(1 for r in rs if (r["time_to_victim"] == r["recorded"]["time_to_victim"]) or
                   (math.isnan(r["time_to_victim"] or math.nan) and
                    math.isnan(r["recorded"]["time_to_victim"] or math.nan)))
        co = np.median([r["coverage_old"] for r in rs])
        cn = np.median([r["coverage_new"] for r in rs])
        ro = np.median([r["redundant_old"] for r in rs])
        rn = np.median([r["redundant_new"] for r in rs])
        d = np.array([r["redundant_new"] - r["redundant_old"] for r in rs])
        print(f"| {name} | {len(rs)} | {same} | {co:.3f} -> {cn:.3f} | {ro:.1%} -> {rn:.1%} | "
              f"{np.median(d):+.1%} ({d.min():+.1%} .. {d.max():+.1%}) |")


if __name__ == "__main__":
    main(sys.argv[1])
