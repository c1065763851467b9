"""Trace one mission of an experiment's runs.jsonl (the in-process runner repeats the row):
every second each robot's true pose, explorer state and goal (world frame), and what its
decision map says of the victim's cell -- unknown / free / occupied, searched by its own
victim sensor or not, a goal candidate ("unsearched" in the search grid) or not, the team
coverage there -- as JSON, plus the result against the row's.

    ./sar exec -- python docs/results/bench_team/team_repeats/trace_row.py RUNS.jsonl SEED \
        ROBOTS STRATEGY OUT.json ['{"explorer_param": value}']
"""

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from runs_log import replay_args
from tracing import RESULT_KEYS, each_second, ground_paths, start_poses, to_world

from sar_bringup.mission_core import core_mission_from_config
from sar_common.motion import compose, inverse

seed, robots, strategy, out, explore, row, config = replay_args(sys.argv[1:])
with tempfile.TemporaryDirectory() as tmp:
    m = core_mission_from_config(config, seed, Path(tmp))
    starts = start_poses(m)
    vic = np.array([m.scenario.victims[0].x, m.scenario.victims[0].y, 0.0])

    def world(r, xy):
        return to_world(starts[r], xy)

    def victim_view(r, e):
        """What robot r's decision map says of the victim's cell."""
        chosen = e._decision_map(m.t)
        if chosen is None:
            return None
        occ, meta, _ = chosen
        v = compose(inverse(starts[r]), vic)
        row_, col = (int(k) for k in meta.world_to_cell(v[0], v[1]))
        if not (0 <= row_ < occ.shape[0] and 0 <= col < occ.shape[1]):
            return "off"
        val = int(occ[row_, col])
        goal_occ = e._search_grid(occ, meta)
        covered = e._search.mask_for(meta, occ.shape) if e._search is not None else None
        return {"occ": val, "unsearched": bool(goal_occ[row_, col] < 0 and val >= 0),
                "covered_own": bool(covered[row_, col]) if covered is not None else None}

    trace = []
    for t in each_second(m):
        rec = {"t": t}
        for r in m.robot_ids:
            e = m.explore[r].inputs.explorer
            gt = m.monitor.robots[r].trajectory
            rec[r] = {"state": e.state,
                      "pose": [round(float(gt[-1][0]), 2), round(float(gt[-1][1]), 2)]
                      if len(gt) else None,
                      "goal": world(r, e.goal) if e.goal is not None else None,
                      "team": [world(r, g[:2]) + [round(float(g[2]), 1)]
                               for g in e._team_goals],
                      "victim": victim_view(r, e)}
        trace.append(rec)
    res = m.result()
    doc = {"config": config, "seed": seed, "explore": explore,
           "row": {k: row["result"].get(k) for k in RESULT_KEYS},
           "result": {k: res[k] for k in RESULT_KEYS},
           "starts": {r: v.tolist() for r, v in starts.items()},
           "victim": vic[:2].tolist(), "trace": trace, "paths": ground_paths(m)}
out.write_text(json.dumps(doc))
print(seed, robots, strategy, explore, "time", res["time_to_victim"], "row",
      row["result"]["time_to_victim"], "path", round(res["path_length_total"], 1),
      "redundant", round(res["redundant_coverage"], 2))
