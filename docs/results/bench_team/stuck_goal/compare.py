"""Before/after table of the region progress clock (issue 17): paired by world, strategy and
seed; time to the victim censored at the limit; 'after/before' is the ratio per pair.

    ./sar exec -- python docs/results/bench_team/stuck_goal/compare.py  # the final rule
    ./sar exec -- python docs/results/bench_team/stuck_goal/compare.py first_rule  # first try
"""

import json
import math
import statistics
import sys
from pathlib import Path

from sar_bringup.experiments.paired import censored_times

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parents[1]


def rows(path: Path, world: str) -> dict:
    """(world, strategy, seed) -> (time censored at the limit, region timeouts or None)."""
    out = {}
    if not path.is_file():
        return out
    for line in path.read_text().splitlines():
        r = json.loads(line)
        c, res = r["config"], r["result"]
        if c.get("robots") != 3 or c.get("family", world) != world:
            continue
        t = res["time_to_victim"]
        (t,) = censored_times([math.nan if t is None else t], [bool(res["success"])],
                              float(c["time_limit"]))
        out[(world, c["strategy"], r["seed"])] = (float(t), res.get("region_timeouts"))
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
