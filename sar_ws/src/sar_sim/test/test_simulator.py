"""Simulator core: odometry noise statistics, collisions, determinism, sensors, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sar_common.grid import GridMeta
from sar_common.motion import OdometryNoise, compose, inverse, odometry_delta
from sar_sim.footprint import discs_collide
from sar_sim.scenario import LaserSpec, RobotSpec, VictimSpec
from sar_sim.simulator import MultiRobotSimulator, SimulationError
from sar_sim.world import World, WorldParams, generate_world

FAST_LASER = LaserSpec(beams=8, noise_gaussian_sd=0.0)


def _box(w_m: float = 10.0, h_m: float = 10.0, res: float = 0.1) -> np.ndarray:
    occ = np.zeros((int(h_m / res), int(w_m / res)), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    return occ


def _world(occ: np.ndarray, res: float = 0.1) -> World:
    return World(occ, GridMeta(res, 0.0, 0.0, 0.0, "world"))


def _tolerance(n: int, sigmas: float = 5.0) -> float:
    """Relative tolerance of a sample variance of n normal draws (sd = sqrt(2 / (n - 1)))."""
    return sigmas * math.sqrt(2.0 / (n - 1))


def _odometry_z_scores(sim: MultiRobotSimulator, cmd, noise: OdometryNoise, n: int):
    """Run n steps; per step compare the odometry's (rot1, trans, rot2) with the true ones,
    normalised by algorithm 3.3.1's standard deviations."""
    z = []
    prev_true = sim.true_poses()["r1"]
    prev_odom = np.zeros(3)
    a1, a2, a3, a4 = noise.alpha1, noise.alpha2, noise.alpha3, noise.alpha4
    for _ in range(n):
        o = sim.step(0.1, {"r1": cmd}).robot("r1")
        r1, tr, r2 = odometry_delta(prev_true, o.true_pose)
        h1, ht, h2 = odometry_delta(prev_odom, o.odom_pose)
        sd = (math.sqrt(a1 * r1 ** 2 + a2 * tr ** 2),
              math.sqrt(a3 * tr ** 2 + a4 * (r1 ** 2 + r2 ** 2)),
              math.sqrt(a1 * r2 ** 2 + a2 * tr ** 2))
        z.append(((h1 - r1) / sd[0], (ht - tr) / sd[1], (h2 - r2) / sd[2]))
        prev_true, prev_odom = o.true_pose, o.odom_pose
    return np.array(z[20:])  # skip the acceleration phase


def test_odometry_noise_matches_alphas_on_an_arc() -> None:
    noise = OdometryNoise(alpha1=0.2, alpha2=0.05, alpha3=0.1, alpha4=0.02)
    spec = RobotSpec("r1", 5.0, 2.0, 0.0, odometry_noise=noise, laser=FAST_LASER)
    sim = MultiRobotSimulator(_world(_box(12.0, 12.0)), seed=3, robots=[spec])
    z = _odometry_z_scores(sim, (0.5, 0.2), noise, 1500)
    n = z.shape[0]
    var = z.var(axis=0, ddof=1)
    assert np.all(np.abs(var - 1.0) < _tolerance(n)), var
    assert np.all(np.abs(z.mean(axis=0)) < 5.0 / math.sqrt(n))
    # A wrong alpha would be seen: the same data against alpha3 * 2 is far off.
    assert abs(var[1] / 2.0 - 1.0) > _tolerance(n)


def test_odometry_noise_in_place_rotation() -> None:
    noise = OdometryNoise(alpha1=0.1, alpha2=0.0, alpha3=0.0, alpha4=0.03)
    spec = RobotSpec("r1", 5.0, 5.0, 0.0, odometry_noise=noise, laser=FAST_LASER)
    sim = MultiRobotSimulator(_world(_box()), seed=5, robots=[spec])
    yaw_err, trans2, rot = [], [], []
    prev_t, prev_o = sim.true_poses()["r1"], np.zeros(3)
    for _ in range(1500):
        o = sim.step(0.1, {"r1": (0.0, 1.0)}).robot("r1")
        d_true = float(np.angle(np.exp(1j * (o.true_pose[2] - prev_t[2]))))
        rel = compose(inverse(prev_o), o.odom_pose)
        yaw_err.append(rel[2] - d_true)
        trans2.append(rel[0] ** 2 + rel[1] ** 2)
        rot.append(d_true)
        prev_t, prev_o = o.true_pose, o.odom_pose
    rot = np.array(rot[20:])
    n = rot.size
    # Pure rotation: rot1 = dtheta, trans = rot2 = 0, so the yaw error has variance
    # alpha1 * rot1^2 and the spurious translation E[trans^2] = alpha4 * rot1^2.
    assert np.var(np.array(yaw_err[20:]) / (math.sqrt(0.1) * np.abs(rot)), ddof=1) == \
        pytest.approx(1.0, abs=_tolerance(n))
    assert np.mean(np.array(trans2[20:]) / (0.03 * rot ** 2)) == \
        pytest.approx(1.0, abs=_tolerance(n))


