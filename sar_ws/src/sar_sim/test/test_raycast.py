"""Ray casting against analytic distances and a brute-force march."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sar_common.grid import GridMeta
from sar_sim.raycast import GridRaycaster, cast_discs
from sar_sim.world import load_world

RES = 0.05


def _cells_centres(h: int, w: int, res: float) -> tuple[np.ndarray, np.ndarray]:
    rows, cols = np.mgrid[0:h, 0:w]
    return (cols + 0.5) * res, (rows + 0.5) * res


@pytest.mark.parametrize("phi_deg", [0.0, 17.0, 45.0, 90.0, 133.0, 200.0, 301.5])
def test_rotated_wall_matches_analytic_distance(phi_deg: float) -> None:
    # Half-plane n . p >= d with the wall normal at angle phi; rasterised by cell centres.
    h = w = 200  # 10 m x 10 m
    phi = math.radians(phi_deg)
    n = np.array([math.cos(phi), math.sin(phi)])
    origin = np.array([5.013, 4.977])
    d_wall = float(n @ origin) + 2.5
    xs, ys = _cells_centres(h, w, RES)
    occ = xs * n[0] + ys * n[1] >= d_wall
    rc = GridRaycaster(occ, GridMeta(RES), 6.0)
    ang = np.linspace(-math.pi, math.pi, 720, endpoint=False)
    cos_in = np.cos(ang) * n[0] + np.sin(ang) * n[1]
    toward = cos_in > 0.5  # rays that meet the wall within range, away from map edges
    r = rc.cast(np.repeat(origin[None], toward.sum(), axis=0), ang[toward])
    expected = 2.5 / cos_in[toward]
    assert np.all(np.isfinite(r))
    # Within one cell of the true line (rasterisation error), along the ray.
    assert np.max(np.abs(r - expected) * cos_in[toward]) <= RES * math.sqrt(2) / 2 + 1e-9
    assert np.max(np.abs(r - expected)) <= 2 * RES


def test_axis_aligned_wall_is_exact_and_map_edge_is_a_wall() -> None:
    occ = np.zeros((100, 100), dtype=bool)
    occ[:, 80:] = True  # wall face at x = 8.0 m (res 0.1)
    rc = GridRaycaster(occ, GridMeta(0.1), 6.0)
    o = np.array([5.03, 5.07])
    ang = np.linspace(-math.pi, math.pi, 360, endpoint=False)
    r = rc.cast(np.repeat(o[None], ang.size, axis=0), ang)
    c, s = np.cos(ang), np.sin(ang)
    with np.errstate(divide="ignore"):
        cand = np.stack([np.where(c > 0, (8.0 - o[0]) / c, np.inf),
                         np.where(c < 0, -o[0] / c, np.inf),
                         np.where(s > 0, (10.0 - o[1]) / s, np.inf),
                         np.where(s < 0, -o[1] / s, np.inf)]).min(axis=0)
    expected = np.where(cand <= 6.0, cand, np.inf)
    fin = np.isfinite(expected)
    assert np.array_equal(np.isinf(r), ~fin)
    assert np.max(np.abs(r[fin] - expected[fin])) < 1e-5


@pytest.mark.parametrize("radius", [0.3, 1.0])
def test_disc_matches_analytic_distance(radius: float) -> None:
    h = w = 200
    xs, ys = _cells_centres(h, w, RES)
    centre = np.array([6.0, 5.2])
    occ = np.hypot(xs - centre[0], ys - centre[1]) <= radius
    rc = GridRaycaster(occ, GridMeta(RES), 6.0)
    o = np.array([3.02, 4.41])
    ang = np.linspace(-math.pi, math.pi, 3600, endpoint=False)
    d = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    oc = centre - o
    b = d @ oc
    disc = b * b - (oc @ oc - radius ** 2)
    # Ahead of the origin and meeting the circle at <= ~41 deg incidence, where rasterising
    # the disc by cell centres moves the boundary along the ray by less than one cell.
    hits = (disc > (0.75 * radius) ** 2) & (b > 0)
    expected = b[hits] - np.sqrt(disc[hits])
    r = rc.cast(np.repeat(o[None], hits.sum(), axis=0), ang[hits])
    assert np.max(np.abs(r - expected)) <= RES
    # Rays that miss the disc by more than a cell see nothing within range (empty map
    # around, edges farther than 6 m only for the rays pointing +x; check those).
    miss = (disc < -(2 * RES) ** 2 * 50) & (np.cos(ang) > 0.9)
    rm = rc.cast(np.repeat(o[None], miss.sum(), axis=0), ang[miss])
    assert np.all(np.isinf(rm) | (rm > 6.9 - o[0]))


def test_discs_of_other_robots_exact_and_own_disc_ignored() -> None:
    origins = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    angles = np.array([0.0, math.pi / 2, math.atan2(0.1, 2.0)])
    centres = np.array([[2.0, 0.0], [0.0, 0.0]])
    radii = np.array([0.2, 0.2])
    t = cast_discs(origins, angles, centres, radii, ray_owner=np.array([1, 1, 1]))
    assert t[0] == pytest.approx(1.8)
    assert np.isinf(t[1])
    d = np.array([2.0, 0.1]) / math.hypot(2.0, 0.1)
    b = float(d @ centres[0])
    perp = float(d[0] * centres[0, 1] - d[1] * centres[0, 0])
    assert t[2] == pytest.approx(b - math.sqrt(0.04 - perp ** 2))


def test_disc_candidates_equal_casting_each_robot_on_its_own_discs() -> None:
    """The simulator casts every due robot's rays against all discs at once, each ray limited
    to its robot's candidate discs: the same distances, bit for bit, as one call per robot
    on that robot's discs alone."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        m, per = int(rng.integers(2, 8)), int(rng.integers(1, 40))
        centres = rng.uniform(-3.0, 3.0, (m, 2))
        radii = rng.uniform(0.1, 0.4, m)
        near = rng.random((m, m)) < 0.6
        np.fill_diagonal(near, False)
        origins = np.repeat(centres, per, axis=0)
        angles = rng.uniform(-math.pi, math.pi, m * per)
        both = cast_discs(origins, angles, centres, radii,
                          candidates=np.repeat(near, per, axis=0))
        for i in range(m):
            sl = slice(i * per, (i + 1) * per)
            alone = cast_discs(origins[sl], angles[sl], centres[near[i]], radii[near[i]])
            assert both[sl].tobytes() == alone.tobytes()


