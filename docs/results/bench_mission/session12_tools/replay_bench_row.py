"""Replay recorded bench rows with the installed code and say whether each result is the
recorded one (every key but wall times and the commit), with the CPU time it took.

    ./sar exec -- python docs/results/bench_mission/session12_tools/replay_bench_row.py \
        RUNS.jsonl FAMILY:ROBOTS:STRATEGY:SEED ...
"""

import json
import math
import sys
import time
from pathlib import Path

from sar_bringup.experiments.bench_team import mission_config
from sar_bringup.mission_core import run_core_mission

SKIP = {"wall_seconds", "merge_seconds", "commit", "trial_seconds", "error"}


def same(a, b) -> bool:
    nan = isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b)
    return a == b or nan


def main(runs: str, specs: list[str]) -> None:
    rows = [json.loads(line) for line in Path(runs).read_text().splitlines()]
    for spec in specs:
        family, robots, strategy, seed = spec.split(":")
        row = next(r for r in rows if r["config"]["family"] == family
                   and r["config"]["robots"] == int(robots)
                   and r["config"]["strategy"] == strategy and r["seed"] == int(seed)
                   and r["config"].get("coordination", "utility_reduction")
                   == "utility_reduction" and "swap_start" not in r["config"])
        t = time.process_time()
        res = run_core_mission(mission_config(row["config"]), int(seed))
        cpu = time.process_time() - t
        old = row["result"]
        diff = {k: (old.get(k), res.get(k)) for k in set(old) | set(res)
                if k not in SKIP and not same(old.get(k), res.get(k))}
        print(spec, "identical" if not diff else diff, "cpu", round(cpu, 1), flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
