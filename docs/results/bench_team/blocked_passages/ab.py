"""A/B of `blocked_passage_memory`: the same bench missions with it off (0) and at its
default, each row run in both arms by the same code.

    ./sar exec -- python docs/results/bench_team/blocked_passages/ab.py OUT.jsonl SEEDS [FAMILIES]

SEEDS e.g. 1-4; FAMILIES comma separated (default rubble 0.3 / 0.5 / 0.7, remnants 0.5 / 0.7).
Per family and seed: one lone percolator, one lone nearest-frontier robot (the first start)
and a three-robot percolator team, 25 m bench settings (600 s, SLAM with 5 particles,
unlimited communication). Two worker processes.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import sys

FIGURES = ("state", "time_to_victim", "path_length_total", "redundant_coverage", "collisions")
ARMS = {"off": {"blocked_passage_memory": 0.0}, "on": {"blocked_passage_memory": 120.0}}


def trial(job: tuple[dict, int, str]) -> dict:
    from sar_bringup.experiments.bench_team import run_team_trial

    config, seed, arm = job
    c = dict(config)
    c["explore"] = {**(c.get("explore") or {}), **ARMS[arm]}
    res = run_team_trial(c, seed)
    return {"config": config, "seed": seed, "arm": arm,
            "result": {k: res.get(k) for k in FIGURES + ("commit", "wall_seconds")}}


def jobs(seeds: list[int], families: list[str]) -> list[tuple[dict, int, str]]:
    out = []
    for fam in families:
        kind, density = fam.split("_")
        base = {"size": 25.0, "time_limit": 600.0, "comm": "unlimited", "particles": 5,
                "density": float(density), "family": fam, "scenario_robots": 3}
        if kind == "remnants":
            base["buildings"] = True
        for seed in seeds:
            for robots, strategy in ((1, "percolator"), (1, "nearest_frontier"),
                                     (3, "percolator")):
                cfg = {**base, "robots": robots, "strategy": strategy}
                out += [(cfg, seed, arm) for arm in ARMS]
    return out


def main(out_path: str, seeds: str, families: str) -> None:
    lo, _, hi = seeds.partition("-")
    todo = jobs(list(range(int(lo), int(hi or lo) + 1)), families.split(","))
    with mp.get_context("spawn").Pool(2) as pool, open(out_path, "a") as out:
        for row in pool.imap_unordered(trial, todo):
            out.write(json.dumps(row) + "\n")
            out.flush()


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2],
         sys.argv[3] if len(sys.argv) > 3 else
         "rubble_0.3,rubble_0.5,rubble_0.7,remnants_0.5,remnants_0.7")
