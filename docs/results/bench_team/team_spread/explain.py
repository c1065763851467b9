"""Figures of a `why.py` record: per robot, the free cells its own map newly held and how many
of them a team mate's map already held (re-mapped ground), and the goals it chose (a goal
counts once per target: a new one farther than 1.5 m from the last), how many lay within 3 m
of where a team mate had driven before (its recorded poses, every 2 s).

    python docs/results/bench_team/team_spread/explain.py WHY.json[.gz] ...
"""

import gzip
import json
import sys

import numpy as np

for path in sys.argv[1:]:
    opener = gzip.open if path.endswith(".gz") else open
    with opener(path, "rt") as f:
        d = json.load(f)
    steps = d["steps"]
    ids = [k for k, v in steps[0].items() if isinstance(v, dict)]
    trail = {r: [] for r in ids}
    last = {r: None for r in ids}
    new = {r: 0 for r in ids}
    red = {r: 0 for r in ids}
    goals = {r: 0 for r in ids}
    near = {r: 0 for r in ids}
    for s in steps:
        for r in ids:
            x = s[r]
            new[r] += x["new"]
            red[r] += x["new_redundant"]
            g = x["goal"]
            if g is not None and (last[r] is None or
                                  np.hypot(g[0] - last[r][0], g[1] - last[r][1]) > 1.5):
                goals[r] += 1
                mates = [p for q in ids if q != r for p in trail[q]]
                if mates:
                    m = np.asarray(mates)
                    near[r] += bool(np.hypot(m[:, 0] - g[0], m[:, 1] - g[1]).min() < 3.0)
            if g is not None:
                last[r] = g
        for r in ids:
            if s[r]["pose"] is not None:
                trail[r].append(s[r]["pose"])
    res = d["result"]
    print(f"{path}: seed {d['seed']} {d['strategy']} {d['explore'] or 'baseline'}: "
          f"{res['time_to_victim']} s, redundant {res['redundant_coverage']:.2f}")
    for r in ids:
        print(f"  {r}: mapped {new[r]} free cells, {red[r]} ({red[r] / max(new[r], 1):.0%}) "
              f"already in a team mate's map; {goals[r]} goals, {near[r]} within 3 m of a "
              f"team mate's path")
    tn, tr = sum(new.values()), sum(red.values())
    tg, tk = sum(goals.values()), sum(near.values())
    print(f"  team: {tr} of {tn} ({tr / max(tn, 1):.0%}) re-mapped; {tk} of {tg} goals "
          f"({tk / max(tg, 1):.0%}) within 3 m of a team mate's path")
