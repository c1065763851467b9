"""Redundant coverage of the laser maps against redundant search by the victim sensor, per
family, for a bench folder's three-robot percolator missions; checks their times against
another folder's rows of the same missions (a timeout equals a timeout).

    ./sar exec -- python docs/results/bench_team/search_sweep/sweep_table.py RUNS.jsonl OTHER.jsonl
"""

from __future__ import annotations

import math
import statistics as st
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from runs_log import team_rows  # noqa: E402


def load(path: str) -> dict:
    """The three-robot percolator missions by (family, seed)."""
    return {(f, seed): r for (f, s, seed), r in team_rows(path).items() if s == "percolator"}


def same_time(a: dict, b: dict) -> bool:
    ta, tb = float(a["time_to_victim"]), float(b["time_to_victim"])
    return (math.isnan(ta) and math.isnan(tb)) or ta == tb


def main() -> None:
    sweep, other = load(sys.argv[1]), load(sys.argv[2])
    common = [k for k in sweep if k in other]
    same = sum(same_time(sweep[k], other[k]) for k in common)
    print(f"{same} of {len(common)} team missions give the same time as {sys.argv[2]}\n")
    print("| family | missions | redundant coverage (laser maps), median | redundant search "
          "(victim sensor), median | searched share of the free area at the end, median |")
    print("|---|---|---|---|---|")
    for fam in sorted({k[0] for k in sweep}) + ["pooled"]:
        ks = [k for k in sweep if fam in ("pooled", k[0])]
        med = {m: st.median(sweep[k][m] for k in ks)
               for m in ("redundant_coverage", "search_redundant", "search_coverage")}
        print(f"| {fam} | {len(ks)} | {med['redundant_coverage']:.0%} | "
              f"{med['search_redundant']:.0%} | {med['search_coverage']:.0%} |")


if __name__ == "__main__":
    main()
