"""The `sar` command: one verb per subcommand, each implemented in the package it belongs to.

A subcommand module provides ``add_arguments(parser)`` and ``main(args) -> int``; this file
only dispatches, so ``./sar world`` lives in sar_sim, ``./sar merge`` in sar_merge, and so on.
Exit codes: 0 success, 1 the command ran but did not succeed, 2 bad input or usage.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from sar_common.cli_errors import OneLineParser

# name -> (module, one-line help)
SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "run": ("sar_bringup.mission.run_mission", "run a search-and-rescue mission end to end"),
    "world": ("sar_sim.world_cli", "generate a rubble-field world (PGM/YAML map + scenario)"),
    "slam": ("sar_slam.offline", "run particle-filter SLAM over an MCAP bag"),
    "merge": ("sar_merge.merge_cli", "align and fuse two map_server maps"),
    "record": ("sar_bringup.bag.recorder", "record topics of a running graph to an MCAP bag"),
    "replay": ("sar_bringup.bag.replayer", "replay an MCAP bag with /clock"),
    "experiment": ("sar_bringup.experiments.figures", "reproduce a dissertation figure"),
    "bench": ("sar_bringup.experiments.bench", "benchmarks: sim, slam, merge, mission"),
    "bag": ("sar_bringup.bag.tools", "inspect or repair an MCAP bag (info, repair)"),
    "test": ("sar_bringup.cli.suite", "run the whole test suite"),
}


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sar", description="Multi-robot search and rescue on ROS 2 Jazzy.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, (_module, help_text) in SUBCOMMANDS.items():
        sub.add_parser(name, help=help_text, add_help=False)
    return parser


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not argv or argv[0] in ("-h", "--help"):
        parser.print_help()
        return 0 if argv else 2
    name = argv[0]
    if name not in SUBCOMMANDS:
        print(f"sar: unknown command '{name}' (try ./sar --help)", file=sys.stderr)
        return 2
    module_name, help_text = SUBCOMMANDS[name]
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as e:
        if e.name and module_name.startswith(e.name):
            print(f"sar: '{name}' is not available in this build ({module_name} missing)",
                  file=sys.stderr)
            return 2
        raise
    sub = OneLineParser(prog=f"sar {name}", description=help_text)
    module.add_arguments(sub)
    if getattr(module, "PASSTHROUGH", False):
        # Every argument belongs to the wrapped tool (e.g. pytest for `sar test`).
        args = argparse.Namespace(passthrough=argv[1:])
    else:
        args = sub.parse_args(argv[1:])
    try:
        return int(module.main(args) or 0)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
