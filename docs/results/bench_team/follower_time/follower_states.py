"""Where a robot's time goes: the share of its path follower's states (following, blocked,
rotating in place, recovering) over replayed bench rows, without and with explorer
parameters.

    ./sar exec -- python docs/results/bench_team/follower_time/follower_states.py \
        FAMILY ROBOTS STRATEGY SEEDS '{"param": value}'
    e.g. rubble_0.5 1 percolator 1,2,3,5 '{"creep_arcs": true}'   # with creep_arcs.patch
"""

import collections
import json
import sys
import tempfile
from pathlib import Path

from sar_bringup.experiments.bench_team import mission_config
from sar_bringup.mission_core import core_mission_from_config
from sar_explore import path_follower

RUNS = Path(__file__).resolve().parents[1] / "size25_all" / "runs.jsonl"
STATES = ("following", "blocked", "rotating", "recovering")


def run(row: dict, explore: dict) -> tuple[dict, dict]:
    """(result, state shares) of the row's mission with `explore` laid over its parameters."""
    config = dict(row["config"])
    config["explore"] = {**(config.get("explore") or {}), **explore}
    counts: collections.Counter = collections.Counter()
    compute = path_follower.PathFollower.compute

    def counted(self, t, pose, scan):
        cmd, state = compute(self, t, pose, scan)
        counts[state] += 1
        return cmd, state

    path_follower.PathFollower.compute = counted
    try:
        with tempfile.TemporaryDirectory() as folder:
            m = core_mission_from_config(mission_config(config), row["seed"], Path(folder))
            while m.step() == "running":
                pass
            result = m.result()
    finally:
        path_follower.PathFollower.compute = compute
    n = max(sum(counts.values()), 1)
    return result, {k: round(counts[k] / n, 3) for k in STATES}


def main(family: str, robots: int, strategy: str, seeds: list[int], explore: dict) -> None:
    rows = [json.loads(line) for line in RUNS.read_text().splitlines()]
    for seed in seeds:
        row = next(r for r in rows if r["config"]["family"] == family
                   and r["config"]["robots"] == robots and r["config"]["strategy"] == strategy
                   and r["seed"] == seed and "swap_start" not in r["config"]
                   and r["config"].get("coordination", "utility_reduction")
                   == "utility_reduction")
        for label, option in (("off", {}), ("on ", explore)):
            res, shares = run(row, option)
            print(seed, label, res["state"], res["time_to_victim"],
                  round(res["path_length_total"], 1), "coll", res["collisions"], shares,
                  flush=True)


if __name__ == "__main__":
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3], [int(s) for s in sys.argv[4].split(",")],
         json.loads(sys.argv[5]))
