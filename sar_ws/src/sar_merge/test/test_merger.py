"""estimate_transform on synthetic pairs with known transforms: each keypoint kind alone and
hybrid, resolutions, bad and empty input."""

from __future__ import annotations

import numpy as np
import pytest

from sar_common.grid import GridMeta
from sar_merge.merger import MergeInputError, MergeParams, estimate_transform
from sar_merge.render import rescale_grid
from sar_merge.synthetic import demo_pair as pair
from sar_merge.synthetic import is_correct as _is_correct


def is_correct(r, pr) -> bool:
    return _is_correct((r.x, r.y, r.theta), pr)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_hybrid_recovers_known_transform(seed):
    pr = pair(seed)
    r = estimate_transform(pr.occ_a, pr.meta_a, pr.occ_b, pr.meta_b)
    assert r.accepted, r.reason
    assert is_correct(r, pr), (r.x, r.y, r.theta, pr.truth)
    assert r.method in ("hybrid", "sift", "area", "correlation")
    assert 0.5 < r.confidence <= 1.0 and r.inliers >= 3 and r.seconds > 0


def test_hybrid_on_slam_like_maps_with_different_noise():
    pr = pair(11, density=0.35, kind="slam", noise_b=0.1)
    r = estimate_transform(pr.occ_a, pr.meta_a, pr.occ_b, pr.meta_b)
    assert r.accepted, r.reason
    assert is_correct(r, pr)


def test_sift_only():
    pr = pair(4, density=0.5)
    r = estimate_transform(pr.occ_a, pr.meta_a, pr.occ_b, pr.meta_b,
                           MergeParams(keypoints="sift"))
    assert r.accepted, r.reason
    assert r.method == "sift"
    assert is_correct(r, pr)
    assert r.details["n_area"] == 0 and r.details["n_intensity"] > 0


def test_area_only():
    # sparse, separate obstacles: the setting connected components are made for
    pr = pair(5, density=0.12, overlap=0.8)
    r = estimate_transform(pr.occ_a, pr.meta_a, pr.occ_b, pr.meta_b,
                           MergeParams(keypoints="area"))
    assert r.accepted, r.reason
    assert r.method == "area"
    assert is_correct(r, pr)
    assert r.details["n_intensity"] == 0 and r.details["n_area"] > 0


def test_pure_translation_and_exact_numbers():
    """A shifted copy: B's frame is A's frame moved by (1.0, -0.5) m, no rotation."""
    pr = pair(6, density=0.4, overlap=1.0)
    occ = pr.occ_a
    meta_b = GridMeta(0.1, pr.meta_a.origin_x - 1.0, pr.meta_a.origin_y + 0.5)
    r = estimate_transform(occ, pr.meta_a, occ, meta_b)
    assert r.accepted, r.reason
    assert r.x == pytest.approx(1.0, abs=0.05) and r.y == pytest.approx(-0.5, abs=0.05)
    assert r.theta == pytest.approx(0.0, abs=np.deg2rad(0.5))


def test_different_resolutions_are_rescaled():
    pr = pair(7, density=0.4, overlap=0.8)
    fine_b = rescale_grid(pr.occ_b, 2.0)  # 0.05 m cells, same frame
    meta_b = GridMeta(0.05, pr.meta_b.origin_x, pr.meta_b.origin_y)
    r = estimate_transform(pr.occ_a, pr.meta_a, fine_b, meta_b)
    assert r.accepted, r.reason
    assert is_correct(r, pr)


def test_empty_unknown_and_featureless_maps_are_rejected_with_reason():
    pr = pair(8)
    unknown = np.full((100, 100), -1, np.int8)
    r = estimate_transform(pr.occ_a, pr.meta_a, unknown, GridMeta(0.1))
    assert not r.accepted and "empty" in r.reason
    free = np.zeros((100, 100), np.int8)
    r = estimate_transform(free, GridMeta(0.1), pr.occ_b, pr.meta_b)
    assert not r.accepted and "no occupied" in r.reason


def test_no_overlap_is_rejected():
    pr = pair(9, overlap=0.0, window=110)
    r = estimate_transform(pr.occ_a, pr.meta_a, pr.occ_b, pr.meta_b)
    assert not r.accepted
    assert r.reason


def test_malformed_input_raises():
    with pytest.raises(MergeInputError):
        estimate_transform(np.zeros(10, np.int8), GridMeta(0.1), np.zeros((5, 5), np.int8),
                           GridMeta(0.1))
    with pytest.raises(MergeInputError):
        estimate_transform(np.full((5, 5), 120, np.int16), GridMeta(0.1),
                           np.zeros((5, 5), np.int8), GridMeta(0.1))
    with pytest.raises(MergeInputError):
        MergeParams(keypoints="orb")


def test_repeatable_with_seed():
    pr = pair(10)
    r1 = estimate_transform(pr.occ_a, pr.meta_a, pr.occ_b, pr.meta_b, MergeParams(seed=3))
    r2 = estimate_transform(pr.occ_a, pr.meta_a, pr.occ_b, pr.meta_b, MergeParams(seed=3))
    assert (r1.accepted, r1.x, r1.y, r1.theta) == (r2.accepted, r2.x, r2.y, r2.theta)


def _on_canvas(occ: np.ndarray, meta: GridMeta, side: int, row: int, col: int):
    """The map pasted into a side x side unknown canvas at (row, col), same frame."""
    big = np.full((side, side), -1, np.int8)
    big[row:row + occ.shape[0], col:col + occ.shape[1]] = occ
    r = meta.resolution
    return big, GridMeta(r, meta.origin_x - col * r, meta.origin_y - row * r, meta.origin_yaw)


def test_small_known_area_on_a_large_unknown_canvas_is_merged():
    """Issue 16, finding 11: 13 m explored windows inside 200 m unknown canvases (2000 cells a
    side). Shrinking the whole canvas to max_work_dim would leave each area a few cells wide;
    the merger crops to the known bounding box first."""
    pr = pair(1)
    big_a, meta_a = _on_canvas(pr.occ_a, pr.meta_a, 2000, 900, 700)
    big_b, meta_b = _on_canvas(pr.occ_b, pr.meta_b, 2000, 300, 1500)
    r = estimate_transform(big_a, meta_a, big_b, meta_b)
    assert r.accepted, r.reason
    assert is_correct(r, pr), (r.x, r.y, r.theta, pr.truth)
