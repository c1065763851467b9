"""Coverage and redundant coverage of recorded bench team missions by both map-to-world
mappings: the session-20 one (`metrics.map_known_in_world`, world cell centres looked up in
the robot's map) and the one before (the map's known cell centres carried into the world).

    ./sar exec -- python docs/results/bench_team/coverage_metric/replay.py ROWS.jsonl OUT.jsonl

ROWS.jsonl: bench rows (`config`, `seed`, `result`); the robots' final maps of each replayed
mission go through both mappings. Two worker processes.
"""

from __future__ import annotations

import json
import multiprocessing as mp
import sys
import tempfile
from pathlib import Path

import numpy as np


def carried_cell_centres(occ, meta, start, world_meta, world_shape) -> np.ndarray:
    """The mapping before session 20: every known cell centre carried into the world."""
    rows, cols = np.nonzero(np.asarray(occ) >= 0)
    seen = np.zeros(world_shape, dtype=bool)
    if rows.size == 0:
        return seen
    x, y = meta.cell_to_world(rows, cols)
    c, s = np.cos(start[2]), np.sin(start[2])
    wr, wc = world_meta.world_to_cell(start[0] + c * x - s * y, start[1] + s * x + c * y)
    ok = (wr >= 0) & (wr < world_shape[0]) & (wc >= 0) & (wc < world_shape[1])
    seen[wr[ok], wc[ok]] = True
    return seen


def trial(row: dict) -> dict:
    from sar_bringup.experiments.bench_team import mission_config
    from sar_bringup.mission import metrics as mm
    from sar_bringup.mission_core import core_mission_from_config

    with tempfile.TemporaryDirectory() as folder:
        m = core_mission_from_config(mission_config(row["config"]), row["seed"], Path(folder))
        while m.step() == "running":
            pass
        res = m.result()
        mon = m.monitor
        occ, meta = mon.world
        recs = [r for r in mon.robots.values() if r.map is not None and r.start is not None]
        old = mm.coverage(occ == 0, [carried_cell_centres(r.map[0], r.map[1], r.start, meta,
                                                          occ.shape) for r in recs])
        new = mm.coverage(occ == 0, [mm.map_known_in_world(r.map[0], r.map[1], r.start, meta,
                                                            occ.shape) for r in recs])
    return {"config": row["config"], "seed": row["seed"],
            "recorded": {k: row["result"].get(k) for k in ("time_to_victim",
                                                             "redundant_coverage", "coverage")},
            "time_to_victim": res["time_to_victim"], "state": res["state"],
            "coverage_old": old.coverage, "redundant_old": old.redundant,
            "coverage_new": new.coverage, "redundant_new": new.redundant,
            "reported_redundant": res["redundant_coverage"]}


def main(rows_path: str, out_path: str) -> None:
    rows = [json.loads(line) for line in open(rows_path)]
    with mp.get_context("spawn").Pool(2) as pool, open(out_path, "a") as out:
        for line in pool.imap_unordered(trial, rows):
            out.write(json.dumps(line) + "\n")
            out.flush()


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
