"""The back end (sar_slam.backend, sar_slam.pose_graph): scan-to-map matching recovers
perturbed poses, the pose graph closes a loop, and refining a filter's path on a simulated
run makes its scan-to-scan motion more accurate."""

from __future__ import annotations

import numpy as np
import pytest

import sar_slam.synthetic as ts
from sar_common.motion import compose, inverse, wrap_angle
from sar_slam import backend
from sar_slam.inverse_sensor_model import InverseSensorModel
from sar_slam.particle_filter import ParticleFilterSlam, SlamConfig
from sar_slam.pose_graph import Edges, optimise


def _rel(poses: np.ndarray) -> np.ndarray:
    """Poses relative to the first (the filter's map frame starts at the first scan)."""
    base = inverse(poses[0])
    return np.array([compose(base, p) for p in poses])


def _step_errors(est: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """Mean translational (m) and rotational (rad) error of consecutive relative motions."""
    de, dt = backend.relative(est[:-1], est[1:]), backend.relative(truth[:-1], truth[1:])
    return (float(np.hypot(*(de[:, :2] - dt[:, :2]).T).mean()),
            float(np.abs(wrap_angle(de[:, 2] - dt[:, 2])).mean()))


def _run():
    run = ts.simulate(seed=3, density=0.3, duration=60.0)
    cfg = SlamConfig(particles=10)
    pf = ParticleFilterSlam(cfg, np.random.default_rng(0))
    rays = []
    for k in range(len(run.stamps)):
        clean = run.clean(k)
        pf.process(float(run.stamps[k]), run.odom[k], clean)
        rays.append(pf.scan_rays(clean))
    return run, pf, rays


def test_match_scans_recovers_perturbed_poses():
    run, pf, rays = _run()
    truth = _rel(run.truth)
    sensor = InverseSensorModel()
    kf = backend.keyframes(truth, 0.1, 0.05)
    grid, origin = backend.build_map(truth[kf], [rays[k] for k in kf], 0.05, sensor)
    cfg = backend.BackendConfig()
    field, forigin = backend.field_of(grid, origin, 0.05, cfg.likelihood)
    pick = np.arange(0, len(rays), 7)
    rng = np.random.default_rng(1)
    start = truth[pick] + rng.uniform(-1, 1, (pick.size, 3)) * [0.05, 0.05, 0.04]
    pts, ok = backend.scan_points([rays[k] for k in pick], cfg.max_beams)
    matched, gain = backend.match_scans(field, forigin, start, pts, ok, 0.05, cfg)
    err = matched - truth[pick]
    err[:, 2] = wrap_angle(err[:, 2])
    assert np.median(np.hypot(err[:, 0], err[:, 1])) < 0.01
    assert np.median(np.abs(err[:, 2])) < np.radians(0.3)
    assert (gain >= cfg.min_score_per_beam).mean() > 0.95


def test_pose_graph_closes_a_loop():
    # A square of 40 steps whose odometry turns 2 % too little, closed by one edge.
    n = 40
    truth = np.zeros((n, 3))
    for k in range(1, n):
        turn = np.pi / 2 if k % 10 == 0 else 0.0
        truth[k] = compose(truth[k - 1], np.array([0.5, 0.0, turn]))
    z = backend.relative(truth[:-1], truth[1:]) * [1.0, 1.0, 0.98]
    li = np.tile(np.diag([100.0, 100.0, 100.0]), (n - 1, 1, 1))
    odo = Edges(np.arange(n - 1), np.arange(1, n), z, li)
    odo_only = np.zeros((n, 3))
    for k in range(1, n):
        odo_only[k] = compose(odo_only[k - 1], z[k - 1])
    close = Edges(np.array([n - 1]), np.array([0]), backend.relative(truth[-1:], truth[:1]),
                  np.diag([1000.0, 1000.0, 1000.0])[None])
    x = optimise(odo_only, [odo, close], iterations=10, fixed=0)
    before = np.hypot(*(odo_only[-1, :2] - truth[-1, :2]))
    after = np.hypot(*(x[-1, :2] - truth[-1, :2]))
    assert before > 0.2 and after < 0.2 * before


@pytest.mark.parametrize("graph", [False, True])
def test_refine_makes_scan_to_scan_motion_more_accurate(graph):
    run, pf, rays = _run()
    _, poses = pf.trajectory()
    truth = _rel(run.truth)
    refined, stats = backend.refine_trajectory(poses, rays, pf.scan_odometry(), 0.05,
                                               pf.config.sensor,
                                               backend.BackendConfig(use_odometry=graph))
    t0, r0 = _step_errors(poses, truth)
    t1, r1 = _step_errors(refined, truth)
    assert r1 < 0.8 * r0, (r0, r1)
    assert t1 < 1.05 * t0, (t0, t1)
    assert stats["rounds"][-1]["matched"] > 0.95


def test_a_poor_match_brings_more_particles_then_the_filter_returns_to_its_size():
    # The scans of the second half come from another world: no particle can match them.
    run = ts.simulate(seed=3, density=0.3, duration=30.0)
    other = ts.simulate(seed=8, density=0.5, duration=30.0)
    cfg = SlamConfig(particles=8, recovery=True, recovery_updates=3)
    pf = ParticleFilterSlam(cfg, np.random.default_rng(0))
    sizes = []
    half = len(run.stamps) // 2
    for k in range(len(run.stamps)):
        scan = (other if half <= k < half + 60 else run).clean(k)
        pf.process(float(run.stamps[k]), run.odom[k], scan)
        sizes.append(pf.poses.shape[0])
    assert pf.poor_updates >= 1 and pf.warnings.get("poor_update", 0) == pf.poor_updates
    assert max(sizes) == 16          # 2 x particles while recovering
    assert sizes[-1] == 8            # back to its size once the matches are good again
    assert sizes[half - 1] == 8
    # recovery off (the node's default): the filter runs as before
    pf2 = ParticleFilterSlam(SlamConfig(particles=8), np.random.default_rng(0))
    for k in range(len(run.stamps)):
        pf2.process(float(run.stamps[k]), run.odom[k],
                    (other if half <= k < half + 60 else run).clean(k))
        assert pf2.poses.shape[0] == 8
    assert pf2.poor_updates == 0
