"""Before/after tables of this folder: pairs missions by (world, strategy, robots, seed) between
a "before" and an "after" runs.jsonl and prints time to the victim, summed path and redundant
coverage with paired ratios and Wilcoxon signed-rank tests (`experiments.paired`).

    ./sar exec -- python docs/results/bench_team/team_search/compare.py
"""

import json
import math
from pathlib import Path

import numpy as np

from sar_bringup.experiments.paired import censored_times, paired_ratio, paired_wilcoxon

HERE = Path(__file__).resolve().parent
SAME_WORLD_BEFORE = HERE.parents[1] / "fig5_9_same_world" / "runs.jsonl"


def rows(path: Path, label: str) -> dict:
    out = {}
    if not path.is_file():
        return out
    for line in path.read_text().splitlines():
        try:
            r = json.loads(line)
        except ValueError:
            continue
        c = r["config"]
        fam = c.get("family") or "same_world"
        out[(fam, c["strategy"], int(c["robots"]), int(r["seed"]))] = r["result"]
    return out


def table(before: dict, after: dict, limit: dict) -> list[str]:
    lines = ["| world | strategy | robots | n | time before -> after (median, s) | after/before "
             "time (median of pairs) | Wilcoxon p | summed path before -> after (median, m) | "
             "Wilcoxon p | redundant before -> after (median) | Wilcoxon p |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    groups = sorted({k[:3] for k in after if k in before})
    pooled = {}
    for g in groups + [("all", s, 3) for s in ("percolator", "nearest_frontier")]:
        keys = sorted(k for k in after if k in before and (k[:3] == g or (
            g[0] == "all" and k[1:3] == g[1:3])))
        if not keys:
            continue
        lim = [limit.get(k[0], 900.0) for k in keys]
        tb = censored_times([before[k].get("time_to_victim", math.nan) for k in keys],
                            [bool(before[k].get("success")) for k in keys], 1e9)
        ta = censored_times([after[k].get("time_to_victim", math.nan) for k in keys],
                            [bool(after[k].get("success")) for k in keys], 1e9)
        tb, ta = np.minimum(tb, lim), np.minimum(ta, lim)
        cb = np.array([not before[k].get("success") for k in keys])
        ca = np.array([not after[k].get("success") for k in keys])
        ratio = paired_ratio(ta, tb, ca, cb)
        pt = paired_wilcoxon(ta, tb, ca, cb)["p"]
        pb = np.array([before[k]["path_length_total"] for k in keys])
        pa = np.array([after[k]["path_length_total"] for k in keys])
        no = np.zeros(len(keys), bool)
        pp = paired_wilcoxon(pa, pb, no, no)["p"]
        rb = np.array([before[k]["redundant_coverage"] for k in keys])
        ra = np.array([after[k]["redundant_coverage"] for k in keys])
        pr = paired_wilcoxon(ra, rb, no, no)["p"]
        lines.append(
            f"| {g[0]} | {g[1]} | {g[2]} | {len(keys)} | {np.median(tb):.0f} -> "
            f"{np.median(ta):.0f} | {ratio['median_ratio']:.2f} | {pt:.3f} | "
            f"{np.median(pb):.0f} -> {np.median(pa):.0f} | {pp:.3f} | {np.median(rb):.2f} -> "
            f"{np.median(ra):.2f} | {pr:.3f} |")
        pooled[g] = keys
    return lines


def per_mission(before: dict, after: dict) -> list[str]:
    lines = ["| world | strategy | robots | seed | time before / after (s) | path before / "
             "after (m) | redundant before / after |", "|---|---|---|---|---|---|---|"]
    for k in sorted(k for k in after if k in before):
        b, a = before[k], after[k]

        def t(r):
            return f"{r['time_to_victim']:.0f}" if r.get("success") else "timeout"
        lines.append(f"| {k[0]} | {k[1]} | {k[2]} | {k[3]} | {t(b)} / {t(a)} | "
                     f"{b['path_length_total']:.0f} / {a['path_length_total']:.0f} | "
                     f"{b['redundant_coverage']:.2f} / {a['redundant_coverage']:.2f} |")
    return lines


def speedups(before: dict, after: dict) -> list[str]:
    """On the same world: 1 robot (team_search has no team mate to act on) / 3 robots, and
    nearest frontier / percolator at 3 robots, before and after (900 s limit)."""
    lines = ["| comparison (same world, paired seeds) | before: n, median ratio, Wilcoxon p | "
             "after: n, median ratio, Wilcoxon p |", "|---|---|---|"]

    def ratio(a_rows: dict, b_rows: dict, keys_a: list, keys_b: list) -> str:
        ok = [(ka, kb) for ka, kb in zip(keys_a, keys_b, strict=True)
              if ka in a_rows and kb in b_rows]
        if not ok:
            return "-"
        ta = [a_rows[k].get("time_to_victim", math.nan) for k, _ in ok]
        tb = [b_rows[k].get("time_to_victim", math.nan) for _, k in ok]
        ca = [not a_rows[k].get("success") for k, _ in ok]
        cb = [not b_rows[k].get("success") for _, k in ok]
        ta, tb = censored_times(ta, [not c for c in ca], 900.0), \
            censored_times(tb, [not c for c in cb], 900.0)
        r = paired_ratio(ta, tb, ca, cb)
        p = paired_wilcoxon(ta, tb, ca, cb)["p"]
        return f"{r['n_used']}, {r['median_ratio']:.2f}, {p:.3f}"

    seeds = sorted({k[3] for k in after if k[0] == "same_world"})
    for strategy in ("percolator", "nearest_frontier"):
        one = [("same_world", strategy, 1, s) for s in seeds]
        three = [("same_world", strategy, 3, s) for s in seeds]
        lines.append(f"| time 1 robot / 3 robots, {strategy} | "
                     f"{ratio(before, before, one, three)} | {ratio(before, after, one, three)} |")
    nf = [("same_world", "nearest_frontier", 3, s) for s in seeds]
    pc = [("same_world", "percolator", 3, s) for s in seeds]
    lines.append(f"| time NF / percolator, 3 robots | {ratio(before, before, nf, pc)} | "
                 f"{ratio(after, after, nf, pc)} |")
    return lines


def main() -> None:
    before = {**rows(SAME_WORLD_BEFORE, "before"), **rows(HERE / "before" / "runs.jsonl", "")}
    after = {**rows(HERE / "same_world_after" / "runs.jsonl", ""),
             **rows(HERE / "after" / "runs.jsonl", "")}
    limit = {"same_world": 900.0, "rubble_0.7": 600.0, "willow_garage": 600.0}
    print("\n".join(table(before, after, limit)))
    print()
    print("\n".join(speedups(before, after)))
    print()
    print("\n".join(per_mission(before, after)))


if __name__ == "__main__":
    main()
