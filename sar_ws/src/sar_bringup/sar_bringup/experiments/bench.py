"""`./sar bench NAME`: benchmarks that print their figures, last line JSON.

Each benchmark lives beside what it measures (sar_sim.bench, sar_slam.bench, sar_merge.bench,
sar_bringup.experiments.bench_mission) and provides add_arguments(parser) / main(args).
"""

from __future__ import annotations

import argparse
import importlib

BENCHMARKS = {
    "sim": ("sar_sim.bench", "simulator real-time factor for 1, 3 and 10 robots"),
    "slam": ("sar_slam.bench", "SLAM update time and memory for 10, 30 and 100 particles"),
    "slam-real": ("sar_slam.bench_real", "SLAM on the real logs of ../shared/datasets/slam: "
                  "relation error (Kuemmerle 2009), wall time, real-time factor"),
    "merge": ("sar_merge.bench", "merge success, false accepts and runtime per condition"),
    "explore": ("sar_explore.benchmark", "explorer closed loop on the simulator core: victims "
                "reached, collisions, path length per strategy"),
    "explore-slam": ("sar_bringup.experiments.bench_explore_slam", "explorer with the "
                     "simulator and SLAM in lockstep (the mission's cores): victims reached, "
                     "collisions, path length, one robot against a team"),
    "mission": ("sar_bringup.experiments.bench_mission", "whole-graph real-time factor and memory"),
    "team": ("sar_bringup.experiments.bench_team", "does the team search as a team: 1 robot "
             "vs the team on the same worlds and victims, per strategy and coordination, "
             "over generated and map world families (paired ratios, Wilcoxon)"),
    "core": ("sar_bringup.experiments.bench_core", "in-process mission runner (experiments) "
             "real-time factor, profile, fig. 5.9 full-scale estimate"),
}


def team_sizes(text: str) -> list[int]:
    """``--robots 1,3,5`` -> [1, 3, 5]: distinct team sizes in 1..16.

    Raises:
        ValueError: with the one-line reason.
    """
    try:
        sizes = [int(v) for v in str(text).split(",")]
    except ValueError:
        raise ValueError(f"--robots must be integers separated by commas, got {text!r}") from None
    if not all(1 <= n <= 16 for n in sizes) or len(set(sizes)) != len(sizes):
        raise ValueError(f"--robots: team sizes must be distinct and in 1..16, got {text!r}")
    return sizes


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="benchmark", metavar="NAME", required=True)
    for name, (module, help_text) in BENCHMARKS.items():
        p = sub.add_parser(name, help=help_text, description=help_text)
        try:
            importlib.import_module(module).add_arguments(p)
        except ModuleNotFoundError:
            p.set_defaults(_missing=module)


def main(args: argparse.Namespace) -> int:
    missing = getattr(args, "_missing", None)
    if missing:
        print(f"sar bench: '{args.benchmark}' is not available in this build ({missing})")
        return 2
    return int(importlib.import_module(BENCHMARKS[args.benchmark][0]).main(args) or 0)
