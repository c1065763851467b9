"""Redundant coverage early in a family's three-robot percolator missions: replays each row
of RUNS.jsonl and prints (sim s, redundant, coverage) at 3, 10 and 20 s beside the row's
final figures.

    ./sar exec -- python docs/results/bench_team/wake_default/depot_floor.py \
        RUNS.jsonl nav2_depot [max_seeds]
"""

from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

from sar_bringup.experiments.bench_team import mission_config
from sar_bringup.mission_core import core_mission_from_config


def main() -> None:
    runs, family = sys.argv[1], sys.argv[2]
    most = int(sys.argv[3]) if len(sys.argv) > 3 else 1000
    rows = [json.loads(line) for line in open(runs)]
    rows = [r for r in rows if r["config"]["family"] == family and r["config"]["robots"] == 3
            and r["config"]["strategy"] == "percolator"]
    for r in sorted(rows, key=lambda r: r["seed"])[:most]:
        with tempfile.TemporaryDirectory() as tmp:
            m = core_mission_from_config(mission_config(r["config"]), r["seed"], Path(tmp))
            out = []
            for t in (3.0, 10.0, 20.0):
                while m.t < t and m.step() == "running":
                    pass
                m.monitor.update_coverage()
                out.append((t, round(m.monitor.cov.redundant, 2),
                            round(m.monitor.cov.coverage, 2)))
        res = r["result"]
        print(family, r["seed"], "final redundant", round(res["redundant_coverage"], 2),
              "coverage", round(res["coverage"], 2), "time", res["time_to_victim"],
              "early (t, redundant, coverage):", out, flush=True)


if __name__ == "__main__":
    main()
