"""`./sar bench slam-real`: the SLAM on real laser logs with ground truth.

Runs `./sar slam LOG --out DIR` (sar_slam.offline, its defaults unless options are given) on
every ``NAME.mcap`` with a ``NAME.relations`` beside it in the datasets directory (default:
``../shared/datasets/slam`` beside the project root, or beside one of its parent directories)
and prints per log the metric of Kümmerle et al. 2009 (sar_slam.relations: mean +- std of the
translational (m) and rotational (deg) error over the relations, and the largest), the wall
time and the real-time factor (log duration / wall time) and the same for the process's CPU
time (what the run costs when other work shares the machine), with the machine load.
Skips with a reason when no log is found. The last line printed is JSON.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

from sar_slam import offline
from sar_slam.relations import load_relations, load_tum, relation_errors


def default_datasets_dir() -> Path | None:
    """``shared/datasets/slam`` beside the project root (found upwards from this file or the
    cwd), or beside one of the root's parents."""
    for start in (Path(__file__).resolve(), Path.cwd().resolve()):
        for p in (start, *start.parents):
            if (p / "sar_ws").is_dir():
                for q in (p, *p.parents):
                    cand = q.parent / "shared" / "datasets" / "slam"
                    if cand.is_dir():
                        return cand
    return None


def find_logs(directory: Path) -> list[tuple[Path, Path]]:
    """(bag, relations) pairs of the directory, by name."""
    return [(bag, bag.with_suffix(".relations")) for bag in sorted(directory.glob("*.mcap"))
            if bag.with_suffix(".relations").is_file()]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--datasets", default=None,
                        help="directory of NAME.mcap + NAME.relations (default: "
                             "../shared/datasets/slam beside the project root)")
    parser.add_argument("--logs", nargs="+", default=None,
                        help="only these log names (e.g. intel mit-csail)")
    parser.add_argument("--out", default=None,
                        help="keep each log's output in OUT/NAME (default: a temporary dir)")
    parser.add_argument("--backend", choices=offline.BACKENDS,
                        default=offline.DEFAULT_BACKEND,
                        help=f"sar slam's back end (default {offline.DEFAULT_BACKEND}, as "
                             "./sar slam)")
    parser.add_argument("--particles", type=int, default=15,
                        help="particles (default 15, as ./sar slam)")
    parser.add_argument("--seed", type=int, default=0, help="seed (default 0)")


def _load() -> str:
    try:
        return " ".join(f"{v:.2f}" for v in os.getloadavg())
    except OSError:
        return "n/a"


def evaluate(out_dir: Path, relations: Path) -> dict:
    """The metric of a `sar slam` output directory against a relations file."""
    stamps, poses = load_tum(out_dir / "trajectory.txt")
    return relation_errors(stamps, poses, load_relations(relations)).summary()


def main(args: argparse.Namespace) -> int:
    directory = Path(args.datasets) if args.datasets else default_datasets_dir()
    if directory is None or not directory.is_dir():
        where = (f"{directory} is not a directory" if args.datasets else
                 "looked for ../shared/datasets/slam beside the project root; give "
                 "--datasets DIR")
        print(f"bench slam-real: skipped: no datasets directory ({where})")
        print(json.dumps({"benchmark": "slam-real", "skipped": "no datasets directory"}))
        return 0
    logs = find_logs(directory)
    if args.logs:
        logs = [lg for lg in logs if lg[0].stem in set(args.logs)]
    if not logs:
        print(f"bench slam-real: skipped: no NAME.mcap with NAME.relations in {directory}")
        print(json.dumps({"benchmark": "slam-real", "skipped": f"no logs in {directory}"}))
        return 0
    results = {}
    with tempfile.TemporaryDirectory(prefix="sar-slam-real-") as tmp:
        base = Path(args.out) if args.out else Path(tmp)
        for bag, rel in logs:
            out = base / bag.stem
            # Exactly `./sar slam BAG --out DIR` with its defaults (one parser).
            parser = argparse.ArgumentParser()
            offline.add_arguments(parser)
            ns = parser.parse_args([str(bag), "--out", str(out), "--quiet", "--backend",
                                    args.backend, "--particles", str(args.particles),
                                    "--seed", str(args.seed)])
            load_before = _load()
            try:
                summary = offline.run(ns)
            except offline.OfflineInputError as e:
                print(f"bench slam-real: {bag.name}: {e}", file=sys.stderr)
                results[bag.stem] = {"error": str(e)}
                continue
            m = evaluate(out, rel)
            r = {**m, "wall_s": summary["wall_s"], "log_s": summary["log_duration_s"],
                 "realtime_factor": summary["speedup"], "cpu_s": summary["cpu_s"],
                 "cpu_realtime_factor": summary["cpu_speedup"], "scans": summary["scans"],
                 "poor_updates": summary["poor_updates"],
                 "settings": summary.get("settings", {}),
                 "load_before": load_before, "load_after": _load()}
            results[bag.stem] = r
            print(f"{bag.stem}: {m['trans_mean_m']:.3f} +- {m['trans_std_m']:.3f} m, "
                  f"{m['rot_mean_deg']:.2f} +- {m['rot_std_deg']:.2f} deg "
                  f"(max {m['trans_max_m']:.2f} m, {m['rot_max_deg']:.1f} deg; "
                  f"{m['relations']} relations), {summary['scans']} scans, "
                  f"wall {summary['wall_s']:.1f} s, {summary['speedup']:.1f}x real time, "
                  f"CPU {summary['cpu_s']:.1f} s ({summary['cpu_speedup']:.1f}x), "
                  f"{summary['poor_updates']} poor updates "
                  f"(load {load_before} -> {r['load_after']})", flush=True)
    print(json.dumps({"benchmark": "slam-real", "backend": args.backend,
                      "particles": args.particles, "seed": args.seed, "logs": results}))
    return 0
