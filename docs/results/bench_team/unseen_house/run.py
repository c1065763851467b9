"""A public map none of the project's code was developed on, through the team bench's trial
runner: lone robots from each of the three starts and three-robot teams, percolator and
nearest frontier, per seed (its own starts and victim). Resumes from OUT.

    ./sar exec -- python docs/results/bench_team/unseen_house/run.py MAPS_DIR OUT.jsonl SEEDS
    ./sar exec -- python docs/results/bench_team/unseen_house/run.py MAPS_DIR OUT.jsonl SEEDS \
        '{"team_reduction": 0.0}'

With explorer overrides (JSON, the last argument) only the percolator teams run, with them.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import sys
from pathlib import Path


def trial(item: tuple[dict, int]) -> dict:
    config, seed = item
    from sar_bringup.experiments.bench_team import run_team_trial

    return {"config": config, "seed": seed, "result": run_team_trial(config, seed)}


def main(maps_dir: str, out: Path, seeds: int, explore: dict | None = None) -> None:
    base = {"size": 25.0, "time_limit": 600.0, "comm": "unlimited", "particles": 5,
            "family": "aws_small_house", "scenario_robots": 3, "map_yaml": "map.yaml",
            "maps_dir": maps_dir}
    done = set()
    if out.exists():
        done = {(json.dumps(r["config"], sort_keys=True), r["seed"])
                for r in map(json.loads, out.read_text().splitlines())}
    items = []
    for seed in range(1, seeds + 1):
        if explore:
            items.append(({**base, "robots": 3, "strategy": "percolator",
                           "coordination": "utility_reduction", "explore": explore}, seed))
            continue
        for strategy in ("percolator", "nearest_frontier"):
            items.append(({**base, "robots": 3, "strategy": strategy,
                           "coordination": "utility_reduction"}, seed))
            for k in (1, 2, 3):
                lone = {**base, "robots": 1, "strategy": strategy}
                if k > 1:
                    lone["swap_start"] = k
                items.append((lone, seed))
    items = [i for i in items if (json.dumps(i[0], sort_keys=True), i[1]) not in done]
    with mp.get_context("spawn").Pool(2) as pool:
        for row in pool.imap_unordered(trial, items):
            with out.open("a") as f:
                f.write(json.dumps(row, default=float) + "\n")
            c = row["config"]
            print(c["strategy"], c["robots"], c.get("swap_start", 1), row["seed"],
                  row["result"].get("time_to_victim"), row["result"].get("error"), flush=True)


if __name__ == "__main__":
    main(sys.argv[1], Path(sys.argv[2]), int(sys.argv[3]),
         json.loads(sys.argv[4]) if len(sys.argv) > 4 else None)
