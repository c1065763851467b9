"""The speed-ups keep the results: cv2.remap scoring equals plain bilinear interpolation,
lazily written-back map windows equal windows re-read from the tiles every update, and the
memory count includes pending write-backs."""

import numpy as np

import sar_slam.synthetic as ts
from sar_slam.measurement_model import score_poses
from sar_slam.occupancy_grid import shared_memory_bytes
from sar_slam.particle_filter import ParticleFilterSlam, SlamConfig

RES = 0.05


def reference_score(field: np.ndarray, origin: tuple[int, int], pose: np.ndarray,
                    points: np.ndarray) -> float:
    """Bilinear interpolation between cell centres, one point at a time."""
    h, w = field.shape
    total = 0.0
    for px, py in points:
        x = pose[0] + np.cos(pose[2]) * px - np.sin(pose[2]) * py
        y = pose[1] + np.sin(pose[2]) * px + np.cos(pose[2]) * py
        u = min(max(x / RES - origin[1] - 0.5, 0.0), w - 1.001)
        v = min(max(y / RES - origin[0] - 0.5, 0.0), h - 1.001)
        c0, r0 = int(u), int(v)
        fu, fv = u - c0, v - r0
        top = field[r0, c0] * (1 - fu) + field[r0, c0 + 1] * fu
        bottom = field[r0 + 1, c0] * (1 - fu) + field[r0 + 1, c0 + 1] * fu
        total += top * (1 - fv) + bottom * fv
    return total


def test_remap_scoring_equals_bilinear_reference_and_numpy_fallback():
    rng = np.random.default_rng(0)
    u, h, w = 3, 80, 90
    yy, xx = np.mgrid[0:h, 0:w]
    # Smooth fields (a few hundredths per cell), different per field, far value at the border.
    fields = np.stack([np.sin(xx / (7.0 + k)) * np.cos(yy / (5.0 + k)) - 2.0
                       for k in range(u)]).astype(np.float32)
    fields[:, 0, :] = fields[:, -1, :] = fields[:, :, 0] = fields[:, :, -1] = -3.0
    n, k = 5, 4
    findex = np.array([0, 2, 1, 2, 0])
    origins = np.array([[10, -20], [0, 0], [-5, 7], [3, 3], [12, -18]])
    centre = (origins[:, ::-1] + np.array([w, h]) / 2) * RES        # (x, y) of field centres
    poses = np.concatenate([centre[:, None, :] + rng.normal(0, 0.3, (n, k, 2)),
                            rng.uniform(-np.pi, np.pi, (n, k, 1))], axis=2)
    points = rng.uniform(-2.5, 2.5, (60, 2))  # some fall outside a field: border value
    fast = score_poses(fields, findex, origins, poses, points, RES)
    ref = np.array([[reference_score(fields[findex[i]], origins[i], poses[i, j], points)
                     for j in range(k)] for i in range(n)])
    # cv2.remap quantises the interpolation weights to 1/32 cell.
    assert np.allclose(fast, ref, atol=0.02 * points.shape[0] / 32), np.abs(fast - ref).max()
    # A stack too tall for cv2.remap's 16-bit coordinates takes the numpy path: same scores.
    tall = np.concatenate([fields] * 140)                  # 420 x 80 rows > 32767
    fallback = score_poses(tall, findex + 3 * 100, origins, poses, points, RES)
    assert np.allclose(fallback, ref, atol=1e-3)
    # Cell values without interpolation.
    near = score_poses(fields, findex, origins, poses[:, :1], points[:1], RES,
                       interpolate=False)
    p = poses[0, 0]
    x = p[0] + np.cos(p[2]) * points[0, 0] - np.sin(p[2]) * points[0, 1]
    y = p[1] + np.sin(p[2]) * points[0, 0] + np.cos(p[2]) * points[0, 1]
    r = min(max(int(np.floor(y / RES)) - origins[0, 0], 0), h - 1)
    c = min(max(int(np.floor(x / RES)) - origins[0, 1], 0), w - 1)
    assert near[0, 0] == np.float32(fields[findex[0], r, c])


