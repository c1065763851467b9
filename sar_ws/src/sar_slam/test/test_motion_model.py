"""The filter's motion sampling (algorithm 3.3.1 via sar_common.motion) has the right
statistics: unbiased mean and the spread the alphas predict."""

import numpy as np
import pytest

from sar_common.motion import (
    OdometryNoise,
    apply_odometry_motion,
    compose,
    odometry_delta,
    odometry_spread,
    sample_odometry_motion,
    wrap_angle,
)


def test_sample_mean_and_spread_match_the_alphas():
    noise = OdometryNoise(0.05, 0.01, 0.05, 0.01)
    rng = np.random.default_rng(1)
    start = np.array([1.0, 2.0, 0.3])
    goal = np.array([1.5, 2.2, 0.5])
    delta = odometry_delta(start, goal)
    rot1, trans, rot2 = delta
    samples = sample_odometry_motion(np.tile(start, (20000, 1)), delta, noise, rng)
    # Mean at the odometry pose (noise is zero-mean; curvature bias is second order).
    assert np.allclose(samples[:, :2].mean(axis=0), goal[:2], atol=3e-3)
    assert abs(np.angle(np.exp(1j * samples[:, 2]).mean()) - goal[2]) < 3e-3
    # Travelled distance spread = sqrt(a3 trans^2 + a4 (rot1^2 + rot2^2)).
    d = np.hypot(samples[:, 0] - start[0], samples[:, 1] - start[1])
    expected = np.sqrt(noise.alpha3 * trans ** 2 + noise.alpha4 * (rot1 ** 2 + rot2 ** 2))
    assert d.std() == pytest.approx(expected, rel=0.05)
    # Final heading spread = rot1 and rot2 noise: sqrt(sd_rot1^2 + sd_rot2^2).
    sd_r1 = np.sqrt(noise.alpha1 * rot1 ** 2 + noise.alpha2 * trans ** 2)
    sd_r2 = np.sqrt(noise.alpha1 * rot2 ** 2 + noise.alpha2 * trans ** 2)
    dth = np.angle(np.exp(1j * (samples[:, 2] - goal[2])))
    assert dth.std() == pytest.approx(np.hypot(sd_r1, sd_r2), rel=0.05)


def test_zero_noise_is_deterministic_and_seeded_runs_repeat():
    delta = (0.1, 0.3, -0.05)
    p = np.zeros((5, 3))
    out = sample_odometry_motion(p, delta, OdometryNoise(0, 0, 0, 0), np.random.default_rng(0))
    assert np.allclose(out, out[0])
    a = sample_odometry_motion(p, delta, OdometryNoise(), np.random.default_rng(7))
    b = sample_odometry_motion(p, delta, OdometryNoise(), np.random.default_rng(7))
    assert np.array_equal(a, b)


def test_wrap_angle_of_a_float_equals_the_array_form_bit_for_bit():
    """Scalars take a path without numpy; it must wrap exactly as the array form does
    (including the boundaries and the sign of zero)."""
    rng = np.random.default_rng(4)
    x = np.concatenate([rng.normal(size=20000) * s for s in (1.0, 4.0, 100.0)]
                       + [np.array([np.pi, -np.pi, 0.0, -0.0, 3 * np.pi, -3 * np.pi, 1e-300,
                                    np.nextafter(np.pi, 0.0), np.nextafter(-np.pi, 0.0)])])
    scalar = np.array([wrap_angle(float(v)) for v in x])
    assert scalar.tobytes() == np.asarray(wrap_angle(x)).tobytes()
    assert all(isinstance(wrap_angle(float(v)), float) for v in x[:10])


def test_samples_equal_three_separate_standard_normal_draws():
    """One (3, N) draw gives the stream's values in the order of three draws of N."""
    noise = OdometryNoise(0.05, 0.01, 0.05, 0.01)
    poses = np.random.default_rng(2).normal(size=(30, 3))
    delta = (0.1, 0.4, -0.05)
    out = sample_odometry_motion(poses, delta, noise, np.random.default_rng(9))
    rng = np.random.default_rng(9)
    z = [rng.normal(0.0, 1.0, 30) for _ in range(3)]
    r1 = delta[0] - z[0] * np.sqrt(0.05 * delta[0] ** 2 + 0.01 * delta[1] ** 2)
    tr = delta[1] - z[1] * np.sqrt(0.05 * delta[1] ** 2 + 0.01 * (delta[0] ** 2 + delta[2] ** 2))
    r2 = delta[2] - z[2] * np.sqrt(0.05 * delta[2] ** 2 + 0.01 * delta[1] ** 2)
    heading = poses[:, 2] + r1
    expected = np.column_stack([poses[:, 0] + tr * np.cos(heading),
                                poses[:, 1] + tr * np.sin(heading),
                                wrap_angle(heading + r2)])
    assert out.tobytes() == expected.tobytes()


def test_one_batched_step_equals_each_pose_sampled_on_its_own():
    """The simulator moves every robot's odometry in one call (a delta, alphas and a stream
    per robot): bit for bit what sampling each robot alone gives."""
    rng = np.random.default_rng(11)
    for _ in range(200):
        m = int(rng.integers(1, 9))
        poses = rng.normal(size=(m, 3)) * 3
        deltas = [tuple(float(v) for v in rng.normal(size=3) * rng.choice([1e-4, 0.05, 1.0]))
                  for _ in range(m)]
        noises = [OdometryNoise(*rng.random(4) * 0.1) for _ in range(m)]
        seeds = rng.integers(1 << 30, size=m)
        alone = np.vstack([sample_odometry_motion(poses[i], deltas[i], noises[i],
                                                  np.random.default_rng(seeds[i]))
                           for i in range(m)])
        z = np.concatenate([np.random.default_rng(s).standard_normal((3, 1)) for s in seeds],
                           axis=1)
        spread = [odometry_spread(d, nz) for d, nz in zip(deltas, noises, strict=True)]
        both = apply_odometry_motion(poses, np.array(deltas).T, np.array(spread).T, z)
        assert both.tobytes() == alone.tobytes()


def test_compose_of_pose_stacks_equals_each_row_composed_alone():
    rng = np.random.default_rng(3)
    a = rng.uniform(-4, 4, (20, 3))
    b = rng.uniform(-4, 4, (20, 3))
    rows = np.array([compose(x, y) for x, y in zip(a, b, strict=True)])
    np.testing.assert_allclose(compose(a, b), rows, atol=1e-12)
    np.testing.assert_allclose(compose(a[0], b), np.array([compose(a[0], y) for y in b]),
                               atol=1e-12)
