"""Trace one fig5_9_same_world mission (3 robots, in-process): every second each robot's
explorer state, goal and the team goals it holds (world frame), the ground-truth paths and the
mission's result, as JSON; then the overlap figures of `overlap`.

    ./sar exec -- python docs/results/bench_team/team_search/trace.py STRATEGY SEED OUT.json \
        ['{"team_search": true}']
"""

import json
import sys
import tempfile
from pathlib import Path

import numpy as np
from world import FIXED, same_world

from sar_bringup.mission_core import CoreMission
from sar_common.motion import compose

strategy, seed, out = sys.argv[1], int(sys.argv[2]), Path(sys.argv[3])
explore = json.loads(sys.argv[4]) if len(sys.argv) > 4 else {}
fixed = FIXED
with tempfile.TemporaryDirectory() as tmp:
    path = same_world(Path(tmp))
    m = CoreMission(path, strategy=strategy, comm=fixed["comm"], merge=True, seed=seed,
                    time_limit=fixed["time_limit"], particles=fixed["particles"],
                    overrides={"explore": explore} if explore else {})
    starts = {r: np.array([m.scenario.robot(r).x, m.scenario.robot(r).y,
                           m.scenario.robot(r).yaw]) for r in m.robot_ids}

    def world(r, xy):
        p = compose(starts[r], np.array([xy[0], xy[1], 0.0]))
        return [round(float(p[0]), 2), round(float(p[1]), 2)]

    trace, last = [], -1.0
    while m.step() == "running":
        if m.t - last >= 1.0:
            last = m.t
            rec = {"t": round(m.t, 1)}
            for r in m.robot_ids:
                e = m.explore[r].inputs.explorer
                rec[r] = {"state": e.state,
                          "goal": world(r, e.goal) if e.goal is not None else None,
                          "team": [world(r, g[:2]) for g in e._team_goals]}
            trace.append(rec)
    res = m.result()
    doc = {"strategy": strategy, "seed": seed, "explore": explore,
           "result": {k: res[k] for k in ("success", "time_to_victim", "reached_by",
                                          "path_length_total", "path_length_per_robot",
                                          "redundant_coverage", "leave_events", "sim_time")},
           "starts": {r: v.tolist() for r, v in starts.items()},
           "victim": [m.scenario.victims[0].x, m.scenario.victims[0].y],
           "trace": trace,
           "paths": {r: [[round(float(p[0]), 2), round(float(p[1]), 2)]
                         for p in m.monitor.robots[r].trajectory] for r in m.robot_ids}}
out.write_text(json.dumps(doc))
print(strategy, seed, res["time_to_victim"], res["path_length_total"], res["redundant_coverage"])
