"""Follower recoveries that repeat at one spot, per lone bench mission: how many recoveries,
how many began within 0.3 m and 15 s of the previous one, and the seconds between those.

    ./sar exec -- python docs/results/bench_team/blocked_passages/recoveries.py > recoveries.txt

Rubble 0.3 / 0.5 / 0.7, seeds 1-3, both strategies, the lone robot from the first start, 25 m
bench settings; two worker processes.
"""

from __future__ import annotations

import multiprocessing as mp
import tempfile
from pathlib import Path

import numpy as np


def run(job: tuple[str, str, int]) -> tuple:
    from sar_bringup.experiments.bench_team import mission_config
    from sar_bringup.mission_core import core_mission_from_config
    from sar_explore import path_follower

    family, strategy, seed = job
    config = {"size": 25.0, "time_limit": 600.0, "comm": "unlimited", "particles": 5,
              "family": family, "scenario_robots": 3, "robots": 1, "strategy": strategy,
              "density": float(family.split("_")[1])}
    starts: list[tuple[float, float, float]] = []   # (t, x, y) of each recovery's start
    compute = path_follower.PathFollower.compute

    def traced(self, t, pose, scan):
        before = self.recoveries
        cmd, state = compute(self, t, pose, scan)
        if self.recoveries > before:
            starts.append((t, float(pose[0]), float(pose[1])))
        return cmd, state

    path_follower.PathFollower.compute = traced
    with tempfile.TemporaryDirectory() as folder:
        m = core_mission_from_config(mission_config(config), seed, Path(folder))
        while m.step() == "running":
            pass
        res = m.result()
    repeats, lost = 0, 0.0
    for a, b in zip(starts, starts[1:], strict=False):
        if np.hypot(a[1] - b[1], a[2] - b[2]) < 0.3 and b[0] - a[0] < 15:
            repeats += 1
            lost += b[0] - a[0]
    return (family, strategy, seed, 0, res["state"], res["time_to_victim"], len(starts),
            repeats, round(lost, 1))


if __name__ == "__main__":
    jobs = [(f, s, seed) for f in ("rubble_0.3", "rubble_0.5", "rubble_0.7")
            for s in ("percolator", "nearest_frontier") for seed in (1, 2, 3)]
    with mp.get_context("spawn").Pool(2) as pool:
        for row in pool.imap_unordered(run, jobs):
            print(row, flush=True)
