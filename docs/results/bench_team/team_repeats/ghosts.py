"""Team mates mapped as obstacles: stop a runs.jsonl mission at the times given and count, per
robot, the occupied cells of its decision map (own over merged) that are free in the true
world by more than 0.2 m ("ghosts"), and how many of them lie within 0.5 m of a team mate's
true path so far. The simulator draws other robots into the scans (`robots_block_lasers`).

    ./sar exec -- python docs/results/bench_team/team_repeats/ghosts.py RUNS.jsonl SEED ROBOTS \
        STRATEGY T1[,T2,...] ['{"sim": {"robots_block_lasers": false}}']
"""

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from sar_bringup.mission_core import core_mission_from_config
from sar_common.motion import compose

runs, seed, robots, strategy = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
times = [float(v) for v in sys.argv[5].split(",")]
overrides = json.loads(sys.argv[6]) if len(sys.argv) > 6 else {}
row = next(d for d in map(json.loads, runs.read_text().splitlines())
           if d["seed"] == seed and d["config"]["robots"] == robots
           and d["config"]["strategy"] == strategy and not d["config"].get("overrides"))
config = {**row["config"], **({"overrides": overrides} if overrides else {})}
with tempfile.TemporaryDirectory() as tmp:
    m = core_mission_from_config(config, seed, Path(tmp))
    world = m.scenario.world
    clear = world.clearance()
    starts = {r: np.array([m.scenario.robot(r).x, m.scenario.robot(r).y,
                           m.scenario.robot(r).yaw]) for r in m.robot_ids}
    for T in times:
        while m.t < T and m.step() == "running":
            pass
        print(f"t {m.t:.1f} state {m.state}")
        for r in m.robot_ids:
            e = m.explore[r].inputs.explorer
            chosen = e._decision_map(m.t)
            if chosen is None:
                continue
            occ, meta, _ = chosen
            rows, cols = np.nonzero(occ >= e.cfg.occupied_from)
            x, y = meta.cell_to_world(rows, cols)
            c, s = np.cos(starts[r][2]), np.sin(starts[r][2])
            wx = starts[r][0] + c * np.asarray(x) - s * np.asarray(y)
            wy = starts[r][1] + s * np.asarray(x) + c * np.asarray(y)
            wr, wc = world.meta.world_to_cell(wx, wy)
            wr, wc = np.asarray(wr, dtype=int), np.asarray(wc, dtype=int)
            inside = (wr >= 0) & (wr < clear.shape[0]) & (wc >= 0) & (wc < clear.shape[1])
            ghost = np.zeros(len(rows), dtype=bool)
            ghost[inside] = clear[wr[inside], wc[inside]] > 0.2
            near_mate = np.zeros(len(rows), dtype=bool)
            for q in m.robot_ids:
                if q == r or not m.monitor.robots[q].trajectory:
                    continue
                tr = np.array(m.monitor.robots[q].trajectory)[:, :2]
                for px, py in tr[::2]:
                    near_mate |= np.hypot(wx - px, wy - py) < 0.5
            print(f"  {r}: occupied {len(rows)}, ghosts {int(ghost.sum())} "
                  f"({int((ghost & near_mate).sum())} within 0.5 m of a team mate's path)")
    _ = compose
