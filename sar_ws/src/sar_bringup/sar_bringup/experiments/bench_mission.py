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
  ends keeps its last sample), and ``memory_mb_per_robot``: what a team of N costs over the
  graph's fixed nodes, (total - sim, relay, merge, monitor, recorder) / N;
* ``cpu_per_sim_second``: per node role (every ``rK/slam`` summed as ``slam``), CPU seconds
  (user + system, /proc/<pid>/stat) spent per sim second while the mission runs;
* with ``--profile``: each node runs under cProfile (``sar_common.profiling``) and the bench
  prints, per role, the functions with the largest own CPU time (``profile`` in the JSON);
  profiling slows Python-heavy nodes, so its real-time factor is not the un-profiled one.

``--repeat K`` runs each team size K times and reports the median real-time factor (and every
run). The machine is shared: the JSON carries the load average at the start and end of each
run and ``calibration_s``, the wall time of a fixed CPU workload measured just before it, so
figures from a loaded machine can be told from a slow commit.

The last printed line is JSON: {"robots": {N: {...}}, ...}.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robots", default="1,3,5,8", help="team sizes, comma separated")
    parser.add_argument("--sim-seconds", type=float, default=30.0,
                        help="sim-time limit of each mission (default 30)")
    parser.add_argument("--quick", action="store_true", help="1 and 3 robots, 10 sim seconds")
    parser.add_argument("--seed", type=int, default=1, help="world and noise seed")
    parser.add_argument("--size", type=float, default=25.0, help="world side (m)")
    parser.add_argument("--wall-limit", type=float, default=900.0,
                        help="abort one mission after this many wall seconds")
    parser.add_argument("--out", default=None, help="keep run folders here (default: temp)")
    parser.add_argument("--record", action="store_true",
                        help="include the recorder, as `./sar run` does by default")
    parser.add_argument("--profile", action="store_true",
                        help="run every node under cProfile and print its top functions")
    parser.add_argument("--repeat", type=int, default=1,
                        help="runs per team size; the median is reported (default 1)")
    parser.add_argument("--top", type=int, default=8,
                        help="functions per node role with --profile (default 8)")
    parser.add_argument("--plot", default=None, metavar="PNG",
                        help="draw CPU s per sim s by node role against the team size")


def _children(pid: int) -> list[int]:
    out = []
    try:
        for task in Path(f"/proc/{pid}/task").iterdir():
            text = (task / "children").read_text().split()
            out += [int(c) for c in text]
    except OSError:
        pass
    return out


def cpu_times(pid: int) -> tuple[float, float] | None:
    """(user, system) CPU seconds of a process so far (None if it is gone)."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
        fields = text[text.rindex(")") + 2:].split()
        tick = os.sysconf("SC_CLK_TCK")
        return int(fields[11]) / tick, int(fields[12]) / tick
    except (OSError, ValueError, IndexError):
        return None


def cpu_seconds(pid: int) -> float | None:
    """User + system CPU seconds of a process so far (None if it is gone)."""
    t = cpu_times(pid)
    return None if t is None else t[0] + t[1]


def calibration_seconds() -> float:
    """Wall seconds of a fixed CPU workload (Python loop + numpy), about 0.1 s on an idle
    core: measured beside each run, it shows how much of a slow figure the machine's load is."""
    import numpy as np

    t0 = time.perf_counter()
    acc = 0
    for i in range(300_000):
        acc += i % 7
    a = np.arange(200_000, dtype=np.float64)
    for _ in range(20):
        a = np.sqrt(a * a + 1.0)
    return round(time.perf_counter() - t0, 4)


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
        # pid -> (sim s, user CPU s, system CPU s) at the first and the latest sample while
        # the mission runs
        self.cpu_first: dict[int, tuple[float, float, float]] = {}
        self.cpu_last: dict[int, tuple[float, float, float]] = {}

    def __call__(self, launcher, status) -> None:
        running = status is not None and status.state in ("running", "")
        for label, pid in launcher.pids().items():
            for p in [pid, *_children(pid)]:
                kb = vm_hwm_kb(p)
                if kb:
                    self.peak_kb[p] = max(self.peak_kb.get(p, 0), kb)
                    self.labels.setdefault(p, label)
                cpu = cpu_times(p) if running else None
                if cpu is not None:
                    self.cpu_first.setdefault(p, (float(status.elapsed), *cpu))
                    self.cpu_last[p] = (float(status.elapsed), *cpu)
        if running:
            self.samples.append((time.monotonic(), float(status.elapsed)))

    def cpu_per_sim_second(self, system_only: bool = False) -> dict[str, float]:
        """Per node role: CPU seconds (user + system, or system alone) per sim second between
        the first and last samples."""
        from sar_common.profiling import role_of

        if len(self.samples) < 2:
            return {}
        sim_span = self.samples[-1][1] - self.samples[0][1]
        out: dict[str, float] = {}
        for p, (_, u1, s1) in self.cpu_last.items():
            _, u0, s0 = self.cpu_first[p]
            used = (s1 - s0) if system_only else (u1 - u0) + (s1 - s0)
            role = role_of(self.labels.get(p, str(p)))
            out[role] = out.get(role, 0.0) + used / max(sim_span, 1e-9)
        return {k: round(v, 3) for k, v in sorted(out.items(), key=lambda kv: -kv[1])}

    def total_mb(self) -> float:
        return sum(self.peak_kb.values()) / 1024.0

    def steady_rtf(self) -> float:
        if len(self.samples) < 2 or self.samples[-1][0] <= self.samples[0][0]:
            return float("nan")
        (w0, s0), (w1, s1) = self.samples[0], self.samples[-1]
        return (s1 - s0) / (w1 - w0)


