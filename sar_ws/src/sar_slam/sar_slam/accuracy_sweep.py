"""Accuracy sweep of the SLAM filter on simulated runs with ground truth.

    ./sar exec -- python -m sar_slam.accuracy_sweep [--world loop|sar_sim] [--densities ...]
        [--seeds ...] [--duration 180] [--particles 30] [--proposal scan_match]
        [--linear-update M] [--angular-update RAD] [--out F]

Per run: ATE RMSE (rigid alignment, TUM style) of the final corrected trajectory (one pose per
scan) and of dead reckoning, their ratio, the path length, and the share of observed map cells
that agree with the true world, in the frame the ATE is measured in (the map taken through the
same trajectory alignment; free cells at the cell centre, occupied cells within one cell, since
a return marks a surface that lies on a cell boundary as often as not). The strict centre-only
figure and the figure without alignment (map frame = true start pose) are reported too.
Worlds: "loop" = sar_slam.synthetic's rubble field driven along a closed loop; "sar_sim" =
sar_sim.world.generate_world (25 m x 25 m at 0.1 m, the project's default) driven by a
clearance-seeking wander. Default odometry noise, 360 beams, 6 m range, 10 Hz. The last line
printed is JSON with every run and the aggregate.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from sar_common.grid import GridMeta
from sar_slam import synthetic as ts
from sar_slam.particle_filter import ParticleFilterSlam, SlamConfig


def one_run(world: str, density: float, seed: int, duration: float, particles: int,
            proposal: str, linear_update: float | None = None,
            angular_update: float | None = None) -> dict:
    """One simulated run; linear_update (m) / angular_update (rad) override the filter's
    update thresholds (None: SlamConfig defaults)."""
    if world == "sar_sim":
        from sar_sim.world import WorldParams, generate_world

        g = generate_world(WorldParams(density=density, n_robots=1, n_victims=0), seed)
        meta = GridMeta(g.world.meta.resolution, g.world.meta.origin_x, g.world.meta.origin_y)
        run = ts.simulate(seed=seed, duration=duration, world=(g.world.occupied, meta))
    else:
        run = ts.simulate(seed=seed, density=density, duration=duration)
    t0 = time.monotonic()
    gating = {}
    if linear_update is not None:
        gating["linear_update"] = linear_update
    if angular_update is not None:
        gating["angular_update"] = angular_update
    pf = ParticleFilterSlam(SlamConfig(particles=particles, proposal=proposal, **gating),
                            np.random.default_rng(seed))
    for k in range(len(run.stamps)):
        pf.process(float(run.stamps[k]), run.odom[k], run.clean(k))
    wall = time.monotonic() - t0
    _, est = pf.trajectory()
    gt = ts.relative_to_start(run.truth)
    ate, ate_dr = ts.ate_rmse(est, gt), ts.ate_rmse(run.odom, gt)
    occ, meta = pf.map()
    al = ts.rigid_alignment(est, gt)
    agree, cells = ts.map_agreement(occ, meta, run.world, run.meta, run.truth[0], 1, al)
    strict, _ = ts.map_agreement(occ, meta, run.world, run.meta, run.truth[0], 0, al)
    unaligned, _ = ts.map_agreement(occ, meta, run.world, run.meta, run.truth[0], 1)
    return {"world": world, "density": density, "seed": seed,
            "path_m": round(float(np.sum(np.hypot(*np.diff(gt[:, :2], axis=0).T))), 1),
            "ate_m": round(ate, 4), "ate_dead_reckoning_m": round(ate_dr, 4),
            "ratio": round(ate_dr / max(ate, 1e-9), 1), "map_agree": round(agree, 4),
            "map_agree_strict": round(strict, 4), "map_agree_unaligned": round(unaligned, 4),
            "ate_unaligned_m": round(ts.ate_rmse(est, gt, align=False), 4),
            "observed_cells": cells,
            "updates": pf.n_updates, "update_ms_median": round(float(np.median(
                pf.update_times_ms[1:])), 1),
            "update_cpu_ms_median": round(float(np.median(pf.update_cpu_ms[1:])), 1),
            "filter_cpu_s": round(float(np.sum(pf.update_cpu_ms)) / 1e3, 2),
            "wall_s": round(wall, 1)}


def main() -> int:
    p = argparse.ArgumentParser(prog="accuracy_sweep")
    p.add_argument("--world", choices=("loop", "sar_sim"), default="loop")
    p.add_argument("--densities", type=float, nargs="+", default=[0.2, 0.3, 0.4, 0.5, 0.6])
    p.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    p.add_argument("--duration", type=float, default=180.0)
    p.add_argument("--particles", type=int, default=30)
    p.add_argument("--proposal", default="scan_match")
    p.add_argument("--linear-update", type=float, default=None,
                   help="filter update after this translation (m; default SlamConfig's)")
    p.add_argument("--angular-update", type=float, default=None,
                   help="filter update after this rotation (rad; default SlamConfig's)")
    p.add_argument("--out", default="", help="also write the JSON here")
    a = p.parse_args()
    rows = []
    for d in a.densities:
        for s in a.seeds:
            r = one_run(a.world, d, s, a.duration, a.particles, a.proposal, a.linear_update,
                        a.angular_update)
            rows.append(r)
            print(" ".join(f"{k}={v}" for k, v in r.items()), flush=True)
    ate = np.array([r["ate_m"] for r in rows])
    summary = {"runs": rows, "n": len(rows), "ate_max_m": float(ate.max()),
               "ate_mean_m": round(float(ate.mean()), 4),
               "ratio_min": min(r["ratio"] for r in rows),
               "map_agree_min": min(r["map_agree"] for r in rows),
               "filter_cpu_s_mean": round(float(np.mean([r["filter_cpu_s"] for r in rows])), 2),
               "all_pass": all(r["ate_m"] <= 0.10 and r["ratio"] >= 3.0
                               and r["map_agree"] >= 0.95 for r in rows)}
    text = json.dumps(summary)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
