"""Several robots: chaining through the most confident pairs, stability of published
transforms, the fused global map."""

from __future__ import annotations

import numpy as np
import pytest

from sar_common.grid import GridMeta
from sar_common.motion import compose, inverse
from sar_merge.merger import MergeResult, estimate_transform
from sar_merge.multi_robot import MultiRobotAligner, fused_map, maximum_spanning_tree
from sar_merge.synthetic import full_map, is_correct, random_world


def test_maximum_spanning_tree_prefers_confident_edges():
    edges = {("r1", "r2"): 0.9, ("r1", "r3"): 0.2, ("r2", "r3"): 0.8, ("r3", "r4"): 0.5}
    parent = maximum_spanning_tree(["r1", "r2", "r3", "r4", "r5"], edges, "r1")
    assert parent == {"r2": "r1", "r3": "r2", "r4": "r3"}   # r5 unreachable


def test_chain_places_robot_that_overlaps_only_another_robot():
    """A, B, C explore three windows along a corridor of rubble: C overlaps B only."""
    rng = np.random.default_rng(4)
    world = random_world(420, 0.4, rng)
    wmeta = GridMeta(0.1)
    poses = {"r1": np.array([10.0, 21.0, 0.3]), "r2": np.array([21.0, 20.0, -1.2]),
             "r3": np.array([32.0, 21.0, 2.5])}
    windows = {"r1": (1.0, 12.0, 19.0, 30.0), "r2": (12.0, 11.0, 30.0, 29.0),
               "r3": (23.0, 12.0, 41.0, 30.0)}
    maps = {}
    for k in poses:
        meta = GridMeta(0.1, -13.0, -13.0)
        maps[k] = (full_map(world, wmeta, windows[k], poses[k], meta, (260, 260)), meta)
    aligner = MultiRobotAligner("r1")
    aligner.estimate_pairs(maps, set(maps), estimate_transform)
    assert aligner.pairs[("r1", "r2")].accepted and aligner.pairs[("r2", "r3")].accepted
    assert not aligner.pairs[("r1", "r3")].accepted       # no overlap between A and C
    al = aligner.solve(["r1", "r2", "r3"])
    assert al["r1"].method == "reference"
    assert al["r3"].accepted and al["r3"].method == "chain" and al["r3"].via == ["r1", "r2",
                                                                                 "r3"]
    truth = compose(inverse(poses["r1"]), poses["r3"])
    te = np.hypot(al["r3"].x - truth[0], al["r3"].y - truth[1])
    assert te < 0.3 and abs(al["r3"].theta - truth[2]) < np.deg2rad(2)
    assert aligner.accepted_count == 2 and aligner.rejected_count == 1
    # the fused map in r3's own frame contains r1's cells, and the global map bounds all
    occ_g, meta_g = fused_map(maps, al)
    assert meta_g.frame_id == "global" and (occ_g >= 0).sum() > (maps["r1"][0] >= 0).sum()
    occ_3, meta_3 = fused_map(maps, al, target="r3", frame_id="r3/map")
    assert meta_3.frame_id == "r3/map" and (occ_3 >= 0).sum() == pytest.approx(
        (occ_g >= 0).sum(), rel=0.05)


def _result(x, conf, accepted=True):
    return MergeResult(accepted, x, 0.0, 0.0, conf, 10, "hybrid")


def test_published_transform_is_stable_unless_clearly_better():
    aligner = MultiRobotAligner("r1")
    aligner.update_pair("r1", "r2", _result(1.0, 0.80))
    assert aligner.solve(["r1", "r2"])["r2"].x == 1.0
    aligner.update_pair("r1", "r2", _result(5.0, 0.85))      # different, not clearly better
    assert aligner.solve(["r1", "r2"])["r2"].x == 1.0
    aligner.update_pair("r1", "r2", _result(1.1, 0.81))      # same, barely more confident
    assert aligner.solve(["r1", "r2"])["r2"].x == 1.0
    aligner.update_pair("r1", "r2", _result(5.0, 0.97))      # different and clearly better
    assert aligner.solve(["r1", "r2"])["r2"].x == 5.0
    aligner.update_pair("r1", "r2", _result(0.0, 0.0, accepted=False))  # a failed retry
    assert aligner.solve(["r1", "r2"])["r2"].x == 5.0


def test_unplaced_robot_has_reason():
    aligner = MultiRobotAligner("r1")
    aligner.update_pair("r1", "r2", _result(0.0, 0.0, accepted=False))
    al = aligner.solve(["r1", "r2"])
    assert not al["r2"].accepted and "r1" in al["r2"].reason


def test_is_correct_helper_rejects_offsets():
    from sar_merge.synthetic import demo_pair
    pr = demo_pair(3)
    assert is_correct(pr.truth, pr)
    assert not is_correct((pr.truth[0] + 0.5, pr.truth[1], pr.truth[2]), pr)
