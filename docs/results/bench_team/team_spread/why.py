"""Where a 3-robot mission's redundant coverage comes from: replay a runs.jsonl row
(`mission_core.core_mission_from_config`, which repeats it) and every 2 s of sim time count,
per robot, the free world cells its own map newly holds that a team mate's own map already
held (the monitor's redundant-coverage measure, attributed to the robot that re-mapped them),
together with that robot's goal, whether its decision map was the merged one, and whether its
goal lay in ground a team mate had already mapped, and how far from the robot's start.

    ./sar exec -- python docs/results/bench_team/team_spread/why.py RUNS.jsonl SEED ROBOTS \
        STRATEGY OUT.json ['{"explorer_param": value}']
"""

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from runs_log import replay_args
from tracing import RESULT_KEYS, start_poses, to_world

from sar_bringup.mission import metrics as mm
from sar_bringup.mission_core import core_mission_from_config

seed, robots, strategy, out, explore, row, config = replay_args(sys.argv[1:])
with tempfile.TemporaryDirectory() as tmp:
    m = core_mission_from_config(config, seed, Path(tmp))
    starts = start_poses(m)
    mon = m.monitor
    prev = {r: None for r in m.robot_ids}
    steps = []
    last = -2.0
    while m.step() == "running":
        if m.t - last < 2.0:
            continue
        last = m.t
        if mon.world is None:
            continue
        occ, meta = mon.world
        free = occ == 0
        known = {}
        for r in m.robot_ids:
            rec = mon.robots[r]
            if rec.map is None or rec.start is None:
                known[r] = np.zeros(occ.shape, bool)
            else:
                known[r] = mm.map_known_in_world(rec.map[0], rec.map[1], rec.start, meta,
                                                 occ.shape) & free
        rec_t = {"t": round(m.t, 1), "redundant": round(float(mon.cov.redundant), 3)}
        for r in m.robot_ids:
            others = np.zeros(occ.shape, bool)
            for q in m.robot_ids:
                if q != r:
                    others |= known[q] if prev[q] is None else (known[q] | prev[q])
            new = known[r] & ~(prev[r] if prev[r] is not None else np.zeros_like(known[r]))
            e = m.explore[r].inputs.explorer
            goal = to_world(starts[r], e.goal) if e.goal is not None else None
            goal_in_mate = None
            if goal is not None:
                gr, gc = meta.world_to_cell(goal[0], goal[1])
                gr, gc = int(gr), int(gc)
                if 0 <= gr < occ.shape[0] and 0 <= gc < occ.shape[1]:
                    k = 10   # 1 m around the goal
                    win = others[max(0, gr - k):gr + k + 1, max(0, gc - k):gc + k + 1]
                    goal_in_mate = round(float(win.mean()), 2)
            chosen = e._decision_map(m.t)
            gt = mon.robots[r].trajectory
            rec_t[r] = {"new": int(new.sum()), "new_redundant": int((new & others).sum()),
                        "state": e.state, "goal": goal, "goal_in_mate": goal_in_mate,
                        "merged": bool(chosen[2]) if chosen is not None else None,
                        "pose": [round(float(gt[-1][0]), 2), round(float(gt[-1][1]), 2)]
                        if len(gt) else None}
        steps.append(rec_t)
        prev = known
    res = m.result()
    stats = {r: m.explore[r].inputs.explorer.stats for r in m.robot_ids}
doc = {"stats": stats, "seed": seed, "robots": robots, "strategy": strategy, "explore": explore,
       "row": {k: row["result"].get(k) for k in RESULT_KEYS},
       "result": {k: res[k] for k in RESULT_KEYS}, "steps": steps}
out.write_text(json.dumps(doc))
print(seed, robots, strategy, explore, "time", res["time_to_victim"], "row",
      row["result"]["time_to_victim"], "redundant", round(res["redundant_coverage"], 2))
