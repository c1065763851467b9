"""A coordination arm against the default teams, on every family: three-robot percolator teams
of an ARM runs.jsonl (another `coordination`, or `--explore` overrides) paired by (family,
seed) with the default teams of a `--lone-start all` folder (BASE), whose lone robots give the
1 -> 3 figures (mean over the three starts, as the bench pairs them) and the team against its
best lone robot (above 1: what sharing added).

    ./sar exec -- python docs/results/bench_team/coordination_all/compare.py BASE.jsonl ARM.jsonl
"""

from __future__ import annotations

import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from runs_log import censored_time, family_groups, paired_cell, read_rows


def _figures(row: dict) -> tuple[float, bool, float]:
    c, res = row["config"], row["result"]
    return (censored_time(c, res), not res["success"], float(res["redundant_coverage"]))


def load(base: Path, arm: Path) -> tuple[dict, dict, dict, dict, str]:
    """(default teams, arm teams, lone mean over starts, best lone start) by (family, seed),
    and the arm's label."""
    team, lone = {}, {}
    for r in read_rows(base):
        c = r["config"]
        if c["strategy"] != "percolator" or r["result"].get("error") or c.get("explore"):
            continue
        key = (c["family"], int(r["seed"]))
        if c["robots"] == 1:
            lone.setdefault(key, []).append(_figures(r))
        elif c.get("coordination") == "utility_reduction":
            team[key] = _figures(r)
    arm_team, labels = {}, set()
    for r in read_rows(arm):
        c = r["config"]
        if c["robots"] == 3 and c["strategy"] == "percolator" and not r["result"].get("error"):
            arm_team[(c["family"], int(r["seed"]))] = _figures(r)
            labels.add(f"{c.get('coordination')} {c.get('explore') or ''}".strip())
    mean, best = {}, {}
    for key, ts in lone.items():
        if len(ts) == 3:  # a lone mission from each start
            mean[key] = (sum(t for t, _, _ in ts) / 3, any(c for _, c, _ in ts))
            best[key] = min(ts)[:2]
    return team, arm_team, mean, best, " / ".join(sorted(labels))


def main(base: Path, arm: Path) -> None:
    team, arm_team, mean, best, label = load(base, arm)
    keys = sorted(k for k in arm_team if k in team)
    print(f"arm: {label}; {len(keys)} seeds with both teams\n")
    print("| family | seeds | default / arm time (median of pairs, n, Wilcoxon p) | redundant "
          "default -> arm (median) | 1 -> 3 default | 1 -> 3 arm | best lone / default | "
          "best lone / arm | timeouts default / arm |")
    print("|---|---|---|---|---|---|---|---|---|")
    for fam, ks in family_groups(keys):
        print(f"| {fam} | {len(ks)} | {paired_cell(ks, ks, team, arm_team)} | "
              f"{statistics.median(team[k][2] for k in ks):.2f} -> "
              f"{statistics.median(arm_team[k][2] for k in ks):.2f} | "
              f"{paired_cell(ks, ks, mean, team)} | {paired_cell(ks, ks, mean, arm_team)} | "
              f"{paired_cell(ks, ks, best, team)} | {paired_cell(ks, ks, best, arm_team)} | "
              f"{sum(team[k][1] for k in ks)} / {sum(arm_team[k][1] for k in ks)} |")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
