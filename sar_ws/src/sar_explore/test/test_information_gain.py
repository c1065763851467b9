"""Cell entropy (eq. 4.10) and the region sum U_I (eq. 4.9) against hand-computed values."""

import math

import numpy as np
import pytest

from sar_explore.information_gain import (
    InformationGainError,
    cell_entropy,
    entropy_map,
    information_gain_at,
    information_gain_map,
)


def h(p):
    return -p * math.log2(p) - (1 - p) * math.log2(1 - p)


def test_cell_entropy_values():
    assert cell_entropy(0.5) == pytest.approx(1.0)
    assert cell_entropy(0.0) == 0.0 and cell_entropy(1.0) == 0.0
    assert cell_entropy(0.25) == pytest.approx(0.8112781245)
    assert cell_entropy(np.nan) == pytest.approx(1.0)
    np.testing.assert_allclose(cell_entropy(np.array([0.1, 0.9])), [h(0.1), h(0.9)])


def test_entropy_map_is_eq_4_10_of_each_cell_bit_for_bit():
    """The int8 lookup gives the floats that computing each cell gives, for every int8
    value (unknown -1 -> 1 bit; values above 100 are clipped to p = 1); other integer
    grids are computed cell by cell."""
    from sar_common.grid import occupancy_to_probability

    rng = np.random.default_rng(4)
    occ = rng.integers(-128, 128, (40, 37)).astype(np.int8)
    want = cell_entropy(occupancy_to_probability(occ, unknown=0.5)).astype(np.float32)
    got = entropy_map(occ)
    assert got.dtype == np.float32 and np.array_equal(got.view(np.uint32), want.view(np.uint32))
    assert got[occ == -1].tolist() == [1.0] * int((occ == -1).sum())
    wide = entropy_map(occ.astype(np.int16))
    assert np.array_equal(wide.view(np.uint32), want.view(np.uint32))


def test_region_sum_equals_hand_computation():
    occ = np.array([[-1, 0, 100],
                    [50, 25, -1],
                    [10, -1, 0]], dtype=np.int8)
    # unknown -> 1 bit each (3), 0 / 100 -> 0, 0.5 -> 1, 0.25 -> 0.811, 0.1 -> 0.469.
    expected_centre = 3 + 1 + h(0.25) + h(0.1)
    gain = information_gain_map(occ, 1)
    assert gain[1, 1] == pytest.approx(expected_centre, rel=1e-5)
    # Corner (0, 0): its 2x2 in-grid neighbourhood only (outside the grid counts 0 bits).
    assert gain[0, 0] == pytest.approx(1 + 0 + 1 + h(0.25), rel=1e-5)
    assert information_gain_at(occ, [1, 0], [1, 0], 1) == pytest.approx(
        [expected_centre, 1 + 1 + h(0.25)], rel=1e-5)


def test_region_of_radius_zero_is_the_cell_entropy():
    occ = np.array([[-1, 0], [30, 100]], dtype=np.int8)
    np.testing.assert_allclose(information_gain_map(occ, 0), entropy_map(occ), rtol=1e-6)


def test_unknown_region_maximal_obstacles_reduce_gain():
    occ = np.full((21, 21), -1, dtype=np.int8)
    gain = information_gain_map(occ, 2)
    assert gain[10, 10] == pytest.approx(25.0)
    occ[9:12, 9:12] = 100
    assert information_gain_map(occ, 2)[10, 10] == pytest.approx(16.0)


def test_bad_input():
    with pytest.raises(InformationGainError):
        information_gain_map(np.zeros((3, 3), dtype=np.int8), -1)
    with pytest.raises(InformationGainError):
        information_gain_map(np.zeros((3, 3), dtype=np.int8), 1.5)
    with pytest.raises(InformationGainError):
        entropy_map(np.zeros(5, dtype=np.int8))


def test_unknown_behind_a_mapped_wall_is_not_observable_and_counts_no_gain():
    from sar_explore.information_gain import observable_unknown

    # free left part, a mapped wall at column 10, unknown on both sides of a gap-free wall:
    # the unknown strip next to the free cells is observable, the far side is not
    occ = np.full((20, 30), -1, dtype=np.int8)
    occ[:, :6] = 0
    occ[:, 10] = 100
    seen = observable_unknown(occ, 20, 25)
    assert seen[:, 6:10].all() and not seen[:, 11:].any() and not seen[:, :6].any()
    # reach limits the steps from the free side
    assert observable_unknown(occ, 2, 25)[:, 6:8].all()
    assert not observable_unknown(occ, 2, 25)[:, 8:10].any()
    # a gap in the wall lets the far side be observed
    occ[9, 10] = -1
    assert observable_unknown(occ, 30, 25)[:, 11:].any()
    occ[9, 10] = 100
    # U_I beside the wall: the far side's unknown cells count with the plain sum, not here
    plain = information_gain_map(occ, 3)
    seen_gain = information_gain_map(occ, 3, observable_unknown(occ, 6, 25))
    assert seen_gain[5, 7] == plain[5, 7]           # R = columns 4..10: this side only
    assert seen_gain[5, 8] < plain[5, 8]            # R reaches column 11, behind the wall
    assert np.all(seen_gain <= plain)
    with pytest.raises(InformationGainError):
        information_gain_map(occ, 3, np.ones((2, 2), dtype=bool))


def test_opening_area_caps_a_pocket_by_its_size_and_leaves_open_unknown_unbounded():
    from sar_explore.information_gain import opening_area

    # mapped free field (rows 0-29) with a 3 x 4 unknown pocket behind a block (enclosed by
    # the block and free cells), and the unexplored rest (rows 30-39) reaching the grid edge
    occ = np.zeros((40, 40), dtype=np.int8)
    occ[30:, :] = -1
    occ[10:13, 20:24] = -1
    occ[9, 19:25] = 100
    occ[10:13, 27:30] = -1                     # a second pocket, 9 cells, 3 columns away
    area = opening_area(occ)
    assert area.dtype == np.float32 and area.shape == occ.shape
    assert area[13, 21] == 12                  # the free cell below the pocket opens onto 12
    assert area[11, 19] == 12 and area[11, 24] == 12
    assert np.isinf(area[29, 5])               # the frontier of the open unknown
    assert np.isinf(area[5, 5])                # no unknown neighbour: no cap
    assert area[13, 28] == 9
    # U_I capped by it: the pocket's frontier drops to the pocket's 12 bits (its R also
    # holds the other pocket), the open frontier keeps eq. 4.9's sum
    gain = information_gain_map(occ, 6)
    capped = np.minimum(gain, area)
    assert gain[13, 21] > 12 and capped[13, 21] == 12
    assert capped[29, 5] == gain[29, 5]
    # an enclosed region that is not touching the edge but big keeps its area
    occ2 = np.zeros((40, 40), dtype=np.int8)
    occ2[5:35, 5:35] = -1
    assert opening_area(occ2)[4, 10] == 900
    # nothing unknown: no cap anywhere; malformed input is refused
    assert np.isinf(opening_area(np.zeros((5, 5), np.int8))).all()
    with pytest.raises(InformationGainError):
        opening_area(np.zeros(5, dtype=np.int8))
    with pytest.raises(InformationGainError):
        opening_area(occ, np.ones((2, 2), dtype=bool))
