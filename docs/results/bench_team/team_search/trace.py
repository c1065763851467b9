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

from world import FIXED, same_world

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from tracing import RESULT_KEYS, each_second, ground_paths, start_poses, to_world

from sar_bringup.mission_core import CoreMission

strategy, seed, out = sys.argv[1], int(sys.argv[2]), Path(sys.argv[3])
explore = json.loads(sys.argv[4]) if len(sys.argv) > 4 else {}
fixed = FIXED
with tempfile.TemporaryDirectory() as tmp:
    path = same_world(Path(tmp))
    m = CoreMission(path, strategy=strategy, comm=fixed["comm"], merge=True, seed=seed,
                    time_limit=fixed["time_limit"], particles=fixed["particles"],
                    overrides={"explore": explore} if explore else {})
    starts = start_poses(m)

    def world(r, xy):
        return to_world(starts[r], xy)

    trace = []
    for t in each_second(m):
        rec = {"t": t}
        for r in m.robot_ids:
            e = m.explore[r].inputs.explorer
            rec[r] = {"state": e.state,
                      "goal": world(r, e.goal) if e.goal is not None else None,
                      "team": [world(r, g[:2]) for g in e._team_goals]}
        trace.append(rec)
    res = m.result()
    doc = {"strategy": strategy, "seed": seed, "explore": explore,
           "result": {k: res[k] for k in RESULT_KEYS},
           "starts": {r: v.tolist() for r, v in starts.items()},
           "victim": [m.scenario.victims[0].x, m.scenario.victims[0].y],
           "trace": trace, "paths": ground_paths(m)}
out.write_text(json.dumps(doc))
print(strategy, seed, res["time_to_victim"], res["path_length_total"], res["redundant_coverage"])
