"""Radio teams with and without multi-hop relaying, paired by (family, seed): time to the
victim, redundant coverage and each robot's time linked to the ground station.

    ./sar exec -- python docs/results/bench_team/radio_25m/multi_hop/compare.py
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # bench_team/: shared helpers
from runs_log import censored_time, family_groups, paired_cell, read_rows

HERE = Path(__file__).resolve().parent


def load(folder: Path) -> dict:
    out = {}
    for r in read_rows(folder / "runs.jsonl"):
        res = r["result"]
        out[(r["config"]["family"], r["seed"])] = (
            censored_time(r["config"], res), not res["success"],
            float(res["redundant_coverage"]), [float(x) for x in res["linked_time"]])
    return out


def main() -> None:
    single, multi = load(HERE / "single"), load(HERE / "multi")
    keys = sorted(set(single) & set(multi))
    print("| family | seeds | same time | single / multi-hop time (median of pairs, n, p) | "
          "redundant single -> multi (median) | linked to the ground, r1 / r2 / r3, median s: "
          "single -> multi |")
    print("|---|---|---|---|---|---|")
    for fam, ks in family_groups(keys, "both"):
        same = sum(abs(single[k][0] - multi[k][0]) < 0.05 for k in ks)
        linked = [" / ".join(f"{statistics.median(d[k][3][i] for k in ks):.0f}"
                             for i in range(3)) for d in (single, multi)]
        print(f"| {fam} | {len(ks)} | {same} | {paired_cell(ks, ks, single, multi)} | "
              f"{statistics.median(single[k][2] for k in ks):.2f} -> "
              f"{statistics.median(multi[k][2] for k in ks):.2f} | {linked[0]} -> {linked[1]} |")


if __name__ == "__main__":
    main()