FIXED_ROLES = ("sim", "radio_relay", "merge", "monitor", "recorder")


def bench_one(n: int, sim_seconds: float, seed: int, size: float, folder: Path,
              wall_limit: float, record: bool = False, profile: bool = False,
              top: int = 8, domain=None) -> dict:
    """One mission of `n` robots on the ROS domain `domain` (a DomainClaim; None: the
    caller's environment)."""
    from sar_bringup.mission.graph import MissionConfig
    from sar_bringup.mission.run_mission import generate_world_files, run
    from sar_sim.scenario import load_scenario

    with contextlib.redirect_stdout(io.StringIO()):
        path = generate_world_files(folder / "world", density=0.5, seed=seed, n_robots=n,
                                    size=size, radio_range=10.0)
    sc = load_scenario(path)
    cfg = MissionConfig(scenario=str(path), robot_ids=[r.id for r in sc.robots],
                        out_dir=str(folder / "run"), lockstep=True, record=record,
                        time_limit=sim_seconds, seed=seed,
                        victims_xy=[c for v in sc.victims for c in (v.x, v.y)])
    from sar_common.profiling import PROFILE_ENV, role_of, summarize

    sampler = MemorySampler()
    calibration = calibration_seconds()
    load0 = os.getloadavg()[0]
    prof_dir = folder / "profiles"
    saved = os.environ.get(PROFILE_ENV)
    if profile:
        os.environ[PROFILE_ENV] = str(prof_dir)   # the launcher wraps every node
    t0 = time.monotonic()
    try:
        report = run(cfg, quiet=True, wall_limit=wall_limit, faults=sampler, domain=domain)
    finally:
        if profile:
            if saved is None:
                os.environ.pop(PROFILE_ENV, None)
            else:
                os.environ[PROFILE_ENV] = saved
    per_node: dict[str, float] = {}
    for pid, kb in sampler.peak_kb.items():
        label = sampler.labels[pid]
        per_node[label] = per_node.get(label, 0.0) + kb / 1024.0
    robots_mb = sum(v for k, v in per_node.items() if role_of(k) not in FIXED_ROLES)
    out = {"state": report.get("state"), "sim_seconds": report.get("sim_time_s"),
           "wall_seconds": round(time.monotonic() - t0, 2),
           "real_time_factor": round(sampler.steady_rtf(), 3),
           "real_time_factor_total": round(float(report.get("real_time_factor", 0.0)), 3),
           "peak_memory_mb": round(sampler.total_mb(), 1), "processes": len(sampler.peak_kb),
           "memory_mb_per_robot": round(robots_mb / n, 1),
           "cpu_per_sim_second": sampler.cpu_per_sim_second(),
           "system_cpu_per_sim_second": sampler.cpu_per_sim_second(system_only=True),
           "load_average_start": round(load0, 2),
           "load_average_end": round(os.getloadavg()[0], 2),
           "calibration_s": calibration,
           "peak_memory_mb_per_node": {k: round(v, 1) for k, v in sorted(per_node.items())}}
    if record:   # the bag a user keeps: zstd chunks (the report's figure)
        out["bag_mb"] = report.get("bag_mb")
        out["bag_mb_per_sim_min"] = report.get("bag_mb_per_sim_min")
    if profile:
        out["profile"] = summarize(prof_dir, top=top) if prof_dir.is_dir() else {}
    return out


