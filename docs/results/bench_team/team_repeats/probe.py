"""Stop a runs.jsonl mission at sim time T and show, for one robot, the goal candidates its
explorer weighs on its decision map (own map over the merged one) and on its own map alone:
the best five by score, with cost, gain, team coverage, in the world frame.

    ./sar exec -- python docs/results/bench_team/team_repeats/probe.py RUNS.jsonl SEED ROBOTS \
        STRATEGY ROBOT T1[,T2,...] ['{"explorer_param": value}']
"""

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from runs_log import find_row
from tracing import start_poses, to_world

from sar_bringup.mission_core import core_mission_from_config
from sar_explore.path_cost import near_cost
from sar_explore.utility import utility

runs, seed, robots, strategy, rid = (Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]),
                                     sys.argv[4], sys.argv[5])
times = [float(v) for v in sys.argv[6].split(",")]
explore = json.loads(sys.argv[7]) if len(sys.argv) > 7 else {}
row = find_row(runs, seed, robots, strategy)
config = dict(row["config"])
if explore:
    config["overrides"] = {"explore": explore}


def show(e, occ, meta, pose, label, world):
    r, c = meta.world_to_cell(pose[0], pose[1])
    grid, fld = e._field(occ, meta, (int(r), int(c)))
    e._cache = {}
    reach = near_cost(fld, e.cfg.frontier_reach, meta.resolution)
    goal_occ, gain_map = e._goal_grids(occ, meta)
    cand = e._candidates(m.t, pose, occ, meta, reach, fld, goal_occ, gain_map)
    if cand is None:
        print(f"  {label}: no candidates")
        return
    if e.cfg.strategy == "nearest_frontier":
        score = -cand.cost
    else:
        score = utility(cand.gain, cand.cost, e.cfg.weights, cand.coverage)
    order = np.argsort(-score, kind="stable")[:5]
    print(f"  {label}: {len(score)} candidates")
    for i in order:
        cov = cand.coverage[i] if cand.coverage is not None else 0.0
        print(f"    {world(cand.xy[i])} score {score[i]:8.1f} cost {cand.cost[i]:5.1f} gain "
              f"{cand.gain[i]:6.1f} cov {cov:.2f}")


with tempfile.TemporaryDirectory() as tmp:
    m = core_mission_from_config(config, seed, Path(tmp))
    starts = start_poses(m)

    def world(xy):
        return to_world(starts[rid], xy)

    for T in times:
        while m.t < T and m.step() == "running":
            pass
        e = m.explore[rid].inputs.explorer
        pose = e._last_pose
        print(f"t {m.t:.1f} {rid} at {world(pose[:2])} state {e.state} goal "
              f"{world(e.goal) if e.goal else None} team goals "
              f"{[world(g[:2]) for g in e._team_goals]}")
        occ, meta, glob = e._decision_map(m.t)
        show(e, occ, meta, pose, f"decision map (merged: {glob})", world)
        own = e._own
        saved = e._global
        e._global = None
        show(e, own[0], own[1], pose, "own map", world)
        e._global = saved
