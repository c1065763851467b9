"""Localisation on a known map converges from a wrong initial guess (map updates off), on a
generated world and on Nav2's real depot, warehouse and tb3_sandbox maps."""

import numpy as np
import pytest

import sar_slam.synthetic as ts
from sar_common.grid import GridMeta
from sar_common.map_io import load_map
from sar_slam.occupancy_grid import TiledLogOddsGrid
from sar_slam.particle_filter import ParticleFilterSlam, SlamConfig


def localise(run: ts.SimRun, known: TiledLogOddsGrid, proposal: str, seed: int,
             offset=(0.25, -0.2, 0.08)) -> np.ndarray:
    rng = np.random.default_rng(seed)
    n = 60
    guess = run.truth[0] + np.asarray(offset)
    cloud = guess + rng.normal(size=(n, 3)) * np.array([0.2, 0.2, 0.08])
    cfg = SlamConfig(particles=n, proposal=proposal, update_map=False,
                     resolution=known.resolution)
    pf = ParticleFilterSlam(cfg, rng, initial_map=known, initial_pose=cloud)
    errors = []
    for k in range(len(run.stamps)):
        est = pf.process(float(run.stamps[k]), run.odom[k], run.clean(k))
        errors.append(np.hypot(*(est.pose[:2] - run.truth[k, :2])))
    return np.asarray(errors)


def known_map(run: ts.SimRun) -> TiledLogOddsGrid:
    occ = np.where(run.world, 100, 0).astype(np.int8)
    return TiledLogOddsGrid.from_occupancy(occ, run.meta, tile_size=64)


@pytest.mark.parametrize("proposal", ["scan_match", "odometry"])
def test_converges_on_generated_world(proposal):
    run = ts.simulate(seed=21, density=0.3, duration=20.0)
    err = localise(run, known_map(run), proposal, seed=1)
    assert err[0] > 0.15
    assert np.median(err[-50:]) < (0.05 if proposal == "scan_match" else 0.1), err[-50:]


@pytest.mark.parametrize("name", ["nav2_tb3_sandbox/tb3_sandbox", "nav2_depot/depot",
                                  "nav2_warehouse/warehouse"])
def test_converges_on_real_nav2_maps(shared_maps, name):
    occ, meta = load_map(shared_maps / f"{name}.yaml")
    world = occ != 0  # unknown space counts as solid: the robot stays in the mapped arena
    run = ts.simulate(seed=3, duration=20.0, world=(world, GridMeta(meta.resolution,
                                                                    meta.origin_x,
                                                                    meta.origin_y)))
    known = TiledLogOddsGrid.from_occupancy(occ, meta, tile_size=64)
    err = localise(run, known, "scan_match", seed=2)
    assert np.median(err[-50:]) < 0.05, err[-50:]
