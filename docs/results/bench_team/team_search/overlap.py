"""Overlap figures of traces made by `trace.py`: the share of each robot's path within the
victim sensor's range (3 m) of where a team mate had driven before, and how many of the
targets each robot chose lay there (a target = a goal more than 1.5 m, the explorer's
goal_keep_radius, from the previous one).

    python docs/results/bench_team/team_search/overlap.py TRACE.json ...
"""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from trace_files import chosen_targets, load_trace

RANGE, KEEP, PERIOD = 3.0, 1.5, 0.5   # search range, goal_keep_radius, path sampling (s)


def earlier_mate_near(paths: dict, r: str, i: int, xy) -> bool:
    for q, b in paths.items():
        k = min(i, len(b))
        if q != r and k and (np.hypot(*(b[:k] - np.asarray(xy)).T) < RANGE).any():
            return True
    return False


for fn in sys.argv[1:]:
    d = load_trace(fn)
    paths = {r: np.array(v) for r, v in d["paths"].items()}
    share = {r: np.mean([earlier_mate_near(paths, r, i, p) for i, p in enumerate(a)])
             for r, a in paths.items()}
    total, inside = 0, 0
    for rec, r, g in chosen_targets(d["trace"], paths, KEEP):
        total += 1
        inside += earlier_mate_near(paths, r, int(rec["t"] / PERIOD), g)
    res = d["result"]
    print(f"{fn}: {d['strategy']} seed {d['seed']} {d['explore'] or 'defaults'}: victim "
          f"{res['time_to_victim']} s, path {res['path_length_total']:.1f} m, redundant "
          f"{res['redundant_coverage']:.2f}; path near a mate's earlier path: "
          + ", ".join(f"{r} {v:.2f}" for r, v in share.items())
          + f"; targets there: {inside}/{total}")
