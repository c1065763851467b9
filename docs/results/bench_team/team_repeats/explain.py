"""Read traces of `trace_row.py`: where the team's first robot leaves the lone robot's path,
and the victim cell as each robot's decision map holds it over time.

    python docs/results/bench_team/team_repeats/explain.py LONE.json TEAM.json [EVERY_S]
"""

import gzip
import json
import sys

import numpy as np

lone, team = (json.load(gzip.open(f, "rt") if f.endswith(".gz") else open(f))
              for f in sys.argv[1:3])
every = float(sys.argv[3]) if len(sys.argv) > 3 else 5.0
a, b = np.array(lone["paths"]["r1"]), np.array(team["paths"]["r1"])
n = min(len(a), len(b))
d = np.hypot(*(a[:n] - b[:n]).T)
split = int(np.argmax(d > 1.0)) if (d > 1.0).any() else n
print(f"victim {team['victim']}; lone r1 {lone['result']['time_to_victim']} s; team "
      f"{team['result']['time_to_victim']} s by {team['result']['reached_by']}, redundant "
      f"{team['result']['redundant_coverage']:.2f}")
print(f"team r1 leaves lone r1's path (> 1 m apart) at t = {split * 0.5:.1f} s, at "
      f"{b[min(split, len(b) - 1)].tolist()} (lone {a[min(split, len(a) - 1)].tolist()})")
vic = np.array(team["victim"])
last = -1e9
for rec in team["trace"]:
    if rec["t"] - last < every:
        continue
    last = rec["t"]
    parts = []
    for r in team["paths"]:
        s = rec[r]
        v = s["victim"]
        dv = np.hypot(*(np.array(s["pose"]) - vic)) if s["pose"] else np.nan
        vv = "-" if v is None else (v if isinstance(v, str) else
                                    f"occ{v['occ']}{' U' if v['unsearched'] else ''}"
                                    f"{' C' if v['covered_own'] else ''}")
        parts.append(f"{r} {s['state'][:4]} at {s['pose']} d{dv:.1f} goal {s['goal']} v[{vv}]")
    print(f"{rec['t']:6.1f} " + " | ".join(parts))
