"""`./sar slam BAG --out DIR` on bags written from simulated data: TUM trajectory with one pose
per scan at its header stamp, a map, determinism, and clean failures on bad input."""

import argparse
import math
import subprocess
from pathlib import Path

import numpy as np
import pytest
import slam_bag

import sar_slam.synthetic as ts
from sar_common.map_io import load_map
from sar_slam import offline

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[4]
T0 = 1_700_000_000_000_000_000  # absolute Unix stamps (ns)


def args_for(bag, out, **kw) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    offline.add_arguments(p)
    argv = [str(bag), "--out", str(out), "--quiet"]
    for k, v in kw.items():
        argv.append("--" + k.replace("_", "-"))
        argv.extend(str(x) for x in (v if isinstance(v, list | tuple) else [v]))
    return p.parse_args(argv)


def read_tum(path: Path) -> tuple[list[str], np.ndarray]:
    rows = [line.split() for line in path.read_text().splitlines()]
    stamps = [r[0] for r in rows]
    vals = np.array([[float(v) for v in r[1:]] for r in rows])
    yaw = 2 * np.arctan2(vals[:, 5], vals[:, 6])
    return stamps, np.column_stack([vals[:, 0], vals[:, 1], yaw])


@pytest.fixture(scope="module")
def sim_bag(tmp_path_factory):
    # 20 Hz odometry, 10 Hz scans from a 180 deg, 0.5 deg scanner 0.15 m ahead of the base.
    lp = (0.15, 0.0, 0.0)
    run = ts.simulate(seed=31, density=0.4, duration=40.0, dt=0.05, beams=361, fov=math.pi,
                      laser_pose=lp)
    d = tmp_path_factory.mktemp("bag")
    bag = d / "run.mcap"
    n = slam_bag.write_bag(bag, run, scan_every=2, t0_ns=T0)
    return bag, run, n, lp


def test_offline_run_writes_trajectory_and_map(sim_bag, tmp_path):
    bag, run, n, lp = sim_bag
    out = tmp_path / "out"
    assert offline.main(args_for(bag, out, laser_pose=list(lp), particles=10, seed=1)) == 0
    stamps, est = read_tum(out / "trajectory.txt")
    assert len(stamps) == n
    # Header stamps written exactly (sec.nanosec), in input order.
    expect = [T0 + int(round(t * 1e9)) for t in run.stamps[::2]]
    assert stamps == [f"{e // 10**9}.{e % 10**9:09d}" for e in expect]
    gt = ts.relative_to_start(run.truth[::2])
    _, dr = read_tum(out / "odometry.txt")
    ate, ate_dr = ts.ate_rmse(est, gt), ts.ate_rmse(dr, gt)
    assert ate <= 0.10 and ate < ate_dr, (ate, ate_dr)
    occ, meta = load_map(out / "map.yaml")
    assert (occ == 100).sum() > 500 and (occ == 0).sum() > 5000
    assert meta.resolution == pytest.approx(0.05)
    # the back end's map, of trajectory.txt: the same place within a few cells
    occ2, meta2 = load_map(out / "map_corrected.yaml")
    assert (occ2 == 100).sum() > 500 and meta2.resolution == pytest.approx(0.05)
    assert np.abs(_known_box(occ2, meta2) - _known_box(occ, meta)).max() < 0.5
    assert abs((occ2 >= 0).sum() / (occ >= 0).sum() - 1.0) < 0.2


def _known_box(occ, meta) -> np.ndarray:
    """(x0, y0, x1, y1) m of a map's known cells."""
    rows, cols = np.nonzero(occ >= 0)
    r = meta.resolution
    return np.array([meta.origin_x + cols.min() * r, meta.origin_y + rows.min() * r,
                     meta.origin_x + cols.max() * r, meta.origin_y + rows.max() * r])


def test_laser_pose_and_range_come_from_the_bag(tmp_path):
    # The laser 0.15 m ahead and 0.05 m left of the base, turned 0.1 rad, written as two
    # static transforms; no --laser-pose given.
    lp = (0.15, 0.05, 0.1)
    run = ts.simulate(seed=32, density=0.4, duration=30.0, dt=0.1, beams=181, fov=math.pi,
                      laser_pose=lp)
    bag = tmp_path / "tf.mcap"
    n = slam_bag.write_bag(bag, run, t0_ns=T0, laser_tf=lp)
    out = tmp_path / "out"
    summary = offline.run(args_for(bag, out, particles=10, seed=2))
    s = summary["settings"]
    assert s["laser_pose"] == pytest.approx(list(lp), abs=1e-4), s
    assert s["laser_pose_from"] == "tf base_link -> laser"
    returns = run.ranges[np.isfinite(run.ranges)]
    assert s["max_range_used"] == pytest.approx(min(np.quantile(returns, 0.99),
                                                    run.range_max - 1e-3), abs=0.1)
    stamps, est = read_tum(out / "trajectory.txt")
    assert len(stamps) == n
    ate = ts.ate_rmse(est, ts.relative_to_start(run.truth))
    assert ate <= 0.10, ate


