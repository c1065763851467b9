"""Rerun an experiment's rows (one team size and strategy) at this checkout, optionally with
explorer overrides; resumable (seeds already in OUT are skipped).

    ./sar exec -- python rerun_rows.py RUNS.jsonl OUT.jsonl ROBOTS STRATEGY JOBS [EXPLORE_JSON]
"""

import json
import sys
from concurrent.futures import ProcessPoolExecutor

from sar_bringup.mission_core import run_core_mission


def run(job: tuple[dict, int]) -> dict:
    return run_core_mission(*job)


def main() -> None:
    src, out = sys.argv[1], sys.argv[2]
    robots, strategy, jobs = int(sys.argv[3]), sys.argv[4], int(sys.argv[5])
    explore = json.loads(sys.argv[6]) if len(sys.argv) > 6 else {}
    rows = [r for r in map(json.loads, open(src))
            if r["config"]["robots"] == robots and r["config"]["strategy"] == strategy]
    try:
        with open(out) as f:
            done = {json.loads(line)["seed"] for line in f}
    except FileNotFoundError:
        done = set()
    todo = []
    for r in rows:
        if r["seed"] in done:
            continue
        cfg = json.loads(json.dumps(r["config"]))
        ov = cfg.setdefault("overrides", {})
        ov["explore"] = {**ov.get("explore", {}), **explore}
        todo.append((cfg, r["seed"]))
    print(len(todo), "to run", flush=True)
    with ProcessPoolExecutor(jobs) as ex:
        for (cfg, seed), res in zip(todo, ex.map(run, todo), strict=True):
            with open(out, "a") as f:
                f.write(json.dumps({"config": cfg, "seed": seed, "result": res}) + "\n")
            print(seed, res["state"], res["time_to_victim"], flush=True)


if __name__ == "__main__":
    main()
