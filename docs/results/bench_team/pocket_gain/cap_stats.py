"""How often `pocket_gain`'s cap binds on the decision maps of a real mission: replay a bench
row (`bench_team.mission_config`, which repeats it) and every 20 s of sim time count, per
robot, the frontier cells of its decision map whose U_I (eq. 4.9) the opening area
(`information_gain.opening_area`) would lower, and the mean U_I before and after the cap.

    ./sar exec -- python docs/results/bench_team/pocket_gain/cap_stats.py RUNS.jsonl FAMILY \
        SEED ROBOTS [UNTIL_S]
"""

import json
import sys
import tempfile
from pathlib import Path

import numpy as np

from sar_bringup.experiments.bench_team import mission_config
from sar_bringup.mission_core import core_mission_from_config
from sar_explore.frontiers import frontier_mask
from sar_explore.information_gain import information_gain_map, opening_area

runs, family, seed, robots = Path(sys.argv[1]), sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
until = float(sys.argv[5]) if len(sys.argv) > 5 else 100.0
row = next(r for r in map(json.loads, runs.read_text().splitlines())
           if r["seed"] == seed and r["config"]["robots"] == robots
           and r["config"]["family"] == family and r["config"]["strategy"] == "percolator"
           and not r["config"].get("explore"))
with tempfile.TemporaryDirectory() as tmp:
    m = core_mission_from_config(mission_config(row["config"]), seed, Path(tmp))
    last = 0.0
    while m.step() == "running" and m.t <= until:
        if m.t - last < 20.0:
            continue
        last = m.t
        for r in m.robot_ids:
            e = m.explore[r].inputs.explorer
            chosen = e._decision_map(m.t)
            if chosen is None:
                continue
            occ, meta = chosen[0], chosen[1]
            cfg = e.cfg
            fr = np.nonzero(frontier_mask(occ, cfg.free_below, cfg.occupied_from))
            gain = information_gain_map(occ, int(round(cfg.region_radius / meta.resolution)))
            capped = np.minimum(gain, opening_area(occ))
            lowered = capped[fr] < gain[fr]
            print(f"t {m.t:5.1f} s {r}: {len(fr[0])} frontier cells, cap binds on "
                  f"{int(lowered.sum())} ({lowered.mean():.0%}); mean U_I {gain[fr].mean():.0f}"
                  f" -> {capped[fr].mean():.0f} bits", flush=True)
