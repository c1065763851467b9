"""Before/after tables of `mate_wake_radius` (issue 17), 3-robot percolator teams, paired by
seed. Sources LABEL:BEFORE:AFTER (runs.jsonl files; `./sar bench team` rows carry their
family, experiment rows take LABEL); default: this folder's three families against the
committed rows of the figures. Times censored at the limit (`experiments.paired`). A lone
robot has no team mate, so the rule cannot change it: the speed-up 1 -> 3 robots "after" uses
the BEFORE file's lone robot of the same seed.

    ./sar exec -- python docs/results/bench_team/team_spread/compare.py [v2 | L:BEFORE:AFTER ...]

"v2": the default sources with the after-rows of the second version (own target exempt).
"""

import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from runs_log import mission_figures, paired_cell, read_rows

from sar_bringup.experiments.paired import paired_wilcoxon

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parents[1]
V = "" if len(sys.argv) < 2 or sys.argv[1] != "v2" else "v2_"
SOURCES = [a for a in sys.argv[1:] if a != "v2"] or [
    f"same_world:{RESULTS / 'fig5_9_same_world/runs.jsonl'}:{HERE / f'{V}same_world/runs.jsonl'}",
    f"worlds:{RESULTS / 'fig5_9_worlds/runs.jsonl'}:{HERE / f'{V}worlds/runs.jsonl'}",
    f"willow_garage:{HERE / 'willow_before/runs.jsonl'}:{HERE / 'willow_after/runs.jsonl'}",
    f"fetch_office:{HERE / 'fetch_before/runs.jsonl'}:{HERE / f'{V}fetch_after/runs.jsonl'}"]
STRATEGY = "percolator"


def load(path: Path, label: str) -> dict:
    """(family, robots, seed) -> (censored time, timed out, redundant, path), percolator."""
    out = {}
    for r in read_rows(path):
        c, res = r["config"], r["result"]
        if res.get("error") or c["strategy"] != STRATEGY:
            continue
        out[(c.get("family", label), c["robots"], r["seed"])] = mission_figures(r)
    return out


B, A = {}, {}
for source in SOURCES:
    label, before, after = source.split(":")
    b, a = load(Path(before), label), load(Path(after), label)
    B.update(b)
    A.update({k: v for k, v in a.items() if k in b and k[1] == 3})


def redundancy_test(keys):
    args = ([B[k][2] for k in keys], [A[k][2] for k in keys], [False] * len(keys),
            [False] * len(keys))
    return paired_wilcoxon(*args)["p"]


families = [s.split(":")[0] for s in SOURCES]
groups = {f: [f] for f in families}
groups["pooled"] = families
print("| family | pairs | time 3 robots before -> after (median, s) | before / after time "
      "(median of pairs, n, Wilcoxon p) | redundant before -> after (median; Wilcoxon p) | "
      "summed path before -> after (median, m) | speed-up 1 -> 3 before | after |")
print("|---|---|---|---|---|---|---|---|")
for name, fams in groups.items():
    keys = sorted(k for k in A if k[0] in fams)
    if not keys:
        continue
    lone = [(k[0], 1, k[2]) for k in keys]
    print(f"| {name} | {len(keys)} | {statistics.median(B[k][0] for k in keys):.1f} -> "
          f"{statistics.median(A[k][0] for k in keys):.1f} | {paired_cell(keys, keys, B, A)} | "
          f"{statistics.median(B[k][2] for k in keys):.2f} -> "
          f"{statistics.median(A[k][2] for k in keys):.2f} (p {redundancy_test(keys):.3f}) | "
          f"{statistics.median(B[k][3] for k in keys):.0f} -> "
          f"{statistics.median(A[k][3] for k in keys):.0f} | {paired_cell(lone, keys, B, B)} | "
          f"{paired_cell(lone, keys, B, A)} |")
print()
print("| family | seed | time 3 robots before / after (s) | redundant before / after | "
      "summed path before / after (m) | 1 robot (s) |")
print("|---|---|---|---|---|---|")
for k in sorted(A):
    k1 = (k[0], 1, k[2])
    lone = f"{B[k1][0]:.1f}" if k1 in B else "-"
    t = lambda v: f"{v[0]:.1f}" + (" (timeout)" if v[1] else "")  # noqa: E731
    print(f"| {k[0]} | {k[2]} | {t(B[k])} / {t(A[k])} | {B[k][2]:.2f} / {A[k][2]:.2f} | "
          f"{B[k][3]:.0f} / {A[k][3]:.0f} | {lone} |")
