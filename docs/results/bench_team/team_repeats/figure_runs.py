"""A fig. 5.9 experiment's missions with explorer overrides (the experiment runner has no
override option): the spec's fixed settings (`sar_bringup.experiments.specs`), the team sizes
and seeds given, both strategies; per seed the largest team first; rows appended to
OUT/runs.jsonl in the runner's format (config, seed, result), resumable. Without overrides the
missions are the committed ones of `docs/results/<spec>/runs.jsonl`.

    ./sar exec -- python docs/results/bench_team/team_repeats/figure_runs.py SPEC OUT \
        SEEDS ROBOTS '{"share_dead_ends": true}' [STRATEGIES]

SEEDS: a comma list run in that order (10,4,1); STRATEGIES: a comma list (default both).
"""

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from runs_log import run_missions

from sar_bringup.experiments.specs import EXPERIMENTS

spec, out = sys.argv[1], Path(sys.argv[2])
seeds = [int(v) for v in sys.argv[3].split(",")]
robots = sorted((int(v) for v in sys.argv[4].split(",")), reverse=True)
explore = json.loads(sys.argv[5]) if len(sys.argv) > 5 else {}
strategies = sys.argv[6].split(",") if len(sys.argv) > 6 else ["percolator", "nearest_frontier"]
fixed = EXPERIMENTS[spec].fixed


def trials():
    for seed in seeds:
        for n in robots:
            for strategy in strategies:
                config = {**fixed, "robots": n, "strategy": strategy}
                if explore:
                    config["overrides"] = {"explore": explore}
                yield config, seed


def report(config: dict, seed: int, result: dict) -> None:
    print(spec, config["robots"], config["strategy"], seed, result["time_to_victim"],
          round(result["path_length_total"], 1), round(result["redundant_coverage"], 2),
          flush=True)


run_missions(out / "runs.jsonl", trials(), report)
