"""How often the percolator's P_find fires at 25 m, and whether leaving shortened the search
(issue 17, item 2). From a bench folder's percolator rows (lone robots from every start and
the teams): P_find firings per family; then the missions in which it fired, run again with
the same world, starts, victim and noise under another ARM (``strategy: utility`` -- eq. 4.8
without the percolator, so nothing ever leaves -- or explorer overrides of the leaving rule),
paired with the committed percolator row. Missions in which P_find never fired are the same
under 'utility' (controls in the ARM file).

    ./sar exec -- python docs/results/bench_team/leaving_25m/leaving.py BENCH.jsonl ARM.jsonl...
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from runs_log import censored_time, paired_cell, read_rows


def key(row: dict) -> tuple:
    c = row["config"]
    return (c["family"], c["robots"], c.get("swap_start", 1), c.get("coordination"), row["seed"])


def figures(row: dict) -> tuple[float, bool]:
    return censored_time(row["config"], row["result"]), not row["result"]["success"]


def label(row: dict) -> str:
    c = row["config"]
    over = c.get("explore") or {}
    return ", ".join(f"{k}={v}" for k, v in sorted(over.items())) or f"strategy {c['strategy']}"


def main(bench: Path, arms: list[Path]) -> None:
    perc = {key(r): r for r in read_rows(bench)
            if r["config"]["strategy"] == "percolator" and not r["result"].get("error")}
    print("## P_find firings (percolator rows of the bench folder)\n")
    print("| family | robots | missions | missions in which P_find fired | firings |")
    print("|---|---|---|---|---|")
    for fam, n in sorted({(k[0], k[1]) for k in perc}):
        rows = [r for k, r in perc.items() if k[0] == fam and k[1] == n]
        ev = [int(r["result"].get("leave_events") or 0) for r in rows]
        print(f"| {fam} | {n} | {len(rows)} | {sum(e > 0 for e in ev)} | {sum(ev)} |")
    fired = {k for k, r in perc.items() if (r["result"].get("leave_events") or 0) > 0}
    print(f"\n## The {len(fired)} missions in which it fired, under each arm\n")
    print("| arm | missions | same time | arm sooner / later | both timed out | percolator / arm "
          "time (median of pairs, n, Wilcoxon p) | percolator timeouts -> arm timeouts |")
    print("|---|---|---|---|---|---|---|")
    detail = {}
    for path in arms:
        groups: dict[str, dict] = {}
        for r in read_rows(path):
            if r.get("kind") == "repeat":
                # the committed row run again on this file's commit
                same = abs(figures(r)[0] - figures(perc[key(r)])[0]) < 0.05
                groups.setdefault("repeat", {})[key(r)] = (figures(r), same)
                continue
            groups.setdefault(label(r), {})[key(r)] = figures(r)
        for name, got in sorted(groups.items()):
            if name == "repeat":
                print(f"| percolator again (repeat of the committed row) | {len(got)} | "
                      f"{sum(s for _, s in got.values())} | | | | |")
                continue
            ks = sorted(k for k in got if k in fired)
            ctrl = [k for k in got if k not in fired]
            if ctrl:
                same = sum(abs(got[k][0] - figures(perc[k])[0]) < 0.05 for k in ctrl)
                print(f"| {name}, controls (P_find never fired) | {len(ctrl)} | {same} | | | | |")
            base = {k: figures(perc[k]) for k in ks}
            diff = [(base[k][0], got[k][0]) for k in ks if not (base[k][1] and got[k][1])]
            print(f"| {name} | {len(ks)} | {sum(abs(a - b) < 0.05 for a, b in diff)} | "
                  f"{sum(b < a - 0.05 for a, b in diff)} / {sum(b > a + 0.05 for a, b in diff)} | "
                  f"{len(ks) - len(diff)} | {paired_cell(ks, ks, base, got)} | "
                  f"{sum(base[k][1] for k in ks)} -> {sum(got[k][1] for k in ks)} |")
            for k in ks:
                detail.setdefault(k, {})[name] = got[k][0]
    names = sorted({n for d in detail.values() for n in d})
    print("\n| family | robots | start | seed | percolator | " + " | ".join(names) + " |")
    print("|---|---|---|---|---|" + "---|" * len(names))
    for k in sorted(detail):
        cells = " | ".join(f"{detail[k][n]:.1f}" if n in detail[k] else "-" for n in names)
        print(f"| {k[0]} | {k[1]} | {k[2]} | {k[4]} | {figures(perc[k])[0]:.1f} | {cells} |")
    print(f"\nmedian percolator time of these missions: "
          f"{statistics.median(figures(perc[k])[0] for k in fired):.1f} s")


if __name__ == "__main__":
    main(Path(sys.argv[1]), [Path(a) for a in sys.argv[2:]])
