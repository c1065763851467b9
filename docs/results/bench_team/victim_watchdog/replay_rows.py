"""Replay bench rows with the current code and write old and new figures side by side.

    ./sar exec -- python docs/results/bench_team/victim_watchdog/replay_rows.py ROWS.jsonl OUT.jsonl

ROWS.jsonl: bench rows (`config`, `seed`, `result`) with a `file` key naming where each came
from; two worker processes.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import sys

FIGURES = ("time_to_victim", "to_victim_time", "redundant_coverage", "state", "collisions")


def trial(row: dict) -> tuple[dict, dict]:
    from sar_bringup.experiments.bench_team import run_team_trial

    return row, run_team_trial(row["config"], row["seed"])


def main(rows_path: str, out_path: str) -> None:
    rows = [json.loads(line) for line in open(rows_path)]
    with mp.get_context("spawn").Pool(2) as pool, open(out_path, "w") as out:
        for row, res in pool.imap_unordered(trial, rows):
            c = row["config"]
            line = {"file": row["file"], "config": c, "seed": row["seed"],
                    "old": {k: row["result"].get(k) for k in FIGURES},
                    "new": {k: res.get(k) for k in FIGURES}}
            out.write(json.dumps(line, default=float) + "\n")
            out.flush()
            print(c["family"], row["seed"], c["robots"], c["strategy"], c.get("coordination"),
                  c.get("explore"), "old", line["old"]["time_to_victim"], "new",
                  line["new"]["time_to_victim"], flush=True)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
