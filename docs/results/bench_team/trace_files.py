"""Reading the traces of `team_search/trace.py` and `team_repeats/trace_row.py` back, for the
results scripts of this folder (numpy only: they run under a plain ``python``).

Scripts one folder down import it after ``sys.path.insert(0, <this folder>)``."""

import gzip
import json
from collections.abc import Iterator

import numpy as np


def load_trace(fn: str) -> dict:
    """A trace written by `team_search/trace.py` or `team_repeats/trace_row.py` (.json[.gz])."""
    with gzip.open(fn, "rt") if fn.endswith(".gz") else open(fn) as f:
        return json.load(f)


def chosen_targets(trace: list[dict], robots, keep: float) -> Iterator[tuple[dict, str, list]]:
    """(trace record, robot, goal) of every target chosen: a goal more than ``keep`` (the
    explorer's goal_keep_radius) from the robot's previous one."""
    prev: dict = {}
    for rec in trace:
        for r in robots:
            g = rec[r]["goal"]
            if g is None:
                continue
            p = prev.get(r)
            prev[r] = g
            if p is not None and np.hypot(g[0] - p[0], g[1] - p[1]) < keep:
                continue
            yield rec, r, g