def run(pf: ParticleFilterSlam, sim: ts.SimRun, release_every_scan: bool) -> int:
    resamples = 0
    for k in range(len(sim.stamps)):
        resamples += pf.process(float(sim.stamps[k]), sim.odom[k], sim.clean(k)).resampled
        if release_every_scan:
            pf.flush(release=True)  # write back and re-read every window from the tiles
    return resamples


def test_lazy_window_write_back_equals_re_reading_tiles_every_update():
    # 5 m of travel (windows move over tile borders) and frequent resampling (siblings
    # inherit windows with pending write-backs).
    sim = ts.simulate(seed=4, density=0.4, duration=18.0)
    cfg = SlamConfig(particles=8, resample_threshold=0.95)
    lazy = ParticleFilterSlam(cfg, np.random.default_rng(2))
    eager = ParticleFilterSlam(cfg, np.random.default_rng(2))
    assert run(lazy, sim, False) >= 3
    run(eager, sim, True)
    assert np.array_equal(lazy.trajectory()[1], eager.trajectory()[1])
    occ_lazy, meta_lazy = lazy.map()
    occ_eager, meta_eager = eager.map()
    assert meta_lazy == meta_eager and np.array_equal(occ_lazy, occ_eager)
    # Every particle's written-back tiles hold its map, not only the best one's.
    lazy.flush()
    for a, b in zip(lazy.grids, eager.grids, strict=True):
        da, ma = a.to_dense()
        db, mb = b.to_dense()
        assert ma == mb and np.array_equal(da, db)


def test_memory_count_includes_pending_write_backs():
    sim = ts.simulate(seed=6, density=0.3, duration=10.0)
    pf = ParticleFilterSlam(SlamConfig(particles=6), np.random.default_rng(0))
    run(pf, sim, False)
    counted = pf.memory_bytes()
    before_flush = shared_memory_bytes(pf.grids)
    pf.flush()
    after = shared_memory_bytes(pf.grids)
    assert before_flush < after  # write-backs were pending ...
    assert counted == after  # ... and memory_bytes already counted them


def test_deferred_map_integration_gives_the_same_filter():
    # The node sends each update's pose before integrating its scan (defer_map): every
    # estimate, the maps read in between (as the node's map period does) and the final state
    # equal the filter's that integrates at once, with frequent resampling and a recovery
    # (particle count changing) in the run.
    sim = ts.simulate(seed=4, density=0.4, duration=18.0)
    for cfg in (SlamConfig(particles=8, resample_threshold=0.95),
                SlamConfig(particles=6, recovery=True, collapse_fraction=0.99,
                           resample_threshold=0.95, recovery_updates=2)):
        at_once = ParticleFilterSlam(cfg, np.random.default_rng(3))
        deferred = ParticleFilterSlam(cfg, np.random.default_rng(3))
        updates, counts = 0, set()
        for k in range(len(sim.stamps)):
            args = (float(sim.stamps[k]), sim.odom[k], sim.clean(k))
            a = at_once.process(*args)
            b = deferred.process(*args, defer_map=True)
            assert (a.updated, a.resampled, a.n_eff) == (b.updated, b.resampled, b.n_eff)
            assert np.array_equal(a.pose, b.pose) and np.array_equal(a.covariance,
                                                                     b.covariance)
            updates += a.updated
            counts.add(deferred.poses.shape[0])
            if k % 7 == 0:
                occ_a, meta_a = at_once.map()
                occ_b, meta_b = deferred.map()
                assert meta_a == meta_b and np.array_equal(occ_a, occ_b)
        assert updates >= 10 and len(deferred.update_times_ms) == updates
        assert len(counts) == (2 if cfg.recovery else 1)
        assert at_once.memory_bytes() == deferred.memory_bytes()
        assert np.array_equal(at_once.trajectory()[1], deferred.trajectory()[1])
        at_once.flush()
        deferred.flush()
        assert len(at_once.grids) == len(deferred.grids)
        for ga, gb in zip(at_once.grids, deferred.grids, strict=True):
            da, ma = ga.to_dense()
            db, mb = gb.to_dense()
            assert ma == mb and np.array_equal(da, db)
