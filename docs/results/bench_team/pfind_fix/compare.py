"""Before/after tables of this folder's README: per family and team size, the percolator's
median time to the victim (timeouts at the 300 s limit), victims found, median redundant
coverage and P_find firings (leave events), from runs.jsonl files of `./sar bench team`
(or `ab_leave.py`) restricted to the given seeds and the utility_reduction teams.

Usage: python docs/results/bench_team/pfind_fix/compare.py LABEL=RUNS.jsonl ... [--seeds 1,2,3]
"""

from __future__ import annotations

import json
import math
import statistics
import sys

LIMIT = 300.0


def load(path: str, seeds: set[int], strategy: str) -> dict:
    rows = {}
    with open(path) as f:
        for line in f:
            d = json.loads(line)
            c, r = d["config"], d["result"]
            if d["seed"] not in seeds or c["strategy"] != strategy:
                continue
            if c["robots"] > 1 and c.get("coordination", "utility_reduction") != \
                    "utility_reduction":
                continue
            rows[(c["family"], c["robots"], d["seed"])] = r
    return rows


def time_of(r: dict) -> float:
    t = r.get("time_to_victim", math.nan)
    return t if r.get("success") and math.isfinite(t) else LIMIT


def main() -> int:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    seeds = {1, 2, 3}
    strategy = "percolator"
    for i, a in enumerate(sys.argv):
        if a == "--seeds":
            seeds = {int(s) for s in sys.argv[i + 1].split(",")}
        if a == "--strategy":
            strategy = sys.argv[i + 1]
    args = [a for a in args if "=" in a]
    runs = {label: load(path, seeds, strategy) for label, path in
            (a.split("=", 1) for a in args)}
    keys = sorted({(f, n) for rows in runs.values() for f, n, _ in rows})
    print("| family | robots | " + " | ".join(
        f"{label}: median t (s) / found / median redundant / firings (missions)"
        for label in runs) + " |")
    print("|---|---|" + "---|" * len(runs))
    for fam, n in keys:
        cells = []
        for rows in runs.values():
            sel = [rows[k] for k in sorted(rows) if k[0] == fam and k[1] == n]
            if not sel:
                cells.append("-")
                continue
            t = statistics.median(time_of(r) for r in sel)
            found = sum(bool(r.get("success")) for r in sel)
            red = statistics.median(r.get("redundant_coverage", math.nan) for r in sel)
            fired = sum(int(r.get("leave_events", 0)) for r in sel)
            with_leave = sum(int(r.get("leave_events", 0)) > 0 for r in sel)
            times = "/".join(f"{time_of(r):.0f}" for r in sel)
            cells.append(f"{t:.1f} ({times}) / {found}/{len(sel)} / {100 * red:.0f} % / "
                         f"{fired} ({with_leave})")
        print(f"| {fam} | {n} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