def _median_run(runs: list[dict]) -> dict:
    """The run with the median real-time factor, with every run's factor beside it."""
    if len(runs) == 1:
        return runs[0]
    ordered = sorted(runs, key=lambda r: r["real_time_factor"])
    best = dict(ordered[(len(ordered) - 1) // 2])
    best["real_time_factor_runs"] = [r["real_time_factor"] for r in runs]
    best["real_time_factor"] = round(statistics.median(best["real_time_factor_runs"]), 3)
    return best


def plot_growth(results: dict, path: str | Path) -> Path:
    """Line chart of CPU seconds per sim second by node role (and their total) against the
    team size, from the ``robots`` part of this benchmark's JSON."""
    import math

    from sar_bringup.experiments.plotting import line_chart

    sizes = sorted(results, key=int)
    roles = sorted({r for n in sizes for r in results[n].get("cpu_per_sim_second", {})},
                   key=lambda r: -max(results[n].get("cpu_per_sim_second", {}).get(r, 0.0)
                                      for n in sizes))
    series = {"total": ([sum(results[n].get("cpu_per_sim_second", {}).values()) for n in sizes],
                        [math.nan] * len(sizes))}
    shown, rest = roles[:4], roles[4:]   # the chart has six colours
    for role in shown:
        series[role] = ([results[n].get("cpu_per_sim_second", {}).get(role, math.nan)
                         for n in sizes], [math.nan] * len(sizes))
    if rest:
        series[" + ".join(rest)] = ([sum(results[n].get("cpu_per_sim_second", {}).get(r, 0.0)
                                         for r in rest) for n in sizes],
                                    [math.nan] * len(sizes))
    return line_chart(path, [int(n) for n in sizes], series,
                      "Mission graph: CPU seconds per sim second by node role",
                      "robots", "CPU s / sim s")


def print_profile(n: int, result: dict) -> None:
    cpu = result.get("cpu_per_sim_second", {})
    if cpu:
        print(f"  {n} robot(s), CPU s per sim s: "
              + ", ".join(f"{k} {v}" for k, v in cpu.items())
              + f" (total {round(sum(cpu.values()), 3)}, of it in the kernel "
              f"{round(sum(result.get('system_cpu_per_sim_second', {}).values()), 3)})",
              flush=True)
    for role, info in result.get("profile", {}).items():
        print(f"  {role} ({info['files']} process(es), {info['cpu_s']} s profiled CPU):",
              flush=True)
        for name, own, cum in info["top"]:
            print(f"    {own:8.3f} s own {cum:8.3f} s cum  {name}", flush=True)
        print("    project functions by cumulative time:", flush=True)
        for name, own, cum in info.get("top_cumulative", []):
            print(f"    {own:8.3f} s own {cum:8.3f} s cum  {name}", flush=True)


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
    if not 1 <= args.repeat <= 20:
        print(f"sar bench mission: --repeat must be 1..20, got {args.repeat}", file=sys.stderr)
        return 2
    from sar_bringup.mission.domain import DomainError, claim_domain

    try:   # a domain of its own, as `./sar run` has: benches never mix with other runs
        claim = claim_domain()
    except DomainError as e:
        print(f"sar bench mission: {e}", file=sys.stderr)
        return 2
    results = {}
    with tempfile.TemporaryDirectory(prefix="sar_bench_mission_") as tmp:
        root = Path(args.out) if args.out else Path(tmp)
        for n in counts:
            runs = [bench_one(n, sim_seconds, args.seed, args.size,
                              root / (f"robots_{n}" + (f"_run{k}" if args.repeat > 1 else "")),
                              args.wall_limit, record=args.record, profile=args.profile,
                              top=args.top, domain=claim)
                    for k in range(args.repeat)]
            r = _median_run(runs)
            results[str(n)] = r
            print(f"{n} robot(s): real-time factor {r['real_time_factor']} (with start-up "
                  f"{r['real_time_factor_total']}), peak memory {r['peak_memory_mb']} MB over "
                  f"{r['processes']} processes, {r['state']} after {r['sim_seconds']} sim s "
                  f"in {r['wall_seconds']} wall s; {r['memory_mb_per_robot']} MB per robot; "
                  f"load {r['load_average_start']}-{r['load_average_end']}, calibration "
                  f"{r['calibration_s']} s", flush=True)
            print_profile(n, r)
    if args.plot:
        print(f"plot: {plot_growth(results, args.plot)}", flush=True)
    print(json.dumps({"benchmark": "mission", "sim_seconds": sim_seconds, "record": args.record,
                      "profile": args.profile, "repeat": args.repeat, "cpus": os.cpu_count(),
                      "robots": results}))
    return 0 if all(r["state"] in ("success", "timeout") for r in results.values()) else 1
