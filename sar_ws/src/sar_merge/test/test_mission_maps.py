"""Merging the maps robots actually build in missions (fixtures in test/data, recorded from
``./sar run`` bags: each robot's SLAM /rK/map at 0.05 m/cell, one-cell walls, unknown
obstacle interiors, each in its own start frame, about 40 % of the smaller map overlapping;
"mission_ground" is what the merge node received in a mission with merging, with large
areas of partly observed cells between the free and occupied thresholds).

The truth is the transform between the two SLAM map frames in the world, each fitted to the
robot's ground-truth trajectory (see the *_truth.json files)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from sar_common.map_io import load_map
from sar_merge.geometry import pixel_to_frame, rigid_matrix
from sar_merge.merger import estimate_transform

DATA = Path(__file__).parent / "data"
PAIRS = ("mission_w10_s2", "mission_w14_s3", "mission_ground_w14_s3")


def _load(name: str, rid: str):
    return load_map(DATA / f"{name}_{rid}.yaml")


def _errors(est, truth, occ_b, meta_b) -> tuple[float, float]:
    """Translation error [m] at the centre of B's known area, rotation error [deg]."""
    rows, cols = np.nonzero(occ_b >= 0)
    c = (pixel_to_frame(meta_b) @ np.array([cols.mean(), rows.mean(), 1.0]))[:2]
    Te, Tt = rigid_matrix(*est), rigid_matrix(*truth)
    d = (Te[:2, :2] @ c + Te[:2, 2]) - (Tt[:2, :2] @ c + Tt[:2, 2])
    dth = (est[2] - truth[2] + np.pi) % (2 * np.pi) - np.pi
    return float(np.hypot(*d)), float(np.rad2deg(abs(dth)))


@pytest.mark.parametrize("name", PAIRS)
def test_mission_map_pair_is_accepted_and_accurate(name):
    oa, ma = _load(name, "r1")
    ob, mb = _load(name, "r2")
    t = json.loads((DATA / f"{name}_truth.json").read_text())
    r = estimate_transform(oa, ma, ob, mb)
    assert r.accepted, r.reason
    te, re = _errors((r.x, r.y, r.theta), (t["x"], t["y"], t["theta"]), ob, mb)
    assert te < 0.2 and re < 3.0, (te, re, r.summary())
    assert r.confidence >= 0.8


def test_maps_from_two_different_worlds_are_rejected():
    """r1's map of the 10 m world against r2's (and r1's) map of the 14 m world: no transform
    relates them, so nothing may be accepted."""
    for ra, rb in (("r1", "r2"), ("r2", "r1")):
        oa, ma = _load(PAIRS[0], ra)
        ob, mb = _load(PAIRS[1], rb)
        r = estimate_transform(oa, ma, ob, mb)
        assert not r.accepted, r.summary()
        assert r.reason


def test_correlation_search_finds_the_truth_first_and_rejects_bad_settings():
    from sar_merge.correlation_search import CorrelationParams, correlation_candidates
    from sar_merge.geometry import matrix_to_xytheta, pixel_to_frame_transform

    oa, ma = _load(PAIRS[0], "r1")
    ob, mb = _load(PAIRS[0], "r2")
    t = json.loads((DATA / f"{PAIRS[0]}_truth.json").read_text())
    peaks = correlation_candidates(oa, ob)
    assert 1 <= len(peaks) <= CorrelationParams().candidates
    assert all(a.score >= b.score for a, b in zip(peaks, peaks[1:], strict=False))
    est = matrix_to_xytheta(pixel_to_frame_transform(peaks[0].matrix(), ma, mb,
                                                     ma.resolution))
    te, re = _errors(est, (t["x"], t["y"], t["theta"]), ob, mb)
    # before ICP: within about one search cell (0.125 m here) and one rotation step
    assert te < 0.4 and re < 3.0, (te, re)
    for bad in ({"rotation_step_deg": 0.0}, {"max_dim": 4}, {"candidates": 0}):
        with pytest.raises(ValueError):
            CorrelationParams(**bad)
