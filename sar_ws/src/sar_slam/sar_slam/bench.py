"""`./sar bench slam`: per-update time and memory of the particle filter.

For 10, 30 and 100 particles at 360 beams, the filter runs over the same synthetic 90 s
drive through a rubble field (sar_slam.synthetic, density 0.35, 20 m x 20 m, 6 m laser,
default odometry noise). Reported per particle count: median and p95 wall time of a filter
update (ms), updates, map-tile memory at the end (MB, shared tiles counted once), and the peak
of Python-traced allocations during a separate traced pass over the first 30 s (MB,
tracemalloc; numpy buffers included). Wall time depends on what else the machine runs; the
CPU time of the process (time.process_time: OpenCV's worker threads included) is reported
beside it. With ``--area`` the 30-particle filter also maps an ``--area`` m square world
along a lawnmower path at 0.05 m to show the copy-on-write memory on a large map. The last
line printed is JSON.
"""

from __future__ import annotations

import argparse
import json
import time
import tracemalloc

import numpy as np

from sar_slam import synthetic
from sar_slam.particle_filter import ParticleFilterSlam, SlamConfig


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--particles", type=int, nargs="+", default=[10, 30, 100],
                        help="particle counts (default 10 30 100)")
    parser.add_argument("--duration", type=float, default=90.0, help="drive length (s)")
    parser.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    parser.add_argument("--area", type=float, default=0.0,
                        help="also map an AREA m square world with 30 particles (e.g. 50)")


def _run(run: synthetic.SimRun, particles: int, seed: int, steps: int | None = None
         ) -> ParticleFilterSlam:
    pf = ParticleFilterSlam(SlamConfig(particles=particles), np.random.default_rng(seed))
    n = len(run.stamps) if steps is None else min(steps, len(run.stamps))
    for k in range(n):
        pf.process(float(run.stamps[k]), run.odom[k], run.clean(k))
    return pf


def lawnmower_world(size: float, seed: int) -> synthetic.SimRun:
    """A size x size m rubble field driven in lanes 8 m apart (covers it with a 6 m laser)."""
    rng = np.random.default_rng(seed)
    lanes = np.arange(4.0, size - 3.0, 8.0)
    pts = []
    for i, y in enumerate(lanes):
        xs = (3.0, size - 3.0) if i % 2 == 0 else (size - 3.0, 3.0)
        pts += [(xs[0], y), (xs[1], y)]
    path = np.asarray(pts)
    dense = np.concatenate([np.linspace(path[i], path[i + 1], 200, endpoint=False)
                            for i in range(len(path) - 1)])
    world, meta = synthetic.make_world(rng, size, 0.1, 0.25, dense, clearance=1.0)
    length = float(np.sum(np.hypot(*np.diff(path, axis=0).T)))
    duration = length / 0.5
    return synthetic.simulate(seed=seed, duration=duration, dt=0.2, speed=0.5,
                              world=(world, meta), path=path)


def main(args: argparse.Namespace) -> int:
    t0 = time.monotonic()
    run = synthetic.simulate(seed=args.seed, density=0.35, duration=args.duration)
    print(f"bench slam: {len(run.stamps)} scans of {run.ranges.shape[1]} beams "
          f"(generated in {time.monotonic() - t0:.1f} s)")
    results = {}
    for n in args.particles:
        pf = _run(run, n, args.seed)
        times = np.asarray(pf.update_times_ms[1:])  # the first update only inserts a scan
        cpu = np.asarray(pf.update_cpu_ms[1:])
        tracemalloc.start()
        _run(run, n, args.seed, steps=int(min(30.0, args.duration) / 0.1))
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        results[str(n)] = {
            "update_ms_median": round(float(np.median(times)), 2),
            "update_ms_p95": round(float(np.percentile(times, 95)), 2),
            "update_cpu_ms_median": round(float(np.median(cpu)), 2),
            "update_cpu_ms_p95": round(float(np.percentile(cpu, 95)), 2),
            "updates": int(times.size),
            "map_tiles_mb": round(pf.memory_bytes() / 1e6, 2),
            "peak_traced_mb": round(peak / 1e6, 2),
        }
        r = results[str(n)]
        print(f"  {n:4d} particles: update median {r['update_ms_median']} ms, "
              f"p95 {r['update_ms_p95']} ms (CPU {r['update_cpu_ms_median']} / "
              f"{r['update_cpu_ms_p95']} ms) over {r['updates']} updates; map tiles "
              f"{r['map_tiles_mb']} MB, traced peak {r['peak_traced_mb']} MB")
    out = {"benchmark": "slam", "beams": int(run.ranges.shape[1]), "resolution": 0.05,
           "particles": results}
    if args.area > 0:
        big = lawnmower_world(args.area, args.seed)
        pf = _run(big, 30, args.seed)
        occ, meta = pf.map()
        full = 30 * occ.size * 4
        out["area"] = {"size_m": args.area, "particles": 30, "scans": len(big.stamps),
                       "map_cells": [int(occ.shape[0]), int(occ.shape[1])],
                       "map_tiles_mb": round(pf.memory_bytes() / 1e6, 2),
                       "full_copies_mb": round(full / 1e6, 2),
                       "update_ms_median": round(float(np.median(pf.update_times_ms[1:])), 2)}
        print(f"  {args.area} m area, 30 particles: map {occ.shape[1]} x {occ.shape[0]} cells, "
              f"tiles {out['area']['map_tiles_mb']} MB vs {out['area']['full_copies_mb']} MB "
              "for 30 full float32 copies")
    target = results.get("30", {}).get("update_ms_median")
    if target is not None:
        out["target_30_particles_ms"] = 30.0
        out["meets_target"] = bool(target <= 30.0)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    p = argparse.ArgumentParser(prog="sar bench slam")
    add_arguments(p)
    raise SystemExit(main(p.parse_args()))
