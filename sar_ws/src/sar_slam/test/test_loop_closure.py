"""Loop closure (sar_slam.loop_closure): a path that drifted around a loop is pulled back
onto the truth by scan-to-submap matches, a consistent path is left where it is, and a
path with no loop gives no edge."""

from __future__ import annotations

import numpy as np
import pytest

import sar_slam.synthetic as ts
from sar_common.motion import compose
from sar_slam import loop_closure as lc
from sar_slam.backend import BackendConfig, relative
from sar_slam.inverse_sensor_model import InverseSensorModel
from sar_slam.particle_filter import ParticleFilterSlam, SlamConfig


@pytest.fixture(scope="module")
def loop_run():
    # ~1.3 laps of a ~40 m loop through rubble (360 beams, 6 m range, as the simulator).
    run = ts.simulate(seed=2, density=0.3, duration=180.0, dt=0.2)
    pf = ParticleFilterSlam(SlamConfig(particles=1), np.random.default_rng(0))
    rays = [pf.scan_rays(run.clean(k)) for k in range(len(run.stamps))]
    return ts.relative_to_start(run.truth), rays


def _drifted(truth: np.ndarray, yaw_per_m: float) -> np.ndarray:
    """The truth's motion integrated again with a heading bias per metre driven (a wheel
    odometry's typical systematic error)."""
    steps = relative(truth[:-1], truth[1:])
    steps[:, 2] += yaw_per_m * np.hypot(steps[:, 0], steps[:, 1])
    out = [truth[0]]
    for s in steps:
        out.append(compose(out[-1], s))
    return np.array(out)


def _close(poses, rays, **kw):
    return lc.close_loops(poses, rays, 0.05, InverseSensorModel(), lc.LoopClosureConfig(**kw),
                          BackendConfig(keyframe_distance=0.5, keyframe_turn=0.3))


@pytest.mark.parametrize("yaw_per_m", [0.003, 0.008])
def test_a_drifted_loop_is_pulled_back_onto_the_truth(loop_run, yaw_per_m):
    # 0.17 / 0.46 deg per metre: 0.76 / 2.0 m and 9 / 25 deg off after the 54 m (the second
    # needs the search window widened with the path length since the anchor)
    truth, rays = loop_run
    drifted = _drifted(truth, yaw_per_m)
    closed, stats = _close(drifted, rays)
    assert stats["loops"] >= 5, stats
    before, after = ts.ate_rmse(drifted, truth), ts.ate_rmse(closed, truth)
    assert before > 0.25, before
    assert after < 0.2 * before, (before, after, stats)
    assert stats["loop_residual_after"][0] < stats["loop_residual_before"][0]


def test_a_consistent_path_is_left_in_place(loop_run):
    truth, rays = loop_run
    closed, stats = _close(truth, rays)
    assert stats["loops"] >= 5, stats
    assert stats["loop_residual_before"][1] < 0.1, stats    # the matches agree with it
    assert ts.ate_rmse(closed, truth) < 0.02
    assert stats["max_shift_m"] < 0.05


def test_no_loop_no_edge(loop_run):
    truth, rays = loop_run
    # The first 8 m of the lap: never min_travel (10 m) away from anything near it again.
    along = lc.path_length(truth)
    part = int(np.searchsorted(along, 8.0))
    closed, stats = _close(truth[:part], rays[:part])
    assert stats["loops"] == 0
    np.testing.assert_array_equal(closed, truth[:part])


def test_refine_with_loops_keeps_the_loop_closed_path_where_it_fits_better(loop_run):
    from sar_slam.backend import refine_trajectory

    truth, rays = loop_run
    drifted = _drifted(truth, 0.003)
    cfg = BackendConfig(keyframe_distance=0.5, keyframe_turn=0.3)
    sensor = InverseSensorModel()
    refined, _ = refine_trajectory(drifted, rays, drifted, 0.05, sensor, cfg)
    best, stats = lc.refine_with_loops(drifted, rays, drifted, 0.05, sensor, cfg)
    assert stats["loop_closure"]["kept"], stats["loop_closure"]
    assert ts.ate_rmse(best, truth) < 0.5 * ts.ate_rmse(refined, truth)
