"""fig5_9_same_world's 3-robot missions with explorer overrides (the experiment runner has no
override option): the spec's fixed settings (`sar_bringup.experiments.specs`), 3 robots, both
strategies, seeds given; rows appended to OUT/runs.jsonl in the runner's format (config, seed,
result), resumable.

    ./sar exec -- python docs/results/bench_team/team_search/same_world.py OUT FIRST LAST \
        '{"team_search": true}'
"""

import json
import sys
from pathlib import Path

from sar_bringup.experiments.specs import EXPERIMENTS
from sar_bringup.mission_core import run_core_mission

out, first, last = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
explore = json.loads(sys.argv[4]) if len(sys.argv) > 4 else {}
out.mkdir(parents=True, exist_ok=True)
log = out / "runs.jsonl"
done = set()
if log.is_file():
    for line in log.read_text().splitlines():
        row = json.loads(line)
        done.add((json.dumps(row["config"], sort_keys=True), row["seed"]))
fixed = EXPERIMENTS["fig5_9_same_world"].fixed
for seed in range(first, last + 1):
    for strategy in ("percolator", "nearest_frontier"):
        config = {**fixed, "robots": 3, "strategy": strategy}
        if explore:
            config["overrides"] = {"explore": explore}
        key = (json.dumps(config, sort_keys=True), seed)
        if key in done:
            continue
        result = run_core_mission(config, seed)
        with log.open("a") as f:
            f.write(json.dumps({"config": config, "seed": seed, "result": result}) + "\n")
        print(strategy, seed, result["time_to_victim"], result["path_length_total"],
              result["redundant_coverage"], flush=True)
