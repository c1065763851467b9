"""Before/after tables of an explorer option over `./sar bench team` rows, paired by seed (the
same world, starts and victim): BEFORE is a bench runs.jsonl without the option, AFTER one
with it (`--explore NAME=VALUE`), for any families, team sizes and strategies both hold.
Times censored at the limit (`experiments.paired`); the speed-up 1 -> 3 robots "after" uses
the AFTER file's lone robot when it has one.

    ./sar exec -- python docs/results/bench_team/option_ab.py BEFORE.jsonl AFTER.jsonl
"""

import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench_team/: shared helpers
from runs_log import mission_figures, paired_cell, read_rows

from sar_bringup.experiments.paired import paired_wilcoxon


def load(path: Path, with_option: bool) -> dict:
    """(family, robots, strategy, seed, scenario_robots) -> `mission_figures`, rows with (or
    without) explorer overrides only."""
    out = {}
    for r in read_rows(path):
        c, res = r["config"], r["result"]
        if res.get("error") or bool(c.get("explore")) != with_option:
            continue
        # the scenario is made for the run's largest team: rows of runs with other team
        # sizes have other worlds or victims and must not pair
        out[(c["family"], c["robots"], c["strategy"], r["seed"],
             c.get("scenario_robots"))] = mission_figures(r)
    return out


def main(before: Path, after: Path) -> None:
    B, A = load(before, False), load(after, True)
    keys = sorted(k for k in A if k in B)
    cells = sorted({k[:3] for k in keys})
    families = sorted({k[0] for k in keys})
    print(f"{len(keys)} pairs; option rows of {after}: "
          f"{sorted({str(r['config'].get('explore')) for r in read_rows(after)})}")
    print()
    print("| family | robots | strategy | pairs | time before -> after (median, s) | "
          "before / after time (median of pairs, n, Wilcoxon p) | redundant before -> after "
          "(median; p) | summed path before -> after (median, m) | timeouts before / after |")
    print("|---|---|---|---|---|---|---|---|---|")
    groups = [(c, [c[0]]) for c in cells] + [(("pooled", n, s), families)
                                             for n, s in sorted({c[1:] for c in cells})]
    for (fam, n, strategy), fams in groups:
        ks = [k for k in keys if k[0] in fams and k[1] == n and k[2] == strategy]
        if not ks:
            continue
        red = "-"
        if n > 1:
            p = paired_wilcoxon([B[k][2] for k in ks], [A[k][2] for k in ks],
                                [False] * len(ks), [False] * len(ks))["p"]
            red = (f"{statistics.median(B[k][2] for k in ks):.2f} -> "
                   f"{statistics.median(A[k][2] for k in ks):.2f} (p {p:.3f})")
        print(f"| {fam} | {n} | {strategy} | {len(ks)} | "
              f"{statistics.median(B[k][0] for k in ks):.1f} -> "
              f"{statistics.median(A[k][0] for k in ks):.1f} | {paired_cell(ks, ks, B, A)} | "
              f"{red} | {statistics.median(B[k][3] for k in ks):.0f} -> "
              f"{statistics.median(A[k][3] for k in ks):.0f} | "
              f"{sum(B[k][1] for k in ks)} / {sum(A[k][1] for k in ks)} |")
    print()
    print("| family | strategy | speed-up 1 -> 3 robots before (median of pairs, n, p) | after |")
    print("|---|---|---|---|")
    for fam, fams in [(f, [f]) for f in families] + [("pooled", families)]:
        for strategy in sorted({k[2] for k in keys}):
            team = [k for k in keys if k[0] in fams and k[1] == 3 and k[2] == strategy]
            if not team:
                continue
            lone = [(k[0], 1, k[2], k[3], k[4]) for k in team]
            lone_after = A if all(k in A for k in lone) else B
            print(f"| {fam} | {strategy} | {paired_cell(lone, team, B, B)} | "
                  f"{paired_cell(lone, team, lone_after, A)} |")


if __name__ == "__main__":
    main(Path(sys.argv[1]), Path(sys.argv[2]))
