"""`./sar bench mission`: real-time factor and peak memory of the whole ROS graph.

For each team size (default 1, 3, 5 and 8 robots) it generates a world as `./sar world` does
(25 m x 25 m rubble field, density 0.5, radio range 10 m), runs the mission graph of `./sar run`
(simulator, radio relay, per-robot SLAM and explorer, merge node, monitor; separate processes,
lockstep, no recorder) for a short sim-time limit, and measures:

* ``real_time_factor``: sim seconds per wall second while the mission runs (from the first to
  the last MissionStatus, so process start-up and discovery are excluded), and
  ``real_time_factor_total`` including start-up (what `./sar run` reports);
* ``peak_memory_mb``: the sum over the node processes (and their children) of each one's
  peak resident set size, VmHWM in /proc/<pid>/status, sampled while they run (a process that
  ends keeps its last sample).

The last printed line is JSON: {"robots": {N: {...}}, ...}.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
import types
from pathlib import Path


def _one_line_error(self: argparse.ArgumentParser, message: str) -> None:
    print(f"{self.prog}: {message}", file=sys.stderr)
    sys.exit(2)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.error = types.MethodType(_one_line_error, parser)
    parser.add_argument("--robots", default="1,3,5,8", help="team sizes, comma separated")
    parser.add_argument("--sim-seconds", type=float, default=30.0,
                        help="sim-time limit of each mission (default 30)")
    parser.add_argument("--quick", action="store_true", help="1 and 3 robots, 10 sim seconds")
    parser.add_argument("--seed", type=int, default=1, help="world and noise seed")
    parser.add_argument("--size", type=float, default=25.0, help="world side (m)")
    parser.add_argument("--wall-limit", type=float, default=900.0,
                        help="abort one mission after this many wall seconds")
    parser.add_argument("--out", default=None, help="keep run folders here (default: temp)")


def _children(pid: int) -> list[int]:
    out = []
    try:
        for task in Path(f"/proc/{pid}/task").iterdir():
            text = (task / "children").read_text().split()
            out += [int(c) for c in text]
    except OSError:
        pass
    return out


def vm_hwm_kb(pid: int) -> int:
    """Peak resident set size (kB) of a process, 0 if it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    return 0


class MemorySampler:
    """Peak RSS per process of a launcher's children (and theirs), summed."""

    def __init__(self) -> None:
        self.peak_kb: dict[int, int] = {}
        self.labels: dict[int, str] = {}
        self.samples: list[tuple[float, float]] = []   # (wall s, sim s) while running

    def __call__(self, launcher, status) -> None:
        for label, pid in launcher.pids().items():
            for p in [pid, *_children(pid)]:
                kb = vm_hwm_kb(p)
                if kb:
                    self.peak_kb[p] = max(self.peak_kb.get(p, 0), kb)
                    self.labels.setdefault(p, label)
        if status is not None and status.state in ("running", ""):
            self.samples.append((time.monotonic(), float(status.elapsed)))

    def total_mb(self) -> float:
        return sum(self.peak_kb.values()) / 1024.0

    def steady_rtf(self) -> float:
        if len(self.samples) < 2 or self.samples[-1][0] <= self.samples[0][0]:
            return float("nan")
        (w0, s0), (w1, s1) = self.samples[0], self.samples[-1]
        return (s1 - s0) / (w1 - w0)


def bench_one(n: int, sim_seconds: float, seed: int, size: float, folder: Path,
              wall_limit: float) -> dict:
    from sar_bringup.mission.graph import MissionConfig
    from sar_bringup.mission.run_mission import generate_world_files, run
    from sar_sim.scenario import load_scenario

    with contextlib.redirect_stdout(io.StringIO()):
        path = generate_world_files(folder / "world", density=0.5, seed=seed, n_robots=n,
                                    size=size, radio_range=10.0)
    sc = load_scenario(path)
    cfg = MissionConfig(scenario=str(path), robot_ids=[r.id for r in sc.robots],
                        out_dir=str(folder / "run"), lockstep=True, record=False,
                        time_limit=sim_seconds, seed=seed,
                        victims_xy=[c for v in sc.victims for c in (v.x, v.y)])
    sampler = MemorySampler()
    t0 = time.monotonic()
    report = run(cfg, quiet=True, wall_limit=wall_limit, faults=sampler)
    per_node: dict[str, float] = {}
    for pid, kb in sampler.peak_kb.items():
        label = sampler.labels[pid]
        per_node[label] = per_node.get(label, 0.0) + kb / 1024.0
    return {"state": report.get("state"), "sim_seconds": report.get("sim_time_s"),
            "wall_seconds": round(time.monotonic() - t0, 2),
            "real_time_factor": round(sampler.steady_rtf(), 3),
            "real_time_factor_total": round(float(report.get("real_time_factor", 0.0)), 3),
            "peak_memory_mb": round(sampler.total_mb(), 1), "processes": len(sampler.peak_kb),
            "peak_memory_mb_per_node": {k: round(v, 1) for k, v in sorted(per_node.items())}}


def main(args: argparse.Namespace) -> int:
    from sar_bringup.experiments.bench import team_sizes

    try:
        counts = team_sizes(args.robots)
    except ValueError as e:
        print(f"sar bench mission: {e}", file=sys.stderr)
        return 2
    sim_seconds = 10.0 if args.quick else float(args.sim_seconds)
    if args.quick:
        counts = [c for c in counts if c <= 3] or [1]
    if not sim_seconds > 0:
        print("sar bench mission: --sim-seconds must be > 0", file=sys.stderr)
        return 2
    results = {}
    with tempfile.TemporaryDirectory(prefix="sar_bench_mission_") as tmp:
        root = Path(args.out) if args.out else Path(tmp)
        for n in counts:
            r = bench_one(n, sim_seconds, args.seed, args.size, root / f"robots_{n}",
                          args.wall_limit)
            results[str(n)] = r
            print(f"{n} robot(s): real-time factor {r['real_time_factor']} (with start-up "
                  f"{r['real_time_factor_total']}), peak memory {r['peak_memory_mb']} MB over "
                  f"{r['processes']} processes, {r['state']} after {r['sim_seconds']} sim s "
                  f"in {r['wall_seconds']} wall s", flush=True)
    print(json.dumps({"benchmark": "mission", "sim_seconds": sim_seconds, "robots": results}))
    return 0 if all(r["state"] in ("success", "timeout") for r in results.values()) else 1