def test_odometry_starts_at_zero_in_its_own_frame() -> None:
    spec = RobotSpec("r1", 3.0, 4.0, 1.0, odometry_noise=OdometryNoise(0, 0, 0, 0),
                     laser=FAST_LASER)
    sim = MultiRobotSimulator(_world(_box()), seed=0, robots=[spec])
    for _ in range(30):
        o = sim.step(0.1, {"r1": (0.4, 0.3)}).robot("r1")
    # Noise-free odometry is the true motion expressed in the start frame.
    expected = compose(inverse(np.array([3.0, 4.0, 1.0])), o.true_pose)
    assert np.allclose(o.odom_pose, expected, atol=1e-9)
    assert o.odom_twist[0] == pytest.approx(o.true_twist[0], abs=1e-3)  # chord vs arc


def test_collision_stops_robot_at_the_wall_and_counts_once() -> None:
    occ = _box()
    occ[:, 50:] = True  # wall face at x = 5.0
    world = _world(occ)
    spec = RobotSpec("r1", 2.0, 5.0, 0.0, laser=FAST_LASER)
    sim = MultiRobotSimulator(world, seed=0, robots=[spec])
    for _ in range(150):
        o = sim.step(0.1, {"r1": (5.0, 0.0)}).robot("r1")   # over the limit: clipped
        assert o.true_twist[0] <= spec.v_max + 1e-9
        assert not discs_collide(occ, world.meta, o.true_pose[None, :2], spec.radius)[0]
    assert 5.0 - 0.2 - 1e-3 <= o.true_pose[0] < 5.0 - 0.2  # stopped at the contact
    assert o.blocked and o.collisions == 1 and o.blocked_steps > 50
    # Backing off and driving in again is a second collision.
    for _ in range(20):
        sim.step(0.1, {"r1": (-0.3, 0.0)})
    for _ in range(40):
        o = sim.step(0.1, {"r1": (0.5, 0.0)}).robot("r1")
    assert o.collisions == 2


def test_collision_with_a_diagonal_wall_and_between_robots() -> None:
    res = 0.1
    occ = _box()
    rows, cols = np.mgrid[0:100, 0:100]
    occ |= (cols + rows) * res > 14.0                 # diagonal wall x + y = 14
    world = _world(occ)
    a = RobotSpec("r1", 3.0, 3.0, math.pi / 4, laser=FAST_LASER)
    b = RobotSpec("r2", 6.0, 1.5, math.pi, laser=FAST_LASER)
    c = RobotSpec("r3", 2.0, 1.5, 0.0, laser=FAST_LASER)
    sim = MultiRobotSimulator(world, seed=0, robots=[a, b, c])
    for _ in range(200):
        res_ = sim.step(0.1, {"r1": (0.5, 0.0), "r2": (0.5, 0.0), "r3": (0.5, 0.0)})
        poses = np.array([r.true_pose[:2] for r in res_.robots])
        assert not discs_collide(occ, world.meta, poses, 0.2).any()
        assert np.hypot(*(poses[1] - poses[2])) >= 0.4 - 1e-9
    assert all(r.collisions >= 1 for r in res_.robots)
    # The rasterised wall is a staircase between x + y = 14.1 and 14.2: r1 stops against it.
    xy = res_.robot("r1").true_pose[:2]
    assert 13.5 < xy.sum() < 14.2 - 0.2 * math.sqrt(2) + 1e-6


