"""World generator: reproducible, density reached, every start and victim reachable."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import ndimage

from sar_common.map_io import MapFileError
from sar_sim.world import (
    WorldGenerationError,
    WorldParams,
    generate_world,
    load_world,
    occupied_share,
    place_in_world,
    save_world,
)


def _reachable_independently(world, radius: float, points: np.ndarray) -> bool:
    """Own check with scipy: exact EDT to obstacle cells, C-space, 4-connected labels."""
    res = world.meta.resolution
    dist = ndimage.distance_transform_edt(~world.occupied) * res
    cfree = dist > radius + res * math.sqrt(2)
    labels, _ = ndimage.label(cfree)
    rows = np.floor(points[:, 1] / res).astype(int)
    cols = np.floor(points[:, 0] / res).astype(int)
    lab = labels[rows, cols]
    return bool(lab[0] > 0 and np.all(lab == lab[0]))


def test_same_seed_same_world_other_seed_other_world() -> None:
    p = WorldParams(size_x=12.0, size_y=12.0, density=0.4, buildings=True)
    a = generate_world(p, seed=7)
    b = generate_world(p, seed=7)
    c = generate_world(p, seed=8)
    assert np.array_equal(a.world.occupied, b.world.occupied)
    assert np.array_equal(a.starts, b.starts) and np.array_equal(a.victims, b.victims)
    assert not np.array_equal(a.world.occupied, c.world.occupied)


@pytest.mark.parametrize("density", [0.0, 0.3, 0.6])
def test_density_reached_and_everything_reachable(density: float) -> None:
    p = WorldParams(size_x=15.0, size_y=15.0, density=density, n_robots=3, n_victims=2)
    g = generate_world(p, seed=11)
    assert abs(g.density_achieved - density) <= p.density_tolerance
    assert occupied_share(g.world) == pytest.approx(g.density_achieved, abs=1e-9)
    assert g.world.shape == (150, 150)
    pts = np.vstack([g.starts[:, :2], g.victims])
    assert _reachable_independently(g.world, p.robot_radius, pts)


def test_density_one_is_densest_reachable_field() -> None:
    p = WorldParams(size_x=8.0, size_y=8.0, density=1.0, n_robots=2, max_failures=150)
    g = generate_world(p, seed=2)
    assert g.density_achieved > 0.75
    pts = np.vstack([g.starts[:, :2], g.victims])
    assert _reachable_independently(g.world, p.robot_radius, pts)
    # A density it cannot reach is an error, not a silently thinner field.
    with pytest.raises(WorldGenerationError, match="density 0.990"):
        generate_world(WorldParams(size_x=8.0, size_y=8.0, density=0.99, n_robots=2,
                                   max_failures=150, max_attempts=1), seed=2)


def test_starts_on_different_sides_facing_inwards() -> None:
    p = WorldParams(size_x=20.0, size_y=20.0, density=0.2, n_robots=4)
    g = generate_world(p, seed=1)
    x, y, yaw = g.starts.T
    assert x[0] < 2 and x[1] > 18 and y[2] < 2 and y[3] > 18   # W, E, S, N
    to_centre = np.arctan2(10 - y, 10 - x)
    assert np.all(np.abs(np.angle(np.exp(1j * (yaw - to_centre)))) < math.pi / 2)


def test_bad_parameters_are_refused() -> None:
    with pytest.raises(ValueError, match="density"):
        generate_world(WorldParams(density=1.5), seed=0)
    with pytest.raises(ValueError, match="resolution"):
        generate_world(WorldParams(resolution=0.0), seed=0)


def test_save_load_roundtrip_keeps_grid_and_states_density(tmp_path) -> None:
    g = generate_world(WorldParams(size_x=10.0, size_y=6.0, density=0.3, n_robots=2), seed=4)
    path = save_world(tmp_path / "w.yaml", g.world, g.info())
    w2 = load_world(path)
    assert np.array_equal(w2.occupied, g.world.occupied)
    assert w2.meta.resolution == pytest.approx(0.1)
    assert "density_achieved: 0.3" in path.read_text()


def test_real_map_server_maps_load_as_worlds(shared_maps) -> None:
    w = load_world(shared_maps / "nav2_tb3_sandbox" / "tb3_sandbox.yaml")
    assert w.shape == (384, 384) and 0.0 < w.occupied.mean() < 1.0
    starts, victims = place_in_world(w, 3, 1, 0.2, np.random.default_rng(0))
    assert _reachable_independently(w, 0.2, np.vstack([starts[:, :2], victims]) -
                                    [w.meta.origin_x, w.meta.origin_y])
    with pytest.raises(MapFileError, match="missing.yaml"):
        load_world(shared_maps / "missing.yaml")
