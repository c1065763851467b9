"""`./sar bench core`: real-time factor of the experiments' in-process mission runner
(``sar_bringup.mission_core.CoreMission``: the nodes' cores in one process, no ROS graph).

Per team size it generates the world as `./sar world` does (default 25 m, density 0.5), runs
a mission for ``--sim-seconds`` (or to the victim) ``--repeat`` times and reports the median
real-time factor (sim seconds per wall second of ``CoreMission.run``), with the load average
and a calibration workload beside each run (``bench_mission.calibration_seconds``).

Every run also reports ``components_cpu_s``: the thread CPU seconds spent in each component
(simulator step, SLAM, explorer, ground station, message round trips), timed by light
wrappers around the runner's calls, so the split is not skewed by a profiler's per-call cost.
``--breakdown`` adds the thread CPU of the parts inside them (SLAM's map integration, scan
matching and likelihood fields, the explorer's wavefront, percolator, path follower, ...;
``BREAKDOWN``), timed the same way. ``--profile`` runs the missions under cProfile and
prints, per component, the share of the time and the functions with the largest own time, so
the bottleneck of the runner is visible in one run.

``--fig5-9 K`` estimates the wall time of fig. 5.9 at full scale (1/2/3 robots x percolator /
nearest frontier x 20 seeds, 25 m, 600 s, SLAM on, unlimited communication, as
``./sar experiment fig5_9`` at that scale) from K measured missions per configuration (seeds
1..K): sum over configurations of (mean CPU seconds of a mission x 20), divided by
``--jobs`` -- the wall time on ``--jobs`` otherwise idle cores (the missions are single-
threaded); the wall-clock figure of the same sum is printed beside it, which on a shared
machine is larger.

The last printed line is JSON.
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

# Component -> the function whose cumulative time is that component's cost per step.
COMPONENTS = {
    "simulator": ("sar_sim/simulator.py", "step"),
    "slam": ("sar_slam/slam_messages.py", "on_scan"),
    "explorer": ("sar_explore/explore_messages.py", "on_pose"),
    "ground_station": ("sar_bringup/mission_core.py", "tick"),
    "message_round_trips": ("sar_bringup/mission_core.py", "_wire"),
}

# --breakdown: inner functions timed by thread-CPU wrappers (no profiler), as (label, module,
# attribute): each figure is the inclusive time of that function's calls (indented labels
# are parts of the one above). A function a module imported by name is wrapped there.
BREAKDOWN = (
    ("slam: filter updates", "sar_slam.particle_filter", "ParticleFilterSlam._update"),
    ("slam:   map integration (eqs. 3.14/3.15)", "sar_slam.particle_filter",
     "ParticleFilterSlam._integrate_windows"),
    ("slam:     ray cells (cv2.polylines)", "sar_slam.particle_filter", "batch_cells"),
    ("slam:     log-odds update", "sar_slam.particle_filter", "update_logodds_cells"),
    ("slam:   scan matching (hill climb)", "sar_slam.particle_filter", "hill_climb"),
    ("slam:   likelihood fields", "sar_slam.particle_filter", "ParticleFilterSlam._fields"),
    ("slam:     distance transform", "sar_slam.measurement_model", "distance_fields"),
    ("slam: pose estimate of every scan", "sar_slam.particle_filter",
     "ParticleFilterSlam.estimate"),
    ("explorer: Explorer.step", "sar_explore.explorer", "Explorer.step"),
    ("explorer:   wavefront (Dijkstra)", "sar_explore.explorer", "wavefront"),
    ("explorer:   percolator", "sar_explore.percolator", "Percolator.evaluate"),
    ("explorer:   path follower", "sar_explore.path_follower", "PathFollower.compute"),
    ("explorer:   victim-sensor coverage", "sar_explore.search_coverage",
     "SearchCoverage.add_view"),
    ("explorer:   goal paths", "sar_explore.goal_selection", "plan_on_field"),
    ("explorer:   information gain (eq. 4.9)", "sar_explore.goal_selection",
     "information_gain_map"),
    ("simulator: ray casting", "sar_sim.raycast", "GridRaycaster.cast"),
)



def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robots", default="1,3", help="team sizes, comma separated")
    parser.add_argument("--sim-seconds", type=float, default=60.0,
                        help="sim-time limit of each mission (default 60)")
    parser.add_argument("--particles", type=int, default=30, help="SLAM particles (30)")
    parser.add_argument("--size", type=float, default=25.0, help="world side (m)")
    parser.add_argument("--density", type=float, default=0.5, help="obstacle density")
    parser.add_argument("--comm", default="radio", choices=("radio", "unlimited"))
    parser.add_argument("--strategy", default="percolator",
                        choices=("percolator", "nearest_frontier", "utility"))
    parser.add_argument("--seed", type=int, default=1, help="world and noise seed")
    parser.add_argument("--repeat", type=int, default=3, help="runs per team size (median)")
    parser.add_argument("--profile", action="store_true", help="cProfile the missions")
    parser.add_argument("--top", type=int, default=12, help="functions shown with --profile")
    parser.add_argument("--breakdown", action="store_true",
                        help="thread CPU of the SLAM, explorer and simulator parts (BREAKDOWN)")
    parser.add_argument("--fig5-9", dest="fig5_9", type=int, default=0, metavar="K",
                        help="estimate fig. 5.9 at full scale from K missions per configuration")
    parser.add_argument("--jobs", type=int, default=2, help="worker processes for --fig5-9")


def _world(folder: Path, n: int, seed: int, size: float, density: float) -> Path:
    from sar_bringup.mission.run_mission import generate_world_files

    with contextlib.redirect_stdout(io.StringIO()):
        return generate_world_files(folder, density=density, seed=seed, n_robots=n, size=size,
                                    radio_range=10.0)


class _Timed:
    """Callable wrapper adding the time of each call to `totals[name]`: thread CPU time, or
    another `clock` (e.g. time.perf_counter for wall time)."""

    def __init__(self, fn, totals: dict, name: str, clock=time.thread_time) -> None:
        self.fn, self.totals, self.name, self.clock = fn, totals, name, clock

    def __call__(self, *args, **kwargs):
        t0 = self.clock()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.totals[self.name] = self.totals.get(self.name, 0.0) + self.clock() - t0


@contextlib.contextmanager
def _breakdown(totals: dict):
    """Wrap every BREAKDOWN function for the duration of the block (thread CPU per label)."""
    import importlib

    undo = []
    try:
        for label, module, attr in BREAKDOWN:
            owner = importlib.import_module(module)
            *path, name = attr.split(".")
            for part in path:
                owner = getattr(owner, part)
            fn = owner.__dict__[name] if isinstance(owner, type) else getattr(owner, name)

            def timed(*args, _fn=fn, _label=label, **kwargs):
                t0 = time.thread_time()
                try:
                    return _fn(*args, **kwargs)
                finally:
                    totals[_label] = totals.get(_label, 0.0) + time.thread_time() - t0

            setattr(owner, name, timed)
            undo.append((owner, name, fn))
        yield
    finally:
        for owner, name, fn in reversed(undo):
            setattr(owner, name, fn)


def _time_components(mission, totals: dict) -> None:
    """Wrap the runner's component calls (instance attributes, and the module's message
    round trip) so their CPU time is summed in `totals`."""
    mission.sim.step = _Timed(mission.sim.step, totals, "simulator")
    for adapter in mission.slam.values():
        adapter.on_scan = _Timed(adapter.on_scan, totals, "slam")
    for adapter in mission.explore.values():
        adapter.on_pose = _Timed(adapter.on_pose, totals, "explorer")
    mission.station.tick = _Timed(mission.station.tick, totals, "ground_station")


def _components(stats) -> dict[str, float]:
    out = {}
    for name, (path_part, func) in COMPONENTS.items():
        out[name] = round(sum(cum for (path, _, fn), (_, _, _, cum, _) in stats.stats.items()
                              if fn == func and path.endswith(path_part)), 3)
    return out


def bench_one(n: int, args: argparse.Namespace, folder: Path) -> dict:
    import cProfile
    import pstats

    from sar_bringup import mission_core
    from sar_bringup.experiments.bench_mission import calibration_seconds
    from sar_bringup.mission_core import CoreMission
    from sar_common.profiling import _short

    path = _world(folder, n, args.seed, args.size, args.density)
    calibration = calibration_seconds()
    load0 = os.getloadavg()[0]
    mission = CoreMission(path, strategy=args.strategy, comm=args.comm, seed=args.seed,
                          time_limit=args.sim_seconds, particles=args.particles)
    totals: dict[str, float] = {}
    _time_components(mission, totals)
    wire = mission_core._wire
    mission_core._wire = _Timed(wire, totals, "message_round_trips")
    profiler = cProfile.Profile() if args.profile else None
    parts: dict[str, float] = {}
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        with _breakdown(parts) if getattr(args, "breakdown", False) else contextlib.nullcontext():
            if profiler is not None:
                profiler.enable()
            result = mission.run()
            if profiler is not None:
                profiler.disable()
    finally:
        mission_core._wire = wire
    wall, cpu = time.perf_counter() - t0, time.process_time() - c0
    out = {"state": result["state"], "sim_seconds": round(result["sim_time"], 2),
           "wall_seconds": round(wall, 3), "cpu_seconds": round(cpu, 3),
           "real_time_factor": round(result["sim_time"] / wall, 3),
           "cpu_real_time_factor": round(result["sim_time"] / max(cpu, 1e-9), 3),
           "path_length_total": round(result["path_length_total"], 4),
           "components_cpu_s": {k: round(v, 3) for k, v in
                                sorted(totals.items(), key=lambda kv: -kv[1])},
           "load_average_start": round(load0, 2),
           "load_average_end": round(os.getloadavg()[0], 2), "calibration_s": calibration}
    if parts:
        out["breakdown_cpu_s"] = {label: round(parts.get(label, 0.0), 3)
                                  for label, _, _ in BREAKDOWN}
    if profiler is not None:
        stats = pstats.Stats(profiler)
        rows = sorted(((_short(p, line, fn), own, cum)
                       for (p, line, fn), (_, _, own, cum, _) in stats.stats.items()),
                      key=lambda r: -r[1])[:args.top]
        out["profile"] = {"total_s": round(float(stats.total_tt), 3),
                          "components_s": _components(stats),
                          "top": [[name, round(own, 3), round(cum, 3)]
                                  for name, own, cum in rows]}
    return out


def _median(runs: list[dict]) -> dict:
    ordered = sorted(runs, key=lambda r: r["real_time_factor"])
    best = dict(ordered[(len(ordered) - 1) // 2])
    if len(runs) > 1:
        best["real_time_factor_runs"] = [r["real_time_factor"] for r in runs]
        best["real_time_factor"] = round(statistics.median(best["real_time_factor_runs"]), 3)
    return best


def _fig5_9_mission(item: tuple[dict, int]) -> dict:
    from sar_bringup.mission_core import run_core_mission

    config, seed = item
    t0, c0 = time.perf_counter(), time.process_time()
    out = run_core_mission(config, seed)
    return {"robots": config["robots"], "strategy": config["strategy"], "seed": seed,
            "wall_seconds": round(time.perf_counter() - t0, 2),
            "cpu_seconds": round(time.process_time() - c0, 2),
            "sim_seconds": round(out["sim_time"], 1), "success": bool(out["success"])}


def fig5_9_estimate(k: int, jobs: int) -> dict:
    """Measure k missions per fig. 5.9 configuration at full scale; extrapolate to 20 seeds."""
    import multiprocessing as mp

    items = [({"robots": n, "strategy": s, "size": 25.0, "density": 0.5, "comm": "unlimited",
               "merge": True, "time_limit": 600.0}, seed)
             for n in (1, 2, 3) for s in ("percolator", "nearest_frontier")
             for seed in range(1, k + 1)]
    t0 = time.perf_counter()
    if jobs > 1:
        with mp.get_context("spawn").Pool(jobs) as pool:
            runs = pool.map(_fig5_9_mission, items, chunksize=1)
    else:
        runs = [_fig5_9_mission(i) for i in items]
    elapsed = time.perf_counter() - t0
    per_config = {}
    for n in (1, 2, 3):
        for s in ("percolator", "nearest_frontier"):
            rs = [r for r in runs if r["robots"] == n and r["strategy"] == s]
            per_config[f"{n}/{s}"] = {
                "missions": len(rs),
                "mean_wall_s": round(statistics.mean(r["wall_seconds"] for r in rs), 2),
                "mean_cpu_s": round(statistics.mean(r["cpu_seconds"] for r in rs), 2),
                "mean_sim_s": round(statistics.mean(r["sim_seconds"] for r in rs), 1),
                "successes": sum(r["success"] for r in rs)}
    serial = sum(v["mean_cpu_s"] * 20 for v in per_config.values())
    serial_wall = sum(v["mean_wall_s"] * 20 for v in per_config.values())
    return {"missions_measured": len(runs), "jobs": jobs,
            "measured_elapsed_s": round(elapsed, 1),
            "estimate_minutes": round(serial / jobs / 60.0, 1),
            "estimate_serial_minutes": round(serial / 60.0, 1),
            "estimate_wall_clock_minutes": round(serial_wall / jobs / 60.0, 1),
            "per_config": per_config, "runs": runs}


def main(args: argparse.Namespace) -> int:
    from sar_bringup.experiments.bench import team_sizes

    try:
        counts = team_sizes(args.robots)
    except ValueError as e:
        print(f"sar bench core: {e}", file=sys.stderr)
        return 2
    if not args.sim_seconds > 0 or not 1 <= args.repeat <= 20 or not 1 <= args.particles \
            or not args.size > 0 or not 0.0 <= args.density <= 1.0 or not 1 <= args.jobs <= 64:
        print("sar bench core: --sim-seconds, --size must be > 0, --repeat 1..20, --particles "
              ">= 1, --density 0..1, --jobs 1..64", file=sys.stderr)
        return 2
    results = {}
    with tempfile.TemporaryDirectory(prefix="sar_bench_core_") as tmp:
        for n in counts:
            runs = [bench_one(n, args, Path(tmp) / f"robots_{n}_{k}")
                    for k in range(args.repeat)]
            r = _median(runs)
            results[str(n)] = r
            print(f"{n} robot(s): real-time factor {r['real_time_factor']} "
                  f"(runs {r.get('real_time_factor_runs', [r['real_time_factor']])}), CPU-based "
                  f"{r['cpu_real_time_factor']}, {r['state']} after {r['sim_seconds']} sim s, "
                  f"path {r['path_length_total']} m; load {r['load_average_start']}-"
                  f"{r['load_average_end']}, calibration {r['calibration_s']} s", flush=True)
            comp = r["components_cpu_s"]
            print("  CPU s per sim s: " + ", ".join(
                f"{k} {v / max(r['sim_seconds'], 1e-9):.4f}" for k, v in comp.items())
                + f" (process {r['cpu_seconds'] / max(r['sim_seconds'], 1e-9):.4f})",
                flush=True)
            for label, v in r.get("breakdown_cpu_s", {}).items():
                print(f"    {label:44s} {1e3 * v / max(r['sim_seconds'], 1e-9):7.2f} ms CPU "
                      "per sim s", flush=True)
            prof = r.get("profile")
            if prof:
                total = max(prof["total_s"], 1e-9)
                print("  components: " + ", ".join(
                    f"{k} {v} s ({100 * v / total:.0f} %)"
                    for k, v in prof["components_s"].items()), flush=True)
                for name, own, cum in prof["top"]:
                    print(f"    {own:8.3f} s own {cum:8.3f} s cum  {name}", flush=True)
    out = {"benchmark": "core", "particles": args.particles, "size": args.size,
           "density": args.density, "comm": args.comm, "sim_seconds": args.sim_seconds,
           "repeat": args.repeat, "cpus": os.cpu_count(), "robots": results}
    if args.fig5_9 > 0:
        est = fig5_9_estimate(args.fig5_9, args.jobs)
        out["fig5_9"] = est
        print(f"fig. 5.9 full scale: {est['missions_measured']} missions measured in "
              f"{est['measured_elapsed_s']} s with {args.jobs} jobs; estimate for 120 missions "
              f"{est['estimate_minutes']} min on {args.jobs} idle cores (from CPU time; from "
              f"this machine's wall clock {est['estimate_wall_clock_minutes']} min)", flush=True)
        for name, v in est["per_config"].items():
            print(f"  {name}: {v['mean_cpu_s']} CPU s ({v['mean_wall_s']} s wall) per mission, "
                  f"{v['mean_sim_s']} sim s, "
                  f"{v['successes']}/{v['missions']} reached the victim", flush=True)
    print(json.dumps(out))
    return 0
