"""Build and score a dataset of real mission map pairs (not part of the package).

    ./sar run --robots 2 --seed S --size Z --density D --time-limit 120 --no-merge \\
        --out RUN --quiet
    ./sar exec -- python sar_ws/src/sar_merge/tools/mission_pairs.py extract OUT RUN [RUN ...]
    ./sar exec -- python sar_ws/src/sar_merge/tools/mission_pairs.py score OUT/*

``extract`` writes, per run, the /r1/map and /r2/map messages at 50 %, 75 % and 100 % of the
mission as map_server pairs (OUT/<run>[_f50|_f75]/r1.yaml, r2.yaml) and truth.json: the
start-pose transform compose(inverse(start_r1), start_r2) and ``fit``, the same from each
SLAM map frame's world pose fitted (least squares, rigid) to /rK/pose vs /rK/ground_truth.
``score`` prints one JSON line per pair: estimate_transform's outcome, its errors vs ``fit``
(translation at the centre of B's known area [m], rotation [deg]) and the verification at
the true transform (kappa, overlap share of the smaller map).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np


def _fit_rigid(p: np.ndarray, g: np.ndarray) -> np.ndarray:
    """(x, y, theta) of the rigid transform taking points p onto g (Kabsch)."""
    pm, gm = p.mean(0), g.mean(0)
    u, _, vt = np.linalg.svd((p - pm).T @ (g - gm))
    r = vt.T @ u.T
    if np.linalg.det(r) < 0:
        vt[-1] *= -1
        r = vt.T @ u.T
    t = gm - r @ pm
    return np.array([t[0], t[1], np.arctan2(r[1, 0], r[0, 0])])


def extract(out: Path, runs: list[Path]) -> None:
    import yaml
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import OccupancyGrid, Odometry
    from rclpy.serialization import deserialize_message

    from sar_common.bag import BagReader
    from sar_common.map_io import save_map
    from sar_common.messages import msg_to_grid
    from sar_common.motion import compose, inverse

    for run in runs:
        maps = {"/r1/map": [], "/r2/map": []}
        traj = {t: {} for t in ("/r1/pose", "/r2/pose", "/r1/ground_truth", "/r2/ground_truth")}
        for m in BagReader(run / "run.mcap").messages(list(maps) + list(traj)):
            if m.topic in maps:
                maps[m.topic].append(m)
                continue
            cls = Odometry if "ground" in m.topic else PoseWithCovarianceStamped
            msg = deserialize_message(m.data, cls)
            stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
            traj[m.topic][stamp] = (msg.pose.pose.position.x, msg.pose.pose.position.y)
        if not all(maps.values()):
            print(f"{run}: no maps of both robots, skipped")
            continue
        sc = yaml.safe_load((run / "world" / "scenario.yaml").read_text())
        st = {r["id"]: np.array([r["start"][k] for k in ("x", "y", "yaw")]) for r in sc["robots"]}
        fits = {}
        for rid in ("r1", "r2"):
            pose, gt = traj[f"/{rid}/pose"], traj[f"/{rid}/ground_truth"]
            ks = sorted(set(pose) & set(gt))
            fits[rid] = _fit_rigid(np.array([pose[k] for k in ks]), np.array([gt[k] for k in ks]))
        t_start = compose(inverse(st["r1"]), st["r2"])
        t_fit = compose(inverse(fits["r1"]), fits["r2"])
        snaps = {"": {t: v[-1] for t, v in maps.items()}}
        for frac in (0.5, 0.75):
            snaps[f"_f{int(frac * 100)}"] = {t: v[int(frac * len(v))] for t, v in maps.items()}
        for suffix, msgs in snaps.items():
            d = out / (run.name + suffix)
            for rid in ("r1", "r2"):
                occ, meta = msg_to_grid(deserialize_message(msgs[f"/{rid}/map"].data,
                                                            OccupancyGrid))
                save_map(d / f"{rid}.yaml", occ, meta)
            (d / "truth.json").write_text(json.dumps(
                {"x": float(t_start[0]), "y": float(t_start[1]), "theta": float(t_start[2]),
                 "fit": [float(v) for v in t_fit], "run": str(run)}))
        print(run.name, "start transform", t_start.round(3), "fitted", t_fit.round(3))


def score(dirs: list[Path]) -> None:
    from sar_common.map_io import load_map
    from sar_merge.geometry import frame_to_pixel_transform, pixel_to_frame, rigid_matrix
    from sar_merge.merger import MergeParams, estimate_transform
    from sar_merge.verification import MapAgreement

    params = MergeParams()
    for d in dirs:
        oa, ma = load_map(d / "r1.yaml")
        ob, mb = load_map(d / "r2.yaml")
        t = json.loads((d / "truth.json").read_text())
        truth = tuple(t["fit"])
        r = estimate_transform(oa, ma, ob, mb, params)
        rows, cols = np.nonzero(ob >= 0)
        c = (pixel_to_frame(mb) @ np.array([cols.mean(), rows.mean(), 1.0]))[:2]
        te_m, tt_m = rigid_matrix(r.x, r.y, r.theta), rigid_matrix(*truth)
        te = float(np.hypot(*((te_m - tt_m)[:2, :2] @ c + (te_m - tt_m)[:2, 2])))
        re = float(np.rad2deg(abs((r.theta - truth[2] + np.pi) % (2 * np.pi) - np.pi)))
        res = max(ma.resolution, mb.resolution)
        v = MapAgreement(oa, ob, params.verification).score(
            frame_to_pixel_transform(tt_m, ma, mb, res))
        print(json.dumps({"pair": d.name, "accepted": r.accepted, "te": round(te, 3),
                          "re": round(re, 2), "kappa": round(r.confidence, 3),
                          "kappa_truth": round(v.kappa, 3),
                          "overlap_truth": round(v.overlap_fraction, 3),
                          "sec": round(r.seconds, 2), "reason": r.reason}), flush=True)


if __name__ == "__main__":
    if len(sys.argv) < 3 or sys.argv[1] not in ("extract", "score"):
        print("usage: mission_pairs.py extract OUT RUN... | score PAIR_DIR...", file=sys.stderr)
        sys.exit(2)
    if sys.argv[1] == "extract":
        extract(Path(sys.argv[2]), [Path(a) for a in sys.argv[3:]])
    else:
        score([Path(a) for a in sys.argv[2:]])
