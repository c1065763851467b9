"""A public map none of the project's code was developed on, through the team bench's trial
runner: lone robots from each of the three starts and three-robot teams, percolator and
nearest frontier, per seed (its own starts and victim). Resumes from OUT.

    ./sar exec -- python docs/results/bench_team/unseen_house/run.py MAPS_DIR OUT.jsonl SEEDS
    ./sar exec -- python docs/results/bench_team/unseen_house/run.py MAPS_DIR OUT.jsonl SEEDS \
        '{"team_reduction": 0.0}'
    ./sar exec -- python docs/results/bench_team/unseen_house/run.py MAPS_DIR OUT.jsonl SEEDS \
        --family aws_bookstore

MAPS_DIR holds map.yaml and map.pgm; --family is the label the rows carry (default
aws_small_house); --comm radio runs the default mission's radio (10 m to the ground station
at r1's start, keypoint merging) instead of unlimited communication.

With explorer overrides (JSON, the last argument) only the percolator teams run, with them.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
from pathlib import Path


def trial(item: tuple[dict, int]) -> dict:
    config, seed = item
    from sar_bringup.experiments.bench_team import run_team_trial

    return {"config": config, "seed": seed, "result": run_team_trial(config, seed)}


def main(maps_dir: str, out: Path, seeds: int, explore: dict | None = None,
         family: str = "aws_small_house", comm: str = "unlimited") -> None:
    base = {"size": 25.0, "time_limit": 600.0, "comm": comm, "particles": 5,
            "family": family, "scenario_robots": 3, "map_yaml": "map.yaml",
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
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("maps_dir")
    parser.add_argument("out", type=Path)
    parser.add_argument("seeds", type=int)
    parser.add_argument("explore", nargs="?", type=json.loads, default=None)
    parser.add_argument("--family", default="aws_small_house")
    parser.add_argument("--comm", choices=("unlimited", "radio"), default="unlimited")
    a = parser.parse_args()
    main(a.maps_dir, a.out, a.seeds, a.explore, a.family, a.comm)
