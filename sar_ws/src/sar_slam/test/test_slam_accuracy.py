"""SLAM on simulated runs with ground truth: accuracy, map agreement, determinism, and the
scan pipeline on data shaped like real laser logs.

The full-size sweep (30 particles, 10 Hz scans, more seeds and densities) is
accuracy_sweep.py; these runs use 10 particles and 5 Hz scans to keep the unit suite fast --
the criteria are the same.
"""

import math

import numpy as np
import pytest

import sar_slam.synthetic as ts
from sar_common.motion import OdometryNoise
from sar_slam.particle_filter import ParticleFilterSlam, SlamConfig


def run_slam(run: ts.SimRun, config: SlamConfig, seed: int) -> ParticleFilterSlam:
    pf = ParticleFilterSlam(config, np.random.default_rng(seed))
    for k in range(len(run.stamps)):
        est = pf.process(float(run.stamps[k]), run.odom[k], run.clean(k))
        assert est.accepted
    return pf


@pytest.mark.parametrize("seed,density", [(11, 0.2), (12, 0.5)])
def test_three_minute_run_is_accurate(seed, density):
    run = ts.simulate(seed=seed, density=density, duration=180.0, dt=0.2)
    pf = run_slam(run, SlamConfig(particles=10), seed)
    stamps, est = pf.trajectory()
    assert len(stamps) == len(run.stamps)  # one pose for every input scan
    gt = ts.relative_to_start(run.truth)
    ate = ts.ate_rmse(est, gt)
    ate_dr = ts.ate_rmse(run.odom, gt)
    path_len = float(np.sum(np.hypot(*np.diff(gt[:, :2], axis=0).T)))
    assert path_len > 45.0
    assert ate <= 0.10, (ate, ate_dr)
    assert ate * 3.0 <= ate_dr, (ate, ate_dr)
    occ, meta = pf.map()
    # In the frame the ATE is measured in (trajectory alignment), occupied cells within one
    # cell of a true obstacle: a return marks a surface lying on a cell boundary.
    agree, n_cells = ts.map_agreement(occ, meta, run.world, run.meta, run.truth[0],
                                      tolerance_cells=1,
                                      alignment=ts.rigid_alignment(est, gt))
    assert n_cells > 20000
    assert agree >= 0.95, agree


def test_same_data_and_seed_give_the_same_trajectory():
    run = ts.simulate(seed=5, density=0.4, duration=15.0)
    a = run_slam(run, SlamConfig(particles=6), seed=3).trajectory()[1]
    b = run_slam(run, SlamConfig(particles=6), seed=3).trajectory()[1]
    c = run_slam(run, SlamConfig(particles=6), seed=4).trajectory()[1]
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c)


def test_odometry_proposal_variant_runs_and_beats_dead_reckoning():
    # Motion-model-only proposals are noisy on one short run: judged on the mean of three.
    ates, dead = [], []
    for seed in range(3):
        run = ts.simulate(seed=seed, density=0.4, duration=30.0,
                          noise=OdometryNoise(0.05, 0.02, 0.05, 0.01))
        pf = run_slam(run, SlamConfig(particles=20, proposal="odometry"), seed)
        gt = ts.relative_to_start(run.truth)
        ates.append(ts.ate_rmse(pf.trajectory()[1], gt))
        dead.append(ts.ate_rmse(run.odom, gt))
    assert np.mean(ates) < np.mean(dead), (ates, dead)


def test_real_log_shaped_data_180_deg_quarter_degree_unix_stamps_off_base_laser():
    # A SICK/Hokuyo-like scanner: 180 deg FOV at 0.25 deg (721 beams), 0.2 m ahead of the
    # base and yawed 5 deg, stamps around 1.7e9 s, scans at 5 Hz, a few dropouts.
    lp = (0.2, 0.05, math.radians(5.0))
    run = ts.simulate(seed=8, density=0.4, duration=40.0, dt=0.2, beams=721, fov=math.pi,
                      max_range=6.0, laser_pose=lp, t0=1_700_000_000.0)
    rng = np.random.default_rng(0)
    bad = rng.random(run.ranges.shape) < 0.01
    run.ranges[bad] = np.nan
    pf = run_slam(run, SlamConfig(particles=10, laser_pose=lp), 8)
    stamps, est = pf.trajectory()
    assert stamps[0] == pytest.approx(1_700_000_000.0) and len(stamps) == len(run.stamps)
    gt = ts.relative_to_start(run.truth)
    ate = ts.ate_rmse(est, gt)
    assert ate <= 0.10 and ate * 3.0 <= ts.ate_rmse(run.odom, gt), ate
    # With the wrong laser pose the same data maps clearly worse (the pose is really used).
    pf_wrong = run_slam(run, SlamConfig(particles=10), 8)
    assert ts.ate_rmse(pf_wrong.trajectory()[1], gt) > ate


def test_bad_input_is_skipped_and_counted():
    run = ts.simulate(seed=9, density=0.3, duration=6.0)
    pf = ParticleFilterSlam(SlamConfig(particles=5), np.random.default_rng(0))
    pf.process(0.0, run.odom[0], run.clean(0))
    first = pf.process(0.1, run.odom[1], run.clean(1))
    skipped = pf.process(0.1, run.odom[1], run.clean(1))      # repeated stamp
    assert not skipped.accepted and pf.warnings["out_of_order_stamp"] == 1
    skipped = pf.process(0.05, run.odom[1], run.clean(1))     # going back in time
    assert not skipped.accepted and pf.warnings["out_of_order_stamp"] == 2
    assert np.allclose(skipped.pose, first.pose)
    jump = run.odom[2] + np.array([5.0, 0.0, 0.0])            # wheel odometry glitch
    est = pf.process(0.2, jump, run.clean(2))
    assert est.accepted and est.warning == "odometry_jump"
    assert np.hypot(*(est.pose[:2] - first.pose[:2])) < 0.2  # the jump was not followed
    est = pf.process(0.3, np.array([np.nan, 0, 0]), run.clean(3))
    assert not est.accepted and pf.warnings["non_finite_input"] == 1
    assert len(pf.trajectory()[0]) == 3
