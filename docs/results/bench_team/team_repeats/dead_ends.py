"""From a trace of `trace_row.py`: the spots robots stood at (within goal_keep_radius, 1.5 m)
and left for a new target (`coordination.left_claims`' rule, on the 1 s trace), and how many
later targets of a team mate lay within the blacklist radius (0.5 m) of such a spot within the
blacklist timeout (60 s) -- what `share_dead_ends` would have blacklisted.

    python docs/results/bench_team/team_repeats/dead_ends.py TRACE.json[.gz] ...
"""

import gzip
import json
import sys

import numpy as np

NEAR, RADIUS, TIMEOUT = 1.5, 0.5, 60.0

for fn in sys.argv[1:]:
    d = json.load(gzip.open(fn, "rt") if fn.endswith(".gz") else open(fn))
    robots = list(d["paths"])
    prev, spots, targets = {}, [], []
    for rec in d["trace"]:
        for r in robots:
            g, pose = rec[r]["goal"], rec[r].get("pose")
            p = prev.get(r)
            if g is not None:
                prev[r] = g
            if p is None or (g is not None and np.hypot(g[0] - p[0], g[1] - p[1]) <= NEAR):
                continue
            if g is not None:
                targets.append((rec["t"], r, g))
            if pose is not None and np.hypot(pose[0] - p[0], pose[1] - p[1]) <= NEAR:
                spots.append((rec["t"], r, p))
    hit = sum(any(r0 != r and 0 <= t - t0 <= TIMEOUT and
                  np.hypot(g[0] - s[0], g[1] - s[1]) < RADIUS for t0, r0, s in spots)
              for t, r, g in targets)
    print(f"{fn}: {len(targets)} targets, {len(spots)} spots left after standing at them, "
          f"{hit} targets a team mate chose within {RADIUS} m of such a spot within "
          f"{TIMEOUT:.0f} s")