def _random_run(seed: int, steps: int = 120):
    g = generate_world(WorldParams(size_x=10.0, size_y=10.0, density=0.3, n_robots=3), seed=1)
    specs = [RobotSpec(f"r{i + 1}", *g.starts[i],
                       laser=LaserSpec(noise_uniform_pct=5.0, dropout_prob=0.05))
             for i in range(3)]
    sim = MultiRobotSimulator(g.world, seed=seed, robots=specs,
                              victims=[VictimSpec("v1", *g.victims[0])])
    cmd_rng = np.random.default_rng(99)
    out = []
    for _ in range(steps):
        cmds = {r: (cmd_rng.uniform(-0.2, 0.6), cmd_rng.uniform(-1.5, 1.5))
                for r in sim.robot_ids}
        out.append(sim.step(0.1, cmds))
    return out


def test_same_seed_bit_identical_other_seed_differs() -> None:
    a, b, c = _random_run(4), _random_run(4), _random_run(5)
    for ra, rb in zip(a, b, strict=True):
        assert ra.time_ns == rb.time_ns
        for oa, ob in zip(ra.robots, rb.robots, strict=True):
            assert np.array_equal(oa.true_pose, ob.true_pose)
            assert np.array_equal(oa.odom_pose, ob.odom_pose)
            assert np.array_equal(oa.scan, ob.scan)  # inf == inf in array_equal
            assert oa.victims == ob.victims and oa.collisions == ob.collisions
    assert not np.array_equal(a[-1].robots[0].scan, c[-1].robots[0].scan)
    assert a[-1].time_ns == 120 * 100_000_000


def test_scan_noise_bound_dropouts_and_no_return() -> None:
    occ = _box(20.0, 20.0)
    world = _world(occ)
    spec = RobotSpec("r1", 3.0, 10.0, 0.0,
                     laser=LaserSpec(beams=360, max_range=6.0, noise_uniform_pct=10.0,
                                     noise_gaussian_sd=0.0, dropout_prob=0.1))
    sim = MultiRobotSimulator(world, seed=1, robots=[spec])
    clean = MultiRobotSimulator(world, seed=1, robots=[RobotSpec(
        "r1", 3.0, 10.0, 0.0, laser=LaserSpec(noise_gaussian_sd=0.0))])
    noisy = np.concatenate([sim.step(0.1).robot("r1").scan for _ in range(20)])
    true = np.tile(clean.step(0.1).robot("r1").scan, 20)
    assert noisy.dtype == np.float32
    hit = np.isfinite(true)
    assert hit.sum() > 1000 and (~hit).sum() > 1000   # the far walls are beyond 6 m
    ratio = noisy[hit & np.isfinite(noisy)] / true[hit & np.isfinite(noisy)]
    assert np.all(np.abs(ratio - 1.0) <= 0.10 + 1e-6)
    assert ratio.std() == pytest.approx(0.2 / math.sqrt(12), rel=0.1)  # uniform +-10 %
    assert np.mean(np.isinf(noisy[hit])) == pytest.approx(0.1, abs=0.03)  # dropouts
    assert np.all(np.isinf(noisy[~hit]) | (noisy[~hit] <= 6.0))


def test_other_robots_block_the_laser() -> None:
    world = _world(_box())
    a = RobotSpec("r1", 2.0, 5.0, 0.0, laser=LaserSpec(beams=360, noise_gaussian_sd=0.0))
    b = RobotSpec("r2", 4.0, 5.0, 0.0, radius=0.3, laser=FAST_LASER)
    scan = MultiRobotSimulator(world, seed=0, robots=[a, b]).step(0.1).robot("r1").scan
    assert scan[180] == pytest.approx(1.7, abs=1e-4)   # beam at 0 rad hits r2's disc
    hidden = MultiRobotSimulator(world, seed=0, robots=[a, b], robots_block_lasers=False)
    assert hidden.step(0.1).robot("r1").scan[180] == pytest.approx(7.9 - 2.0, abs=1e-4) \
        or np.isinf(hidden.step(0.1).robot("r1").scan[180])


