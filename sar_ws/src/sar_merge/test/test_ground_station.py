"""GroundStation (the merge node's core): when a merge runs, what it uses, and when its result
is handed out -- within the tick, or merge_latency later from a worker thread."""

from __future__ import annotations

import numpy as np
import pytest

from sar_common.grid import GridMeta
from sar_merge.ground_station import GroundStation, reliability_weights
from sar_merge.merge_node import DEFAULTS
from sar_merge.synthetic import demo_pair, is_correct


def _station(background: bool = True, **p) -> GroundStation:
    params = {**DEFAULTS, "robot_ids": ["r1", "r2"], "input_lag": 0.3, **p}
    return GroundStation(params, background=background)


@pytest.fixture(scope="module")
def pair():
    return demo_pair(41, density=0.4, overlap=0.7)


def _meta(pr, rid: str) -> GridMeta:
    m = pr.meta_a if rid == "r1" else pr.meta_b
    return GridMeta(m.resolution, m.origin_x, m.origin_y, 0.0, f"{rid}/map")


def _feed(st: GroundStation, pr, stamp: float = 0.0) -> None:
    st.add_map("r1", stamp, pr.occ_a, _meta(pr, "r1"))
    st.add_map("r2", stamp, pr.occ_b, _meta(pr, "r2"))


def _ticks(st: GroundStation, t_end: float, dt: float = 0.1) -> dict[float, object]:
    outs = {}
    for k in range(1, int(round(t_end / dt)) + 1):
        out = st.tick(round(k * dt, 9))
        if out is not None:
            outs[round(k * dt, 9)] = out
    return outs


def test_without_latency_the_merge_comes_out_in_its_tick(pair):
    st = _station(lockstep=True, merge_latency=0.0, merge_period=5.0)
    _feed(st, pair)
    outs = _ticks(st, 1.0)
    # maps stamped 0 are taken at the first tick >= input_lag (0.3 s), merged there
    assert list(outs) == [0.3]
    out = outs[0.3]
    assert out.stamp == pytest.approx(0.3)
    r2 = out.alignments["r2"]
    assert r2.accepted and is_correct((r2.x, r2.y, r2.theta), pair)
    assert out.merged is not None and set(out.per_robot) == {"r1", "r2"}
    assert st.accepted_count == 1 and st.last_merge == pytest.approx(0.3)


@pytest.mark.parametrize("background", [True, False])
def test_latency_hands_the_same_result_out_later(pair, background):
    ref = _station(lockstep=True, merge_latency=0.0)
    _feed(ref, pair)
    want = _ticks(ref, 1.0)[0.3]
    st = _station(background=background, lockstep=True, merge_latency=2.0)
    _feed(st, pair)
    outs = _ticks(st, 3.0)
    assert list(outs) == [2.3]           # started at 0.3, handed out 2.0 s of sim time later
    got = outs[2.3]
    assert got.started == pytest.approx(0.3)   # the maps it used are from then
    assert got.stamp == pytest.approx(2.3)     # published (and stamped) at the hand-out tick
    for rid in ("r1", "r2"):
        a, b = got.alignments[rid], want.alignments[rid]
        assert (a.accepted, a.x, a.y, a.theta) == (b.accepted, b.x, b.y, b.theta)
        assert np.array_equal(got.per_robot[rid][0], want.per_robot[rid][0])
    assert st.alignments is got.alignments and st.accepted_count == 1
    st.close()


def test_no_new_merge_while_one_is_in_flight(pair):
    st = _station(lockstep=True, merge_latency=2.0, merge_period=0.5)
    _feed(st, pair)
    st.tick(0.3)                         # starts a merge due at 2.3
    _feed(st, pair, stamp=0.5)           # a changed map (same content is not a change) ...
    st.add_map("r2", 0.5, np.flipud(pair.occ_b).copy(), _meta(pair, "r2"))
    outs = _ticks(st, 5.0)
    # ... waits for the first merge: the second starts at 2.3 and is handed out at 4.3
    assert sorted(outs) == [2.3, 4.3]
    assert outs[4.3].started == pytest.approx(2.3)
    st.close()


def test_bad_settings_and_weights():
    with pytest.raises(ValueError, match="merge_latency"):
        _station(lockstep=True, merge_latency=-1.0)
    with pytest.raises(ValueError, match="merge_period"):
        _station(merge_period=float("nan"))
    assert reliability_weights(["r1", "r2"], [0.0]) == {}
    w = reliability_weights(["r1", "r2"], [1.0, 2.0])
    assert w["r1"] == pytest.approx(0.8) and w["r2"] == pytest.approx(0.2)


def test_transforms_are_re_estimated_only_when_a_map_grew(pair):
    st = _station(lockstep=False, merge_period=0.0, remerge_growth=0.1)
    small_a = pair.occ_a.copy()
    known = np.flatnonzero(small_a.ravel() >= 0)
    small_a.ravel()[known[: known.size // 2]] = -1      # r1 starts with half its map
    st.add_map("r1", 0.0, small_a, _meta(pair, "r1"))
    st.add_map("r2", 0.0, pair.occ_b, _meta(pair, "r2"))
    first = st.tick(1.0)
    assert [p[:2] for p in first.pairs] == [("r1", "r2")]
    # a map that changed a little: fused again, transforms kept
    nudged = small_a.copy()
    nudged.ravel()[known[: 50]] = 0
    st.add_map("r1", 1.0, nudged, _meta(pair, "r1"))
    second = st.tick(2.0)
    assert second is not None and second.pairs == []
    assert (second.per_robot["r1"][0] >= 0).sum() > (first.per_robot["r1"][0] >= 0).sum()
    # doubling the known area is new evidence: re-estimated
    st.add_map("r1", 2.0, pair.occ_a, _meta(pair, "r1"))
    third = st.tick(3.0)
    assert [p[:2] for p in third.pairs] == [("r1", "r2")] and third.alignments["r2"].accepted
    with pytest.raises(ValueError, match="remerge_growth"):
        _station(remerge_growth=-0.5)
