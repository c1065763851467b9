"""What kind of frontier a 3-robot percolator mission's robot is heading for at times T: the
laser frontier cells of its decision map (merged map with its own over it) and the frontier
cells only the search coverage adds, within 0.3 m of its goal and on the whole map.

    ./sar exec -- python docs/results/bench_team/team_spread/probe_kind.py RUNS.jsonl SEED \
        ROBOT T1[,T2,...]
"""

import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from runs_log import find_row
from tracing import start_poses, to_world

from sar_bringup.mission_core import core_mission_from_config
from sar_explore.frontiers import frontier_mask

runs, seed, rid = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
times = [float(v) for v in sys.argv[4].split(",")]
row = find_row(runs, seed, 3, "percolator")
config = dict(row["config"])
with tempfile.TemporaryDirectory() as tmp:
    m = core_mission_from_config(config, seed, Path(tmp))
    starts = start_poses(m)
    for T in times:
        while m.t < T and m.step() == "running":
            pass
        e = m.explore[rid].inputs.explorer
        occ, meta, glob = e._decision_map(m.t)
        goal_occ = e._search_grid(occ, meta)
        lf = frontier_mask(occ, e.cfg.free_below, e.cfg.occupied_from)
        sf = frontier_mask(goal_occ, e.cfg.free_below, e.cfg.occupied_from) & ~lf
        if e.goal is None:
            print(T, "no goal")
            continue
        gr, gc = (int(v) for v in meta.world_to_cell(*e.goal))
        near = np.s_[gr - 3:gr + 4, gc - 3:gc + 4]
        print(f"t {m.t:.1f} {rid} goal {to_world(starts[rid], e.goal)} "
              f"laser-frontier near {int(lf[near].sum())} "
              f"search-frontier near {int(sf[near].sum())} merged {glob} "
              f"all laser frontier cells {int(lf.sum())} search-only {int(sf.sum())} "
              f"unsearched-known cells {int(((goal_occ < 0) & (occ >= 0)).sum())}")