def test_victim_detection_range_line_of_sight_and_reached() -> None:
    occ = _box()
    occ[40:60, 50:52] = True   # a wall between x 5.0 and 5.2, y 4..6
    world = _world(occ)
    spec = RobotSpec("r1", 2.7, 5.0, math.pi / 2, laser=FAST_LASER)
    victims = [VictimSpec("behind_wall", 7.0, 5.0), VictimSpec("near", 4.5, 5.0),
               VictimSpec("far", 2.7, 9.5)]
    sim = MultiRobotSimulator(world, seed=0, robots=[spec], victims=victims)
    o = sim.step(0.1).robot("r1")
    seen = {v.victim_id: v for v in o.victims}
    assert set(seen) == {"near"}           # behind_wall: no line of sight; far: > 3 m
    v = seen["near"]
    # Body frame: robot faces +y, the victim is 1.8 m to its right (-y in the body).
    assert v.range == pytest.approx(1.8, abs=1e-6) and v.x == pytest.approx(0.0, abs=1e-6)
    assert v.y == pytest.approx(-1.8, abs=1e-6) and v.bearing == pytest.approx(-math.pi / 2)
    assert not v.reached
    for _ in range(60):
        o = sim.step(0.1, {"r1": (0.0, -1.0) if o.true_pose[2] > 0.05 else (0.4, 0.0)}).robot("r1")
        if any(v.reached for v in o.victims):
            break
    assert any(v.victim_id == "near" and v.reached and v.range <= 0.5 for v in o.victims)


def test_bad_commands_ignored_with_warning_robot_stops() -> None:
    spec = RobotSpec("r1", 3.0, 5.0, 0.0, laser=FAST_LASER)
    sim = MultiRobotSimulator(_world(_box()), seed=0, robots=[spec])
    for _ in range(10):
        sim.step(0.1, {"r1": (0.5, 0.0)})
    res = sim.step(0.1, {"r1": (math.nan, 0.0)})
    assert res.warnings and "r1" in res.warnings[0]
    for _ in range(10):
        res = sim.step(0.1, {"r1": (math.inf, -math.inf)})
    assert res.robot("r1").true_twist == (0.0, 0.0)
    assert sim.bad_commands()["r1"] == 11
    with pytest.raises(SimulationError, match="dt"):
        sim.step(0.0)
    with pytest.raises(SimulationError, match="unknown"):
        sim.step(0.1, {"r9": (0.1, 0.0)})


def test_acceleration_limits() -> None:
    spec = RobotSpec("r1", 3.0, 5.0, 0.0, accel_v=1.0, accel_w=3.0, laser=FAST_LASER)
    sim = MultiRobotSimulator(_world(_box()), seed=0, robots=[spec])
    v = [sim.step(0.1, {"r1": (0.5, 1.5)}).robot("r1").true_twist for _ in range(7)]
    assert v[0][0] == pytest.approx(0.1) and v[0][1] == pytest.approx(0.3)
    assert v[-1][0] == pytest.approx(0.5) and v[-1][1] == pytest.approx(1.5)


def test_start_in_obstacle_refused() -> None:
    occ = _box()
    occ[45:55, 45:55] = True
    with pytest.raises(SimulationError, match="obstacle"):
        MultiRobotSimulator(_world(occ), robots=[RobotSpec("r1", 5.0, 5.0)])


def test_real_map_never_penetrated(shared_maps) -> None:
    from sar_sim.world import load_world, place_in_world

    world = load_world(shared_maps / "nav2_tb3_sandbox" / "tb3_sandbox.yaml")
    starts, _ = place_in_world(world, 3, 0, 0.2, np.random.default_rng(1))
    specs = [RobotSpec(f"r{i + 1}", *starts[i], laser=LaserSpec(beams=90)) for i in range(3)]
    sim = MultiRobotSimulator(world, seed=2, robots=specs)
    rng = np.random.default_rng(3)
    for _ in range(150):
        res = sim.step(0.1, {r: (0.5, rng.uniform(-0.8, 0.8)) for r in sim.robot_ids})
        poses = np.array([o.true_pose[:2] for o in res.robots])
        assert not discs_collide(world.occupied, world.meta, poses, 0.2).any()
    assert sum(sim.collisions().values()) >= 1   # the arena is small: they do hit walls
    scan = res.robots[0].scan
    assert np.all((scan[np.isfinite(scan)] >= 0.05) & (scan[np.isfinite(scan)] <= 6.0))
