"""Unit tests of the radio link model (no ROS): range, attenuation through walls, multi-hop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sar_common.grid import GridMeta
from sar_common.map_io import load_map
from sar_sim.radio import (
    GROUND,
    LinkGraph,
    LossModel,
    RadioParams,
    compute_link_graph,
    occupied_length,
)


def _empty_world(size_m: float = 20.0, res: float = 0.1):
    n = int(round(size_m / res))
    return np.zeros((n, n), dtype=np.int8), GridMeta(res, 0.0, 0.0, 0.0, "world")


def test_range_disk_is_inclusive_and_sharp():
    p = RadioParams(range_m=8.0, ground_x=0.0, ground_y=0.0)
    g = compute_link_graph({"r1": (7.99, 0.0), "r2": (0.0, 8.01)}, p)
    assert g.nodes == (GROUND, "r1", "r2")
    assert g.reachable_ground == {"r1"}
    assert g.neighbours(GROUND) == {"r1"}
    # r1-r2 are sqrt(7.99^2 + 8.01^2) ~ 11.3 m apart: no link
    assert g.neighbours("r2") == set()
    (link,) = g.links
    assert (link.a, link.b) == (GROUND, "r1")
    assert link.distance == pytest.approx(7.99)
    assert link.quality == 1.0 and link.attenuation_db == 0.0


def test_ground_station_position_is_used():
    p = RadioParams(range_m=3.0, ground_x=10.0, ground_y=-5.0)
    g = compute_link_graph({"r1": (11.0, -4.0), "r2": (0.0, 0.0)}, p)
    assert g.reachable_ground == {"r1"}


def test_wall_attenuation_counts_the_thickness_crossed():
    occ, meta = _empty_world()
    occ[:, 100:103] = 100          # a 0.3 m thick wall at x in [10.0, 10.3)
    lengths = occupied_length(np.array([[5.0, 10.0], [5.0, 5.0], [5.0, 2.0]]),
                              np.array([[15.0, 10.0], [15.0, 15.0], [9.0, 2.0]]), occ, meta)
    assert lengths[0] == pytest.approx(0.3, abs=0.5 * meta.resolution)
    # 45 degrees: the segment crosses 0.3 * sqrt(2) of wall
    assert lengths[1] == pytest.approx(0.3 * math.sqrt(2), abs=0.5 * meta.resolution)
    assert lengths[2] == 0.0        # stops short of the wall

    p = RadioParams(range_m=12.0, ground_x=5.0, ground_y=10.0, attenuation_db_per_m=20.0,
                    link_budget_db=10.0)
    g = compute_link_graph({"r1": (15.0, 10.0), "r2": (5.0, 16.0)}, p, occ, meta)
    ground_r1 = [lk for lk in g.links if {lk.a, lk.b} == {GROUND, "r1"}]
    assert len(ground_r1) == 1
    assert ground_r1[0].attenuation_db == pytest.approx(6.0, abs=1.0)
    assert ground_r1[0].quality == pytest.approx(1.0 - ground_r1[0].attenuation_db / 10.0)
    ground_r2 = [lk for lk in g.links if {lk.a, lk.b} == {GROUND, "r2"}]
    assert ground_r2[0].quality == 1.0          # same side of the wall
    # a thicker wall uses up the whole budget: the link is gone although in range
    occ[:, 100:110] = 100
    g = compute_link_graph({"r1": (15.0, 10.0)}, p, occ, meta)
    assert g.links == () and g.reachable_ground == frozenset()
    # attenuation off: the wall does not matter
    g = compute_link_graph({"r1": (15.0, 10.0)}, RadioParams(range_m=12.0, ground_x=5.0,
                                                             ground_y=10.0), occ, meta)
    assert g.reachable_ground == {"r1"}


def test_multi_hop_relays_along_a_chain():
    pos = {"r1": (6.0, 0.0), "r2": (12.0, 0.0), "r3": (18.0, 0.0), "r4": (40.0, 0.0)}
    single = compute_link_graph(pos, RadioParams(range_m=7.0))
    assert single.reachable_ground == {"r1"}
    assert single.route("r3", GROUND) is None
    assert single.route("r1", "r2") == ["r1", "r2"]
    relay = compute_link_graph(pos, RadioParams(range_m=7.0, multi_hop=True))
    assert relay.reachable_ground == {"r1", "r2", "r3"}
    assert relay.route("r3", GROUND) == ["r3", "r2", "r1", GROUND]
    assert relay.route("r4", GROUND) is None
    assert relay.delivery_probability("r3", GROUND, loss_probability=0.1) == pytest.approx(
        0.9 ** 3)
    assert relay.delivery_probability("r4", "r1") == 0.0


def test_route_prefers_the_more_reliable_chain():
    from sar_sim.radio import Link
    links = [Link(GROUND, "r1", 5, 0.3, 14), Link(GROUND, "r2", 5, 1.0, 0),
             Link("r2", "r1", 5, 1.0, 0)]
    g = LinkGraph.from_links([GROUND, "r1", "r2"], links, multi_hop=True)
    assert g.route("r1", GROUND) == ["r1", "r2", GROUND]
    assert g.delivery_probability("r1", GROUND) == pytest.approx(1.0)
    # a base loss per hop penalises the longer chain: at 0.5 it still wins (0.25 vs 0.15),
    # at 0.8 the direct weak hop wins (0.3 * 0.2 = 0.06 vs 0.2 ** 2 = 0.04)
    assert g.route("r1", GROUND, loss_probability=0.5) == ["r1", "r2", GROUND]
    assert g.route("r1", GROUND, loss_probability=0.8) == ["r1", GROUND]


def test_params_from_dict_rejects_unknown_and_bad_keys():
    p = RadioParams.from_dict({"range_m": 5, "multi_hop": True, "ground_x": 1.5})
    assert p.range_m == 5 and p.multi_hop and p.ground_x == 1.5
    with pytest.raises(ValueError, match="rang_m"):
        RadioParams.from_dict({"rang_m": 5.0})
    with pytest.raises(ValueError, match="range_m"):
        RadioParams.from_dict({"range_m": -1.0})
    with pytest.raises(ValueError, match="range_m"):
        RadioParams.from_dict({"range_m": "far"})
    with pytest.raises(ValueError, match="multi_hop"):
        RadioParams.from_dict({"multi_hop": "yes"})
    with pytest.raises(ValueError, match="loss_probability"):
        RadioParams.from_dict({"loss_probability": 1.0})
    with pytest.raises(ValueError, match="ground_y"):
        RadioParams.from_dict({"ground_y": float("nan")})
    with pytest.raises(ValueError, match="seed"):
        RadioParams.from_dict({"seed": 1.5})
    with pytest.raises(ValueError, match="ground"):
        compute_link_graph({"ground": (0.0, 0.0)}, RadioParams())
    with pytest.raises(ValueError, match="r1"):
        compute_link_graph({"r1": (float("inf"), 0.0)}, RadioParams())


def test_loss_model_is_seeded_order_independent_and_calibrated():
    a, b = LossModel(7), LossModel(7)
    seq_a = [a.delivered("s1", 0.7) for _ in range(200)]
    # b sees another stream interleaved: s1's decisions must not change
    seq_b = []
    for _ in range(200):
        b.delivered("s2", 0.5)
        seq_b.append(b.delivered("s1", 0.7))
    assert seq_a == seq_b
    assert seq_a != [LossModel(8).delivered("s1", 0.7) for _ in range(200)]
    m = LossModel(1)
    rate = np.mean([m.delivered("x", 0.7) for _ in range(4000)])
    assert rate == pytest.approx(0.7, abs=0.03)   # 4 sigma for n = 4000
    assert not LossModel(0).delivered("y", 0.0) and LossModel(0).delivered("y", 1.0)
    with pytest.raises(ValueError):
        LossModel(-1)


@pytest.mark.parametrize("name", ["nav2_depot/depot.yaml", "nav2_warehouse/warehouse.yaml"])
def test_occupied_length_matches_dense_reference_on_real_maps(shared_maps, name):
    occ, meta = load_map(shared_maps / name)
    h, w = occ.shape
    rng = np.random.default_rng(3)
    x0, y0 = meta.origin_x, meta.origin_y
    span = np.array([w * meta.resolution, h * meta.resolution])
    starts = np.array([x0, y0]) + rng.random((40, 2)) * span
    ends = np.array([x0, y0]) + rng.random((40, 2)) * span
    got = occupied_length(starts, ends, occ, meta)
    # reference: 40 samples per cell, one segment at a time
    for s, e, g in zip(starts, ends, got, strict=True):
        d = float(np.hypot(*(e - s)))
        n = max(1, int(np.ceil(d / meta.resolution * 40)))
        t = (np.arange(n) + 0.5) / n
        pts = s + t[:, None] * (e - s)
        r, c = meta.world_to_cell(pts[:, 0], pts[:, 1])
        ok = (r >= 0) & (r < h) & (c >= 0) & (c < w)
        ref = np.count_nonzero(occ[r[ok], c[ok]] >= 65) * d / n
        crossings = max(1, np.count_nonzero(np.diff(occ[r[ok], c[ok]] >= 65)))
        # half-cell sampling misplaces each boundary crossing by at most half a sample
        assert abs(g - ref) <= 0.5 * meta.resolution * crossings + 1e-9
    assert got.max() > 0.0      # the real maps do have walls on random lines
