"""Targets chosen again: how many of the targets robots chose (a goal more than 1.5 m from the
robot's previous one) lie within 0.5 m (the blacklist radius) of a target some robot chose
at least 20 s before (its own: `self`, a team mate's: `mate`), and the time between.

    python docs/results/bench_team/team_repeats/revisits.py TRACE.json[.gz] ...
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from trace_files import chosen_targets, load_trace

KEEP, NEAR, GAP = 1.5, 0.5, 20.0

for fn in sys.argv[1:]:
    d = load_trace(fn)
    chosen = [(rec["t"], r, np.array(g))      # (t, robot, xy)
              for rec, r, g in chosen_targets(d["trace"], d["paths"], KEEP)]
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
