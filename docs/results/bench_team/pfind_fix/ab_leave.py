"""The percolator missions of this folder's bench grid with explorer overrides (the A/B runs
of the leave rule): `bench_team.run_team_trial` on the same (config, seed) trials as
`./sar bench team --families rubble_0.5,rubble_0.7,willow_garage --seeds 3 --size 15
--time-limit 300 --particles 5 --coordination utility_reduction`, strategy percolator only,
with ``overrides.explore`` added; resumable, one JSON row per mission (runs.jsonl's format).

Usage (from the repository root):
    ./sar exec -- python docs/results/bench_team/pfind_fix/ab_leave.py OUT.jsonl \
        '{"crowded_memory": 0.0}' [ROBOTS, e.g. 1,3]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # bench_team/: shared helpers
from runs_log import run_missions

from sar_bringup.experiments.bench_team import FAMILIES, run_team_trial, trial_grid


def main() -> int:
    out, overrides = sys.argv[1], json.loads(sys.argv[2])
    robots = [int(x) for x in (sys.argv[3] if len(sys.argv) > 3 else "1,3").split(",")]
    families = [FAMILIES[f] for f in ("rubble_0.5", "rubble_0.7", "willow_garage")]
    common = {"size": 15.0, "time_limit": 300.0, "comm": "unlimited", "particles": 5}
    grid = [(c, s) for c, s in trial_grid(families, [1, 2, 3], [1, 3], ["percolator"],
                                          ["utility_reduction"], common)
            if c["robots"] in robots]
    trials = (({**config, "overrides": {"explore": overrides}}, seed) for config, seed in grid)

    def report(config: dict, seed: int, result: dict) -> None:
        print(config["family"], config["robots"], seed, result["time_to_victim"],
              result["leave_events"], flush=True)

    run_missions(Path(out), trials, report, run=run_team_trial)
    return 0


if __name__ == "__main__":
    sys.exit(main())
