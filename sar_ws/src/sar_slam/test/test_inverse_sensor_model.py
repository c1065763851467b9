"""Eq. 3.15 on a hand-made case: which cells become free, occupied, or stay at the prior."""

import math

import numpy as np
import pytest

from sar_slam.inverse_sensor_model import (
    InverseSensorModel,
    build_scan_rays,
    scan_cell_masks,
    update_logodds,
)

RES = 0.1


def rays_for(ranges, angles, range_max=5.0, clear_no_return=True, laser_pose=(0.0, 0.0, 0.0)):
    r = np.asarray(ranges, dtype=np.float32)
    valid = np.isfinite(r)
    no_return = np.isposinf(r)
    return build_scan_rays(r, np.asarray(angles), valid, no_return, laser_pose, range_max,
                           clear_no_return)


def test_hand_made_scan_classifies_cells():
    # Robot at the centre of cell (10, 10) of a 21 x 21 window at 0.1 m, heading +x.
    pose = np.array([1.05, 1.05, 0.0])
    rays = rays_for([0.5, 0.3, np.inf], [0.0, math.pi / 2, math.pi], range_max=0.6,
                    clear_no_return=False)
    free, occ = scan_cell_masks(rays, pose, RES, 0, 0, (21, 21))
    # Beam along +x hits at x = 1.55 -> cell col 15; cells 10..14 of row 10 are free.
    assert occ[10, 15]
    assert all(free[10, c] for c in range(10, 15))
    assert not free[10, 15] and not occ[10, 16] and not free[10, 16]
    # Beam along +y hits at y = 1.35 -> row 13; rows 10..12 free.
    assert occ[13, 10]
    assert all(free[r, 10] for r in range(11, 13))
    # The max-range beam (-x) stays at the prior (eq. 3.15 case 1).
    assert not free[10, 5:10].any() and not occ[10, :10].any()
    # Nothing else is touched (eq. 3.15 case 2: cells not covered keep the prior).
    assert occ.sum() == 2
    assert free.sum() == 5 + 2  # the robot's own cell is shared by both beams


def test_no_return_beam_carves_free_space_when_enabled():
    pose = np.array([1.05, 1.05, 0.0])
    rays = rays_for([np.inf], [math.pi], range_max=0.6, clear_no_return=True)
    free, occ = scan_cell_masks(rays, pose, RES, 0, 0, (21, 21))
    assert not occ.any()
    # Free up to the cell holding the point at the usable range (x = 0.45 -> col 4).
    assert all(free[10, c] for c in range(4, 11))
    assert not free[10, 3]


def test_returns_beyond_max_range_used_only_carve():
    pose = np.array([1.05, 1.05, 0.0])
    rays = rays_for([0.9], [0.0], range_max=0.6, clear_no_return=True)
    free, occ = scan_cell_masks(rays, pose, RES, 0, 0, (21, 21))
    assert not occ.any() and free[10, 15] and not free[10, 17]


def test_off_base_laser_is_applied():
    # Laser 0.2 m ahead of the base, yawed by +90 deg: a 0.3 m return lies at (+0.2, +0.3).
    pose = np.array([1.05, 1.05, 0.0])
    rays = rays_for([0.3], [0.0], laser_pose=(0.2, 0.0, math.pi / 2))
    free, occ = scan_cell_masks(rays, pose, RES, 0, 0, (21, 21))
    assert occ[13, 12] and occ.sum() == 1
    assert free[10, 12] and not free[10, 10]


def test_logodds_update_follows_eq_3_14():
    model = InverseSensorModel(p_free=0.4, p_occ=0.75, logodds_min=-2.0, logodds_max=2.0)
    assert model.l_free == pytest.approx(math.log(0.4 / 0.6))
    assert model.l_occ == pytest.approx(math.log(3.0))
    win = np.zeros((3, 3), dtype=np.float32)
    free = np.zeros((3, 3), dtype=bool)
    occ = np.zeros((3, 3), dtype=bool)
    free[0, 0] = True
    occ[1, 1] = True
    update_logodds(win, free, occ, model)
    assert win[0, 0] == pytest.approx(model.l_free, abs=1e-6)
    assert win[1, 1] == pytest.approx(model.l_occ, abs=1e-6)
    assert win[2, 2] == 0.0
    for _ in range(5):
        update_logodds(win, free, occ, model)
    assert win[0, 0] == pytest.approx(-2.0) and win[1, 1] == pytest.approx(2.0)


def test_bad_model_parameters_are_refused():
    with pytest.raises(ValueError, match="p_free"):
        InverseSensorModel(p_free=0.6)
    with pytest.raises(ValueError, match="logodds_min"):
        InverseSensorModel(logodds_min=1.0)
