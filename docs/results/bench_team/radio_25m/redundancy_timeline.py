"""When does a radio team see things twice: before its maps are merged or after?

Replays the three-robot percolator missions of a bench folder's runs.jsonl (radio,
utility_reduction) through the in-process runner, with the row's settings (``--pin`` adds
explorer parameters, e.g. the wake the row ran with), and every ``PERIOD`` sim s takes the
monitor's coverage of the robots' own SLAM maps: free cells seen by any robot and by more than
one. It notes when each robot first explored on a merged map (its explorer's
``using_global_map``) and splits the cells seen twice by the end into those already seen
twice when the last robot first got a merged map and those seen twice afterwards.

    ./sar exec -- python docs/results/bench_team/radio_25m/redundancy_timeline.py \
        docs/results/bench_team/radio_25m/runs.jsonl OUT.jsonl [--pin mate_wake_radius=0.0]

Prints a markdown table; writes one JSON line per mission to OUT.jsonl (resumable).
"""

from __future__ import annotations

import argparse
import json
import statistics as st
import tempfile
from pathlib import Path

import numpy as np

from sar_bringup.experiments.bench_team import explore_overrides, mission_config
from sar_bringup.mission_core import core_mission_from_config

PERIOD = 5.0   # sim s between coverage samples


def counts(mission) -> tuple[int, int]:
    """(free cells seen by any robot, free cells seen by more than one) now."""
    mon = mission.monitor
    mon.update_coverage()
    free = mon.world[0] == 0
    seen = mon.cov.seen_count
    return int(((seen > 0) & free).sum()), int(((seen > 1) & free).sum())


def replay(row: dict, pin: dict) -> dict:
    config = dict(row["config"])
    if pin:
        config["explore"] = {**(config.get("explore") or {}), **pin}
    with tempfile.TemporaryDirectory(prefix="sar_timeline_") as tmp:
        m = core_mission_from_config(mission_config(config), int(row["seed"]), Path(tmp))
        first_global: dict[str, float] = {}
        global_steps = dict.fromkeys(m.robot_ids, 0)
        samples = []
        snapshot = None        # redundant-cell mask when the last robot got a merged map
        next_sample = 0.0
        steps = 0
        while m.step() == "running":
            steps += 1
            for rid in m.robot_ids:
                d = m.explore[rid].inputs.decision
                if d is not None and d.status.using_global_map:
                    global_steps[rid] += 1
                    first_global.setdefault(rid, m.t)
            if snapshot is None and len(first_global) == len(m.robot_ids):
                m.monitor.update_coverage()
                snapshot = (m.monitor.cov.seen_count > 1) & (m.monitor.world[0] == 0)
            if m.t >= next_sample:
                samples.append((round(m.t, 1), *counts(m)))
                next_sample += PERIOD
        result = m.result()
        seen, twice = counts(m)
        final = (m.monitor.cov.seen_count > 1) & (m.monitor.world[0] == 0)
        before = int((final & snapshot).sum()) if snapshot is not None else None
    return {"family": config["family"], "seed": int(row["seed"]),
            "time": result["time_to_victim"], "row_time": row["result"]["time_to_victim"],
            "success": result["success"], "redundant": result["redundant_coverage"],
            "seen_cells": seen, "twice_cells": twice,
            "twice_before_all_merged": before,
            "first_global_map_s": first_global,
            "global_map_share": {r: round(n / max(steps, 1), 3)
                                 for r, n in global_steps.items()},
            "linked_time": result["linked_time"], "samples": samples}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("runs")
    ap.add_argument("out")
    ap.add_argument("--pin", action="append", default=[], metavar="NAME=VALUE")
    args = ap.parse_args()
    pin = explore_overrides(args.pin)
    rows = [json.loads(line) for line in open(args.runs)]
    rows = [r for r in rows if r["config"]["robots"] == 3
            and r["config"]["strategy"] == "percolator"
            and r["config"].get("coordination") == "utility_reduction"
            and r["config"].get("comm") == "radio"]
    out = Path(args.out)
    done = {(d["family"], d["seed"]): d for d in map(json.loads, out.read_text().splitlines())} \
        if out.is_file() else {}
    for r in sorted(rows, key=lambda r: (r["config"]["family"], r["seed"])):
        key = (r["config"]["family"], int(r["seed"]))
        if key not in done:
            done[key] = replay(r, pin)
            with open(out, "a") as f:
                f.write(json.dumps(done[key]) + "\n")
            d = done[key]
            print(f"{key}: time {d['time']} (row {d['row_time']}), redundant "
                  f"{d['redundant']:.0%}, first merged maps {d['first_global_map_s']}", flush=True)
    print("| family | missions | same time as the row | median redundant | never linked to the "
          "ground, r2 / r3 (missions) | ever on a merged map, r2 / r3 (missions) | all three "
          "on a merged map (missions) | first merged map, median s (r1 / r2 / r3) | share of "
          "the mission on a merged map (median) | cells seen twice by the end: already when "
          "the last robot got a merged map (median share) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for fam in sorted({k[0] for k in done}) + ["all"]:
        ds = [d for k, d in done.items() if fam in ("all", k[0])]
        same = sum(d["time"] == d["row_time"] for d in ds)
        merged = [d for d in ds if d["twice_before_all_merged"] is not None]
        firsts = [st.median([d["first_global_map_s"][r] for d in ds
                             if r in d["first_global_map_s"]]) if any(
            r in d["first_global_map_s"] for d in ds) else float("nan")
            for r in ("r1", "r2", "r3")]
        share = st.median(np.mean(list(d["global_map_share"].values())) for d in ds)
        before = [d["twice_before_all_merged"] / max(d["twice_cells"], 1) for d in merged]
        never = [sum(d["linked_time"][k] == 0 for d in ds) for k in (1, 2)]
        ever = [sum(r in d["first_global_map_s"] for d in ds) for r in ("r2", "r3")]
        print(f"| {fam} | {len(ds)} | {same} | {st.median(d['redundant'] for d in ds):.0%} | "
              f"{never[0]} / {never[1]} | {ever[0]} / {ever[1]} | "
              f"{len(merged)} | " + " / ".join(f"{v:.0f}" for v in firsts)
              + f" | {share:.0%} | " + (f"{st.median(before):.0%}" if before else "n/a")
              + " |")


if __name__ == "__main__":
    main()
