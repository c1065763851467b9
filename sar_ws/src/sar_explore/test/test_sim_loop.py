"""Closed loop with the project's simulator core (sar_sim.simulator): noisy laser, exact
footprint collisions, acceleration limits; true pose, maps written from the robot's scans."""

import numpy as np
import pytest

from sar_common.grid import GridMeta
from sar_explore.benchmark import run_seed_sim
from sar_explore.explorer import ExplorerConfig
from sar_explore.sim_loop import integrate_scan


@pytest.mark.parametrize("seed", [0, 1])
def test_one_robot_reaches_victim_in_small_rubble_world(seed):
    rec = run_seed_sim(seed, 0.3, ExplorerConfig(), 120.0, size=10.0)
    assert rec["success"], rec
    assert rec["collisions"] == 0
    assert rec["path_length_m"] > 1.0


def test_integrate_scan_marks_free_ray_and_hit():
    grid = np.full((50, 50), -1, dtype=np.int8)
    meta = GridMeta(0.1)
    angles = np.array([0.0, np.pi / 2])
    ranges = np.array([2.0, np.inf])
    integrate_scan(grid, meta, np.array([1.05, 1.05, 0.0]), ranges, angles, 1.0 + 2.0)
    assert grid[10, 30] == 100                 # hit 2 m along +x
    assert (grid[10, 11:29] == 0).all()        # free before it
    assert grid[10, 35] == -1                  # nothing beyond the hit
    assert (grid[11:40, 10] == 0).all()        # a no-return beam clears to max range
