"""A fig. 5.9 experiment's missions with explorer overrides (the experiment runner has no
override option): the spec's fixed settings (`sar_bringup.experiments.specs`), the team sizes
and seeds given, both strategies; per seed the largest team first; rows appended to
OUT/runs.jsonl in the runner's format (config, seed, result), resumable. Without overrides the
missions are the committed ones of `docs/results/<spec>/runs.jsonl`.

    ./sar exec -- python docs/results/bench_team/team_repeats/figure_runs.py SPEC OUT \
        FIRST LAST ROBOTS '{"share_dead_ends": true}'
"""

import json
import sys
from pathlib import Path

from sar_bringup.experiments.specs import EXPERIMENTS
from sar_bringup.mission_core import run_core_mission

spec, out, first, last = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4])
robots = sorted((int(v) for v in sys.argv[5].split(",")), reverse=True)
explore = json.loads(sys.argv[6]) if len(sys.argv) > 6 else {}
out.mkdir(parents=True, exist_ok=True)
log = out / "runs.jsonl"
done = set()
if log.is_file():
    for line in log.read_text().splitlines():
        row = json.loads(line)
        done.add((json.dumps(row["config"], sort_keys=True), row["seed"]))
fixed = EXPERIMENTS[spec].fixed
for seed in range(first, last + 1):
    for n in robots:
        for strategy in ("percolator", "nearest_frontier"):
            config = {**fixed, "robots": n, "strategy": strategy}
            if explore:
                config["overrides"] = {"explore": explore}
            key = (json.dumps(config, sort_keys=True), seed)
            if key in done:
                continue
            result = run_core_mission(config, seed)
            with log.open("a") as f:
                f.write(json.dumps({"config": config, "seed": seed, "result": result}) + "\n")
            print(spec, n, strategy, seed, result["time_to_victim"],
                  round(result["path_length_total"], 1), round(result["redundant_coverage"], 2),
                  flush=True)
