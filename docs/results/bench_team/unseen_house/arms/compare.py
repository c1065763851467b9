"""Team arms on the small house against the folder's default teams, paired by seed: time,
the team against its best lone robot, 1 -> 3 (lone mean over the starts), redundancy.

    ./sar exec -- python docs/results/bench_team/unseen_house/arms/compare.py ARM.jsonl...
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # bench_team/: shared helpers
from runs_log import censored_time, paired_cell, read_rows

HERE = Path(__file__).resolve().parent


def figures(row: dict) -> tuple[float, bool, float]:
    c, res = row["config"], row["result"]
    return censored_time(c, res), not res["success"], float(res["redundant_coverage"])


def main(arms: list[Path]) -> None:
    lone: dict = {}
    team: dict = {}
    for r in read_rows(HERE.parent / "runs.jsonl"):
        if r["config"]["strategy"] != "percolator":
            continue
        if r["config"]["robots"] == 1:
            lone.setdefault(r["seed"], []).append(figures(r)[:2])
        else:
            team[r["seed"]] = figures(r)
    mean = {s: (sum(t for t, _ in v) / 3, any(c for _, c in v)) for s, v in lone.items()}
    best = {s: min(v) for s, v in lone.items()}
    print("| arm | seeds | same time | default / arm time | best lone / arm | 1 -> 3 arm | "
          "redundant (median) |")
    print("|---|---|---|---|---|---|---|")
    seeds = sorted(team)
    print(f"| default | {len(seeds)} | | | {paired_cell(seeds, seeds, best, team)} | "
          f"{paired_cell(seeds, seeds, mean, team)} | "
          f"{statistics.median(team[s][2] for s in seeds):.2f} |")
    for path in arms:
        rows = read_rows(path)
        arm = {r["seed"]: figures(r) for r in rows}
        ks = sorted(k for k in arm if k in team)
        same = sum(abs(arm[k][0] - team[k][0]) < 0.05 for k in ks)
        print(f"| {rows[0]['config']['explore']} | {len(ks)} | {same} | "
              f"{paired_cell(ks, ks, team, arm)} | {paired_cell(ks, ks, best, arm)} | "
              f"{paired_cell(ks, ks, mean, arm)} | "
              f"{statistics.median(arm[k][2] for k in ks):.2f} |")


if __name__ == "__main__":
    main([Path(a) for a in sys.argv[1:]])
