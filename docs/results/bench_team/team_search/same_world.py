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

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from runs_log import run_missions

from sar_bringup.experiments.specs import EXPERIMENTS

out, first, last = Path(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
explore = json.loads(sys.argv[4]) if len(sys.argv) > 4 else {}
fixed = EXPERIMENTS["fig5_9_same_world"].fixed


def trials():
    for seed in range(first, last + 1):
        for strategy in ("percolator", "nearest_frontier"):
            config = {**fixed, "robots": 3, "strategy": strategy}
            if explore:
                config["overrides"] = {"explore": explore}
            yield config, seed


def report(config: dict, seed: int, result: dict) -> None:
    print(config["strategy"], seed, result["time_to_victim"], result["path_length_total"],
          result["redundant_coverage"], flush=True)


run_missions(out / "runs.jsonl", trials(), report)
