"""Rerun an experiment's timed-out rows with a longer time limit, and its CHECKS longest
finished rows as a check (a limit changes nothing before it is reached, so they must come out
identical). Resumable: rows already in OUT are skipped.

    ./sar exec -- python extend_limit.py RUNS.jsonl OUT.jsonl LIMIT CHECKS JOBS
"""

import json
import sys
from concurrent.futures import ProcessPoolExecutor

from sar_bringup.mission_core import run_core_mission


def run(job: tuple[dict, int]) -> dict:
    return run_core_mission(*job)


def main() -> None:
    src, out_path = sys.argv[1], sys.argv[2]
    limit, checks, jobs = float(sys.argv[3]), int(sys.argv[4]), int(sys.argv[5])
    rows = [json.loads(line) for line in open(src)]
    finished = sorted((r for r in rows if r["result"]["success"]),
                      key=lambda r: -r["result"]["time_to_victim"])
    todo = [r for r in rows if not r["result"]["success"]] + finished[:checks]
    try:
        with open(out_path) as f:
            done = {(json.dumps(d["config_before"], sort_keys=True), d["seed"])
                    for d in map(json.loads, f)}
    except FileNotFoundError:
        done = set()
    todo = [r for r in todo if (json.dumps(r["config"], sort_keys=True), r["seed"]) not in done]
    print(f"{len(todo)} to run", flush=True)
    jobs_in = [({**r["config"], "time_limit": limit}, r["seed"]) for r in todo]
    with ProcessPoolExecutor(jobs) as ex:
        for r, (cfg, seed), res in zip(todo, jobs_in, ex.map(run, jobs_in), strict=True):
            before = {k: r["result"][k] for k in
                      ("success", "time_to_victim", "path_length_total", "collisions", "steps")}
            with open(out_path, "a") as f:
                f.write(json.dumps({"config": cfg, "config_before": r["config"], "seed": seed,
                                    "result": res, "result_before": before}) + "\n")
            print(cfg["robots"], cfg["strategy"], seed, "was", r["result"]["state"],
                  r["result"]["time_to_victim"], "->", res["state"], res["time_to_victim"],
                  flush=True)


if __name__ == "__main__":
    main()