def random_rays(world, rng, cells: int, per_cell: int, jitter: float):
    """Rays from `per_cell` jittered origins in each of `cells` random free cells, at random
    angles: (origins (N, 2), angles (N,))."""
    free_r, free_c = np.nonzero(~world.occupied)
    pick = rng.choice(free_r.size, cells, replace=False)
    xs, ys = world.meta.cell_to_world(free_r[pick], free_c[pick])
    origins = np.repeat(np.stack([xs, ys], 1), per_cell, axis=0)
    origins += rng.uniform(-jitter, jitter, origins.shape)
    return origins, rng.uniform(-math.pi, math.pi, origins.shape[0])


def test_matches_brute_force_march_on_real_map(shared_maps) -> None:
    world = load_world(shared_maps / "nav2_depot" / "depot.yaml")
    rc = GridRaycaster(world.occupied, world.meta, 6.0)
    rng = np.random.default_rng(5)
    origins, ang = random_rays(world, rng, 40, 30, 0.02)
    r = rc.cast(origins, ang)
    # Brute force: march in 1/50 of a cell and report the first sample in an obstacle.
    step = world.meta.resolution / 50
    ts = np.arange(0.0, 6.0 + step, step)
    px = origins[:, :1] + ts[None] * np.cos(ang)[:, None]
    py = origins[:, 1:] + ts[None] * np.sin(ang)[:, None]
    row, col = world.meta.world_to_cell(px, py)
    h, w = world.shape
    inside = (row >= 0) & (row < h) & (col >= 0) & (col < w)
    occ = np.where(inside, world.occupied[np.clip(row, 0, h - 1), np.clip(col, 0, w - 1)], True)
    first = np.argmax(occ, axis=1)
    brute = np.where(occ.any(axis=1), ts[first], np.inf)
    # Same set of rays with a hit (a graze exactly at 6 m may differ).
    assert np.sum(np.isfinite(brute) != np.isfinite(r)) <= 2
    both = np.isfinite(brute) & np.isfinite(r)
    # Never later than the first sample inside an obstacle ...
    assert np.all(r[both] <= brute[both] + 1e-9)
    # ... and earlier by more than one march step only where the ray clips a corner by less
    # than the step: then the reported point is really on an obstacle (just past it is inside).
    d = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    with np.errstate(invalid="ignore"):
        late = both & (brute - r > step + 1e-9)
    for j in np.nonzero(late)[0]:
        eps = np.array([1e-7, 1e-6, 1e-5, 1e-4])
        p = origins[j] + (r[j] + eps)[:, None] * d[j]
        rr, cc = world.meta.world_to_cell(p[:, 0], p[:, 1])
        assert world.occupied[rr, cc].any(), (j, r[j], brute[j])
    assert np.mean(np.abs(brute[both] - r[both]) <= step + 1e-9) > 0.99


def test_origin_in_obstacle_and_per_ray_range() -> None:
    occ = np.zeros((50, 50), dtype=bool)
    occ[20:30, 20:30] = True
    rc = GridRaycaster(occ, GridMeta(0.1), 3.0)
    r = rc.cast(np.array([[2.5, 2.5], [1.0, 2.5], [1.0, 2.5]]), np.zeros(3),
                np.array([3.0, 3.0, 0.5]))
    assert r[0] == 0.0
    assert r[1] == pytest.approx(1.0)
    assert np.isinf(r[2])
    with pytest.raises(ValueError, match="max_range"):
        rc.cast(np.array([[1.0, 1.0]]), np.zeros(1), 4.0)
    with pytest.raises(ValueError, match="finite"):
        rc.cast(np.array([[np.nan, 1.0]]), np.zeros(1))


def test_distances_do_not_depend_on_the_windows(shared_maps) -> None:
    """Windows only group crossings: a cast with other window lengths gives bit-identical
    distances (every crossing's time and cell come from its index by the same formulas)."""
    world = load_world(shared_maps / "nav2_depot" / "depot.yaml")
    rng = np.random.default_rng(11)
    origins, ang = random_rays(world, rng, 60, 40, 0.05)
    ang[::7] = np.round(ang[::7] / (math.pi / 2)) * (math.pi / 2)    # axis-parallel rays too
    limits = rng.uniform(0.2, 6.0, origins.shape[0])
    ref = GridRaycaster(world.occupied, world.meta, 6.0).cast(origins, ang, limits)
    assert np.isfinite(ref).sum() > origins.shape[0] // 4
    for first, budget in ((1, 1), (3, 64), (30, 1 << 20)):
        other = GridRaycaster(world.occupied, world.meta, 6.0, first_window=first,
                              window_budget=budget).cast(origins, ang, limits)
        assert np.array_equal(other, ref)
