"""Before/after table of the region progress clock (issue 17): paired by world, strategy and
seed; time to the victim censored at the limit; 'after/before' is the ratio per pair.

    ./sar exec -- python docs/results/bench_team/stuck_goal/compare.py  # the final rule
    ./sar exec -- python docs/results/bench_team/stuck_goal/compare.py first_rule  # first try
"""

import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from runs_log import censored_time, read_rows

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parents[1]


def rows(path: Path, world: str) -> dict:
    """(world, strategy, seed) -> (time censored at the limit, region timeouts or None)."""
    out = {}
    for r in read_rows(path):
        c, res = r["config"], r["result"]
        if c.get("robots") != 3 or c.get("family", world) != world:
            continue
        out[(world, c["strategy"], r["seed"])] = (censored_time(c, res),
                                                  res.get("region_timeouts"))
    return out


before = {**rows(RESULTS / "fig5_9_same_world/runs.jsonl", "same_world"),
          **rows(RESULTS / "bench_team/team_search/before/runs.jsonl", "rubble_0.7")}
sub = HERE / (sys.argv[1] if len(sys.argv) > 1 else ".")
after = {**rows(sub / "same_world_after/runs.jsonl", "same_world"),
         **rows(sub / "rubble_after/runs.jsonl", "rubble_0.7")}
print("| world | strategy | seed | time before / after (s) | after/before | region timeouts |")
print("|---|---|---|---|---|---|")
ratios: dict = {}
for key in sorted(after):
    if key not in before:
        continue
    tb, ta, fired = before[key][0], after[key][0], after[key][1]
    ratios.setdefault(key[1], []).append(ta / tb)
    ratios.setdefault("all", []).append(ta / tb)
    print(f"| {key[0]} | {key[1]} | {key[2]} | {tb:.1f} / {ta:.1f} | {ta / tb:.2f} | {fired} |")
print()
for name, r in ratios.items():
    worse = sum(x > 1.0 for x in r)
    print(f"{name}: n = {len(r)}, median after/before {statistics.median(r):.2f}, "
          f"worse in {worse}, better in {sum(x < 1.0 for x in r)}")
