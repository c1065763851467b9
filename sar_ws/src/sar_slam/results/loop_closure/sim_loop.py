"""Simulated big loops for the loop closure (session 17): write a bag, run `./sar slam` with
`--backend refine` and `loops`, print the ATE of each against the truth.

    ./sar exec -- python sar_ws/src/sar_slam/results/loop_closure/sim_loop.py \
        SEED SIZE DURATION NOISE OUT_DIR

A loop through sparse rubble (density 0.15) in a SIZE m world (sar_slam.synthetic.loop_path)
driven at 0.3 m/s for DURATION s, a 180-degree 180-beam laser of 8 m range at 5 Hz, wheel
odometry with the default alphas times NOISE.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[5]
sys.path.insert(0, str(ROOT / "sar_ws/src/sar_slam/test"))

import slam_bag  # noqa: E402

import sar_slam.synthetic as ts  # noqa: E402
from sar_common.motion import OdometryNoise  # noqa: E402
from sar_slam.relations import load_tum  # noqa: E402


def main(seed: int, size: float, duration: float, noise: float, out: Path) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    run = ts.simulate(seed=seed, density=0.15, duration=duration, dt=0.1, size=size,
                      beams=180, fov=math.pi, max_range=8.0,
                      noise=OdometryNoise(0.05 * noise, 0.01 * noise, 0.05 * noise,
                                          0.01 * noise))
    bag = out / "run.mcap"
    slam_bag.write_bag(bag, run, scan_every=2, t0_ns=1_700_000_000_000_000_000)
    gt = ts.relative_to_start(run.truth[::2])
    row = {"seed": seed, "size_m": size, "duration_s": duration, "noise": noise,
           "path_m": round(float(np.hypot(*np.diff(gt[:, :2], axis=0).T).sum()), 1)}
    for backend in ("refine", "loops"):
        d = out / backend
        subprocess.run([str(ROOT / "sar"), "slam", str(bag), "--out", str(d), "--backend",
                        backend, "--quiet", "--laser-pose", "0", "0", "0"], check=True,
                       stdout=subprocess.DEVNULL)
        _, poses = load_tum(d / "trajectory.txt")
        row[f"ate_{backend}_m"] = round(ts.ate_rmse(poses, gt), 3)
        if backend == "loops":
            _, odom = load_tum(d / "odometry.txt")
            row["ate_odometry_m"] = round(ts.ate_rmse(odom, gt), 3)
            lc = json.loads((d / "summary.json").read_text())["backend_stats"]["loop_closure"]
            row.update({"loops": lc["loops"], "loop_residual_before": lc.get(
                "loop_residual_before"), "kept": lc.get("kept")})
    print(json.dumps(row))
    return row


if __name__ == "__main__":
    main(int(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]),
         Path(sys.argv[5]))
