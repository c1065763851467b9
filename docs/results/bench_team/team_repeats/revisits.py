"""Targets chosen again: how many of the targets robots chose (a goal more than 1.5 m from the
robot's previous one) lie within 0.5 m (the blacklist radius) of a target some robot chose
at least 20 s before (its own: `self`, a team mate's: `mate`), and the time between.

    python docs/results/bench_team/team_repeats/revisits.py TRACE.json[.gz] ...
"""

import gzip
import json
import sys

import numpy as np

KEEP, NEAR, GAP = 1.5, 0.5, 20.0

for fn in sys.argv[1:]:
    d = json.load(gzip.open(fn, "rt") if fn.endswith(".gz") else open(fn))
    robots = [r for r in d["paths"]]
    prev, chosen = {}, []      # (t, robot, xy)
    for rec in d["trace"]:
        for r in robots:
            g = rec[r]["goal"]
            if g is None:
                continue
            p = prev.get(r)
            prev[r] = g
            if p is not None and np.hypot(g[0] - p[0], g[1] - p[1]) < KEEP:
                continue
            chosen.append((rec["t"], r, np.array(g)))
    own = mate = 0
    for i, (t, r, g) in enumerate(chosen):
        earlier = [(t0, r0) for t0, r0, g0 in chosen[:i]
                   if t - t0 >= GAP and np.hypot(*(g - g0)) < NEAR]
        if any(r0 == r for _, r0 in earlier):
            own += 1
        elif earlier:
            mate += 1
    res = d["result"]
    print(f"{fn}: victim {res['time_to_victim']} s, redundant {res['redundant_coverage']:.2f}; "
          f"{len(chosen)} targets, {own} again after >= {GAP:.0f} s (own earlier target), "
          f"{mate} a team mate's earlier target")
