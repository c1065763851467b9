"""1 -> 3 robots three ways, from a `--lone-start all` folder (a lone mission from each team
start per seed): the lone robot from the rotated start only (``--lone-start rotate``'s
pairs), the mean over the three starts (the bench's pairs with ``all``), and every (seed,
start) pair; and the team against the best of its three lone robots (three robots that
shared nothing would reach the victim when the first of them would alone: a ratio above 1
is what sharing added). Also checks the folder's team rows against another folder's.

    ./sar exec -- python docs/results/bench_team/lone_all/starts.py RUNS.jsonl \
        [OTHER_TEAM_RUNS.jsonl | -] [STRATEGY]
"""

from __future__ import annotations

import json
import math
import statistics as st
import sys

from scipy.stats import wilcoxon

LIMIT = 600.0


def load(path: str) -> list[dict]:
    return [json.loads(line) for line in open(path) if line.strip()]


def t_of(row: dict) -> tuple[float, bool]:
    r = row["result"]
    ok = bool(r.get("success")) and not r.get("error") and math.isfinite(
        float(r.get("time_to_victim") or math.nan))
    return (min(float(r["time_to_victim"]), LIMIT), False) if ok else (LIMIT, True)


def ratio_stats(pairs: list[tuple[tuple[float, bool], tuple[float, bool]]]) -> str:
    use = [(a, b) for (a, ca), (b, cb) in pairs if not (ca and cb) and b > 0
           and not (a <= 1.0 and b <= 1.0)]
    if not use:
        return "n/a"
    ratios = [a / b for a, b in use]
    diff = [a - b for a, b in use if abs(a - b) > 1e-9]
    p = wilcoxon(diff).pvalue if diff else math.nan
    return f"{st.median(ratios):.2f} (n {len(use)}, p {p:.2g})"


def main() -> None:
    rows = load(sys.argv[1])
    other = load(sys.argv[2]) if len(sys.argv) > 2 and sys.argv[2] != "-" else []
    strategy = sys.argv[3] if len(sys.argv) > 3 else "percolator"
    lone: dict[tuple, dict[int, tuple]] = {}
    team: dict[tuple, tuple] = {}
    for r in rows:
        c = r["config"]
        if c["strategy"] != strategy or r["result"].get("error"):
            continue
        key = (c["family"], int(r["seed"]))
        if c["robots"] == 1:
            lone.setdefault(key, {})[int(c.get("swap_start", 1))] = t_of(r)
        elif c["robots"] == 3 and c.get("coordination") == "utility_reduction":
            team[key] = t_of(r)
    if other:
        theirs = {(r["config"]["family"], int(r["seed"])): t_of(r) for r in other
                  if r["config"]["robots"] == 3 and r["config"]["strategy"] == strategy
                  and r["config"].get("coordination") == "utility_reduction"}
        common = [k for k in team if k in theirs]
        same = sum(team[k] == theirs[k] for k in common)
        print(f"team rows against {sys.argv[2]}: {same} of {len(common)} give the same time\n")
    print("| family | seeds with all 3 starts | 1 -> 3, lone from the rotated start | "
          "1 -> 3, lone mean over the 3 starts | 1 -> 3, every (seed, start) pair | "
          "best lone start / team (team slower than its best lone robot) | "
          "median lone time by start r1 / r2 / r3 (s) |")
    print("|---|---|---|---|---|---|---|")
    fams = sorted({k[0] for k in team})
    for fam in fams + ["pooled"]:
        keys = sorted(k for k in team if (fam == "pooled" or k[0] == fam)
                      and len(lone.get(k, {})) == 3)
        if not keys:
            continue
        rot = [(lone[k][(k[1] - 1) % 3 + 1], team[k]) for k in keys]
        mean = [((float(sum(t for t, _ in lone[k].values()) / 3)),
                 any(c for _, c in lone[k].values())) for k in keys]
        mean_pairs = [(m, team[k]) for m, k in zip(mean, keys, strict=True)]
        every = [(lone[k][s], team[k]) for k in keys for s in (1, 2, 3)]
        best = [(min(lone[k].values()), team[k]) for k in keys]
        slower = sum(1 for (b, _), (t, _) in best if t > 1.05 * b)
        by_start = " / ".join(f"{st.median(lone[k][s][0] for k in keys):.0f}"
                              for s in (1, 2, 3))
        print(f"| {fam} | {len(keys)} | {ratio_stats(rot)} | {ratio_stats(mean_pairs)} | "
              f"{ratio_stats(every)} | {ratio_stats(best)} ({slower}) | {by_start} |")


if __name__ == "__main__":
    main()