def test_same_bag_and_seed_give_the_same_trajectory(sim_bag, tmp_path):
    bag, _, _, lp = sim_bag
    texts = []
    for i in range(2):
        out = tmp_path / f"o{i}"
        assert offline.main(args_for(bag, out, laser_pose=list(lp), particles=6, seed=4)) == 0
        texts.append((out / "trajectory.txt").read_text())
    assert texts[0] == texts[1]


def test_loops_backend_keeps_the_refined_path_when_no_loop_is_closed(sim_bag, tmp_path):
    # 40 s on one stretch of the loop: nothing is revisited, so `loops` must give exactly
    # the `refine` trajectory and say that it closed nothing.
    bag, _, _, lp = sim_bag
    texts, summaries = [], []
    for backend in ("refine", "loops"):
        out = tmp_path / backend
        summaries.append(offline.run(args_for(bag, out, laser_pose=list(lp), particles=6,
                                              seed=4, backend=backend)))
        texts.append((out / "trajectory.txt").read_text())
    assert texts[0] == texts[1]
    assert summaries[1]["backend_stats"]["loop_closure"]["loops"] == 0
    assert "loop_closure" not in summaries[0]["backend_stats"]


def test_bad_input_exits_2_with_one_line(sim_bag, tmp_path, capsys):
    bag, _, _, _ = sim_bag
    assert offline.main(args_for(tmp_path / "missing.mcap", tmp_path / "o")) == 2
    assert "bag not found" in capsys.readouterr().err
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file at all")
    assert offline.main(args_for(junk, tmp_path / "o")) == 2
    err = capsys.readouterr().err
    assert "not an MCAP file" in err and err.count("\n") == 1
    assert offline.main(args_for(bag, tmp_path / "o", scan_topic="/nope")) == 2
    assert "scan topic /nope not found" in capsys.readouterr().err
    assert offline.main(args_for(bag, tmp_path / "o", odom_topic="/nope")) == 2
    assert "odometry topic /nope not found" in capsys.readouterr().err
    # A bag cut short (recorder killed): everything before the damage is used, or a clean 2.
    cut = tmp_path / "cut.mcap"
    data = bag.read_bytes()
    cut.write_bytes(data[: len(data) // 3])
    code = offline.main(args_for(cut, tmp_path / "cut_out", particles=4))
    assert code in (0, 2)
    if code == 0:
        assert (tmp_path / "cut_out" / "trajectory.txt").is_file()


def test_sar_command_dispatches_to_offline(tmp_path):
    res = subprocess.run([str(ROOT / "sar"), "slam", str(tmp_path / "none.mcap"), "--out",
                          str(tmp_path / "o")], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert "bag not found" in res.stderr.strip().splitlines()[-1]


def test_long_range_laser_with_an_odometry_jump(tmp_path):
    # A 40 m hall with sparse rubble seen by an 80 m, 360 x 1 deg laser mounted off the base
    # (no-returns as inf), odometry at twice the scan rate and a 5 m odometry jump halfway.
    lp = (0.1, 0.0, 0.0)
    run = ts.simulate(seed=5, density=0.1, size=40.0, duration=40.0, dt=0.1, beams=360,
                      max_range=80.0, laser_pose=lp)
    half = len(run.stamps) // 2
    run.odom[half:, 0] += 5.0
    bag = tmp_path / "hall.mcap"
    n = slam_bag.write_bag(bag, run, scan_every=2, t0_ns=T0)
    out = tmp_path / "out"
    summary = offline.run(args_for(bag, out, laser_pose=list(lp)))
    assert summary["ok"] and summary["warnings"].get("odometry_jump", 0) == 1, summary
    s = summary["settings"]
    assert 1.0 <= s["max_range_used"] <= 15.0 and s["laser_pose_from"] == "--laser-pose"
    _, est = read_tum(out / "trajectory.txt")
    gt = ts.relative_to_start(run.truth[::2])
    assert len(est) == n
    ate = ts.ate_rmse(est, gt)
    assert ate <= 0.10, ate
    # Scan-to-scan motion as accurate as the map allows (the back end): < 1 cm, < 0.3 deg.
    from sar_slam.backend import relative
    de, dt = relative(est[:-1], est[1:]), relative(gt[:-1], gt[1:])
    assert np.hypot(*(de[:, :2] - dt[:, :2]).T).mean() < 0.01
    assert np.degrees(np.abs(de[:, 2] - dt[:, 2])).mean() < 0.3
