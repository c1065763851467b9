"""Before/after tables of `share_dead_ends` + `blacklist_growth` (issue 17). Each source is
LABEL:BEFORE:AFTER, two runs.jsonl files of the same missions without and with the two
explorer parameters (`./sar bench team` rows carry their family; experiment rows take LABEL);
pairs by family, strategy, robots and seed; times censored at the limit
(`experiments.paired`). Default: the three runs of this folder.

    ./sar exec -- python docs/results/bench_team/team_repeats/compare.py [LABEL:BEFORE:AFTER ...]
"""

import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from runs_log import mission_figures, read_rows

from sar_bringup.experiments.paired import paired_ratio, paired_wilcoxon

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parents[1]
SOURCES = sys.argv[1:] or [
    f"worlds:{RESULTS / 'fig5_9_worlds/runs.jsonl'}:{HERE / 'fig5_9_worlds_after/runs.jsonl'}",
    f"same_world:{RESULTS / 'fig5_9_same_world/runs.jsonl'}:"
    f"{HERE / 'fig5_9_same_world_after/runs.jsonl'}",
    f"size15:{HERE / 'size15_before/runs.jsonl'}:{HERE / 'size15_after/runs.jsonl'}"]


def load(path: Path, label: str) -> dict:
    """(family, strategy, robots, seed) -> (censored time, timed out, redundant, path)."""
    out = {}
    for r in read_rows(path):
        c, res = r["config"], r["result"]
        if res.get("error") or c["robots"] not in (1, 3):
            continue
        out[(c.get("family", label), c["strategy"], c["robots"], r["seed"])] = mission_figures(r)
    return out


B, A = {}, {}
for source in SOURCES:
    label, before, after = source.split(":")
    b, a = load(Path(before), label), load(Path(after), label)
    B.update({k: v for k, v in b.items() if k in a})   # only missions run in both
    A.update({k: v for k, v in a.items() if k in b})


def compare(keys_a, keys_b, sa, sb):
    """Paired ratio a/b and Wilcoxon over the keys present in both sources."""
    pairs = [(ka, kb) for ka, kb in zip(keys_a, keys_b, strict=True) if ka in sa and kb in sb]
    if not pairs:
        return None
    ta = [sa[k][0] for k, _ in pairs]
    tb = [sb[k][0] for _, k in pairs]
    ca = [sa[k][1] for k, _ in pairs]
    cb = [sb[k][1] for _, k in pairs]
    return paired_ratio(ta, tb, ca, cb), paired_wilcoxon(ta, tb, ca, cb), len(pairs)


def fmt(res):
    if res is None:
        return "-"
    ratio, test, n = res
    return f"{ratio['median_ratio']:.2f} ({n}, p {test['p']:.3f})"


families = sorted({k[0] for k in A})
strategies = ("percolator", "nearest_frontier")
print("| family | strategy | pairs | time 3 robots before -> after (median, s) | "
      "before/after time, 3 robots (median of pairs, n, p) | redundant at 3, before -> after "
      "(median) | speed-up 1 -> 3 robots before | after |")
print("|---|---|---|---|---|---|---|---|")
pooled: dict = {}
groups = {f: [f] for f in families}
groups["25 m (worlds, same_world)"] = [f for f in families if f in ("worlds", "same_world")]
groups["15 m bench families"] = [f for f in families if f not in ("worlds", "same_world")]
groups["all"] = families
for fam, fams in groups.items():
    for st in strategies:
        seeds = sorted({k[3] for k in A if k[0] in fams and k[1] == st and k[2] == 3
                        and k in B})
        keys3 = [(f, st, 3, s) for f in fams for s in seeds if (f, st, 3, s) in A
                 and (f, st, 3, s) in B]
        if not keys3:
            continue
        team = compare(keys3, keys3, B, A)
        keys1 = [(k[0], st, 1, k[3]) for k in keys3]
        sp_b = compare(keys1, keys3, B, B)
        sp_a = compare(keys1, keys3, A, A)
        tb = statistics.median(B[k][0] for k in keys3)
        ta = statistics.median(A[k][0] for k in keys3)
        rb = statistics.median(B[k][2] for k in keys3)
        ra = statistics.median(A[k][2] for k in keys3)
        print(f"| {fam} | {st} | {len(keys3)} | {tb:.1f} -> {ta:.1f} | {fmt(team)} | "
              f"{rb:.2f} -> {ra:.2f} | {fmt(sp_b)} | {fmt(sp_a)} |")
        if fam == "all":
            pooled[st] = keys3
print()
# percolator against nearest frontier at 3 robots, each arm
for name, src in (("before", B), ("after", A)):
    nf = [(k[0], "nearest_frontier", 3, k[3]) for k in pooled.get("percolator", [])]
    pc = [(k[0], "percolator", 3, k[3]) for k in pooled.get("percolator", [])]
    print(f"NF / percolator time, 3 robots, {name}: {fmt(compare(nf, pc, src, src))}")
print()
print("| family | strategy | seed | time 3 robots before / after (s) | redundant before / after |"
      " time 1 robot before / after (s) |")
print("|---|---|---|---|---|---|")
for k in sorted(k for k in A if k[2] == 3 and k in B):
    k1 = (k[0], k[1], 1, k[3])
    lone = f"{B[k1][0]:.1f} / {A[k1][0]:.1f}" if k1 in A and k1 in B else "-"
    print(f"| {k[0]} | {k[1]} | {k[3]} | {B[k][0]:.1f} / {A[k][0]:.1f} | "
          f"{B[k][2]:.2f} / {A[k][2]:.2f} | {lone} |")
red = [(B[k][2], A[k][2]) for k in A if k[2] == 3 and k in B]
if red:
    b, a = np.array(red).T
    print(f"\nredundant coverage at 3 robots, all pairs: median {np.median(b):.2f} -> "
          f"{np.median(a):.2f}; <= 0.20 in {int((b <= 0.2).sum())} -> {int((a <= 0.2).sum())} "
          f"of {len(red)}")
