"""Fusion rules (eq. 4.49), the warp (eqs. 4.47, 4.48), and verification rejecting a wrong
transform."""

from __future__ import annotations

import numpy as np
import pytest

from sar_common.grid import GridMeta
from sar_merge.fusion import FusionError, PlacedGrid, fuse, fuse_pair, reliability_weights
from sar_merge.geometry import frame_to_pixel_transform, rigid_matrix
from sar_merge.synthetic import demo_pair
from sar_merge.verification import MapAgreement, VerificationParams, warp_grid


def test_cells_known_in_one_map_keep_their_value_overlap_is_weighted():
    a = np.full((4, 6), -1, np.int8)
    a[:, :4] = 20          # A knows columns 0..3
    b = np.full((4, 6), -1, np.int8)
    b[:, 2:] = 80          # B knows columns 2..5; overlap = columns 2, 3
    meta = GridMeta(1.0)
    occ, m = fuse_pair(a, meta, b, meta, 0.0, 0.0, 0.0, alpha=0.75)
    assert occ.shape == (4, 6) and (m.origin_x, m.origin_y) == (0.0, 0.0)
    assert np.all(occ[:, :2] == 20)             # only in M1
    assert np.all(occ[:, 4:] == 80)             # only in M2'
    assert np.all(occ[:, 2:4] == 35)            # 0.75 * 20 + 0.25 * 80


def test_logodds_mode_sums_evidence():
    a = np.full((2, 2), 80, np.int8)
    occ, _ = fuse_pair(a, GridMeta(1.0), a, GridMeta(1.0), 0, 0, 0, mode="logodds")
    # two independent 0.8 observations: odds 4 * 4 = 16 -> p = 16/17
    assert np.all(occ == round(100 * 16 / 17))


def test_output_bounds_both_maps_and_unknown_stays_unknown():
    a = np.zeros((10, 10), np.int8)
    b = np.zeros((10, 10), np.int8)
    b[5, 5] = 100
    # B's frame is A's moved by (20, 0) m: disjoint, the output spans both with a gap
    occ, m = fuse_pair(a, GridMeta(1.0), b, GridMeta(1.0), 20.0, 0.0, 0.0)
    assert occ.shape == (10, 30)
    assert np.all(occ[:, 10:20] == -1)
    assert occ[5, 25] == 100


def test_rotation_warp_places_cells_where_eq_4_47_says():
    b = np.full((20, 20), -1, np.int8)
    b[2, 15] = 100                      # cell centre (15.5, 2.5) m in B's frame
    a = np.zeros((1, 1), np.int8)
    occ, m = fuse_pair(a, GridMeta(1.0), b, GridMeta(1.0), 3.0, 1.0, np.pi / 2, alpha=0.5)
    # p_A = R(90 deg) (15.5, 2.5) + (3, 1) = (-2.5 + 3, 15.5 + 1) = (0.5, 16.5)
    r, c = m.world_to_cell(0.5, 16.5)
    assert occ[r, c] == 100
    assert (occ == 100).sum() == 1


def test_reliability_weights_follow_inverse_variance():
    w = reliability_weights([0.1, 0.2])
    assert w.sum() == pytest.approx(1.0)
    assert w[0] == pytest.approx(0.8)      # 1/0.01 : 1/0.04 = 4 : 1
    with pytest.raises(FusionError):
        reliability_weights([-1.0])


def test_fusion_refuses_bad_input_and_oversized_output():
    a = np.zeros((4, 4), np.int8)
    with pytest.raises(FusionError):
        fuse_pair(a, GridMeta(1.0), a, GridMeta(1.0), 0, 0, 0, alpha=1.5)
    with pytest.raises(FusionError):
        fuse_pair(a, GridMeta(1.0), a, GridMeta(1.0), 1e6, 0, 0, max_cells=10_000)
    with pytest.raises(FusionError):
        fuse([])
    with pytest.raises(FusionError):
        fuse([PlacedGrid(a, GridMeta(1.0), np.eye(3), 0.0)])


def test_warp_grid_is_nearest_neighbour():
    g = np.array([[0, 100], [-1, 55]], np.int8)
    out = warp_grid(g, np.eye(3), (2, 2))
    assert np.array_equal(out, g)


def test_verification_accepts_truth_and_rejects_wrong_transform():
    pr = demo_pair(21, density=0.4, overlap=0.6)
    H = frame_to_pixel_transform(rigid_matrix(*pr.truth), pr.meta_a, pr.meta_b, 0.1)
    agreement = MapAgreement(pr.occ_a, pr.occ_b, VerificationParams())
    good = agreement.score(H)
    assert good.accepted and good.kappa > 0.9
    wrong = frame_to_pixel_transform(
        rigid_matrix(pr.truth[0] + 2.0, pr.truth[1] - 1.0, pr.truth[2] + 0.3),
        pr.meta_a, pr.meta_b, 0.1)
    bad = agreement.score(wrong)
    assert not bad.accepted
    assert "disagree" in bad.reason or "overlap" in bad.reason
    assert bad.kappa < 0.4
    far = frame_to_pixel_transform(rigid_matrix(500.0, 0.0, 0.0), pr.meta_a, pr.meta_b, 0.1)
    none = agreement.score(far)
    assert not none.accepted and "no overlap" in none.reason


def test_uncertain_cells_are_no_evidence_in_the_agreement():
    """Cells between the free and occupied thresholds (partly observed on real SLAM maps)
    must not count against a correct alignment, and must not make a wrong one pass."""
    rng = np.random.default_rng(4)
    occ = np.zeros((120, 120), np.int8)
    occ[[0, -1], :] = 100
    occ[:, [0, -1]] = 100
    for r, c in rng.integers(10, 110, (25, 2)):
        occ[r:r + 4, c:c + 6] = 100
    b = occ.copy()
    band = b[40:90, 20:100]
    band[band == 0] = 40  # a large partly observed region in B
    ag = MapAgreement(occ, b, VerificationParams())
    right = ag.score(np.eye(3))
    assert right.accepted and right.kappa > 0.95, right
    shifted = np.array([[1.0, 0, 9.0], [0, 1.0, 5.0], [0, 0, 1.0]])
    assert not ag.score(shifted).accepted
