"""Issue 17's figures for one folder of `run.py` rows: per strategy, 1 -> 3 robots (lone mean
over the three starts, as `./sar bench team --lone-start all` pairs them), the team against
its best lone robot, nearest frontier / percolator alone and in a team, redundant coverage.

    ./sar exec -- python docs/results/bench_team/unseen_house/table.py RUNS.jsonl
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from runs_log import censored_time, paired_cell, read_rows


def main(path: Path) -> None:
    lone: dict = {}
    team: dict = {}
    red: dict = {}
    for r in read_rows(path):
        c, res = r["config"], r["result"]
        if res.get("error"):
            continue
        fig = (censored_time(c, res), not res["success"])
        if c["robots"] == 1:
            lone.setdefault((c["strategy"], r["seed"]), []).append(fig)
        else:
            team[(c["strategy"], r["seed"])] = fig
            red[(c["strategy"], r["seed"])] = float(res["redundant_coverage"])
    mean = {k: (sum(t for t, _ in v) / 3, any(x for _, x in v)) for k, v in lone.items()
            if len(v) == 3}
    best = {k: min(v) for k, v in lone.items() if len(v) == 3}
    seeds = sorted({s for _, s in team})
    print("| strategy | seeds | success alone / team | median time alone (mean over starts) / "
          "team, s | 1 -> 3 (median of pairs, n, p) | best lone / team | redundant at 3 "
          "(median) |")
    print("|---|---|---|---|---|---|---|")
    for st in ("percolator", "nearest_frontier"):
        ks = [(st, s) for s in seeds if (st, s) in team and (st, s) in mean]
        alone_ok = sum(not x for k in ks for _, x in lone[k])
        print(f"| {st} | {len(ks)} | {alone_ok}/{3 * len(ks)} / "
              f"{sum(not team[k][1] for k in ks)}/{len(ks)} | "
              f"{statistics.median(mean[k][0] for k in ks):.1f} / "
              f"{statistics.median(team[k][0] for k in ks):.1f} | "
              f"{paired_cell(ks, ks, mean, team)} | {paired_cell(ks, ks, best, team)} | "
              f"{statistics.median(red[k] for k in ks):.2f} |")
    nf = [("nearest_frontier", s) for s in seeds]
    p = [("percolator", s) for s in seeds]
    print(f"\nnearest frontier / percolator time: alone (mean over starts) "
          f"{paired_cell(nf, p, mean, mean)}, team {paired_cell(nf, p, team, team)}")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
