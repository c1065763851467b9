"""Team coordination (sar_explore.coordination): greedy assignment over path costs, claims
of team mates out of contact, crowded regions."""

from __future__ import annotations

import numpy as np
import pytest

from sar_common.grid import GridMeta
from sar_explore.coordination import (
    CoordinationError,
    Teammate,
    claim_weight,
    crowded_factor,
    greedy_assignment,
    left_claims,
    segment_points,
    stale_claim_coverage,
    team_path_costs,
    wake_coverage,
)
from sar_explore.path_cost import CostConfig, build_cost_grid


def test_claim_weight_is_full_in_contact_and_fades_to_zero():
    w = claim_weight(np.array([0.0, 10.0, 65.0, 120.0, 500.0]), 10.0, 120.0)
    np.testing.assert_allclose(w, [1.0, 1.0, 0.5, 0.0, 0.0])
    # no fading window: in contact or forgotten
    np.testing.assert_allclose(claim_weight(np.array([5.0, 11.0]), 10.0, 10.0), [1.0, 0.0])


def test_stale_claims_cover_by_age_and_fresh_ones_are_left_to_the_assignment():
    pts = np.array([[0.0, 0.0], [1.5, 0.0], [10.0, 0.0]])
    old = Teammate("r2", (5.0, 5.0), (0.0, 0.0, 3.0), age=65.0)
    fresh = Teammate("r3", (5.0, 5.0), (10.0, 0.0, 3.0), age=1.0)
    cov = stale_claim_coverage(pts, [old, fresh], contact_age=10.0, claim_memory=120.0)
    np.testing.assert_allclose(cov, [0.5, 0.25, 0.0])


def test_greedy_assignment_splits_two_branches_between_two_robots():
    # Two frontier clusters, left (x = -5) and right (x = +5). Both robots stand at the
    # centre, but the team mate is one metre nearer the right cluster by path.
    pts = np.array([[-5.0, 0.0], [-5.0, 0.5], [5.0, 0.0], [5.0, 0.5]])
    gain = np.full(4, 40.0)
    own = np.array([5.0, 5.0, 5.0, 5.0])
    mate = np.array([6.0, 6.0, 4.0, 4.0])
    costs = np.stack([own, mate])
    cov, target = greedy_assignment(pts, gain, costs, np.zeros_like(costs), np.array([3.0, 3.0]),
                                    1.0, 1.0, 1.0, own=0)
    assert target[1] in (2, 3)            # the mate is fixed first, on the right
    assert cov[2] == pytest.approx(1.0) or cov[3] == pytest.approx(1.0)
    assert cov[0] == 0.0 and cov[1] == 0.0
    # what this robot then picks with that coverage: the left cluster
    u = gain * (1 - cov) - own
    assert np.argmax(u) in (0, 1)


def test_greedy_assignment_honours_a_mates_commitment():
    # The mate is nearer the left cluster but committed to the right one (its current goal,
    # worth the switch margin): the assignment predicts it stays there.
    pts = np.array([[-5.0, 0.0], [5.0, 0.0]])
    gain = np.array([40.0, 40.0])
    costs = np.array([[5.0, 5.0], [4.0, 6.0]])
    bonus = np.array([[0.0, 0.0], [0.0, 50.0]])
    cov, target = greedy_assignment(pts, gain, costs, bonus, np.array([3.0, 3.0]), 1.0, 1.0, 1.0)
    assert target[1] == 1 and cov[1] == pytest.approx(1.0) and cov[0] == 0.0


def test_greedy_assignment_stops_at_own_turn_and_skips_unreachable_mates():
    pts = np.array([[0.0, 0.0], [8.0, 0.0]])
    gain = np.array([40.0, 40.0])
    # own is best on cell 0 and goes first: nothing of the mate's choice covers anything
    costs = np.array([[1.0, 9.0], [np.inf, np.inf]])
    cov, target = greedy_assignment(pts, gain, costs, np.zeros_like(costs), np.array([3.0, 3.0]),
                                    1.0, 1.0, 1.0, pre_coverage=np.array([0.0, 0.4]))
    assert target[0] == 0 and target[1] == -1
    np.testing.assert_allclose(cov, [0.0, 0.4])


def test_greedy_assignment_rejects_bad_shapes():
    with pytest.raises(CoordinationError):
        greedy_assignment(np.zeros((3, 2)), np.zeros(3), np.zeros((2, 4)), np.zeros((2, 4)),
                          np.ones(2), 1.0, 1.0, 1.0)
    with pytest.raises(CoordinationError):
        greedy_assignment(np.zeros((3, 2)), np.zeros(3), np.zeros((2, 3)), np.zeros((2, 3)),
                          np.ones(2), 1.0, 1.0, 1.0, own=2)


def test_team_path_costs_follow_walls_not_straight_lines():
    # A 6 m x 6 m room split by a wall with a gap at the top: a mate just left of the wall
    # is far by path from a cell just right of it.
    res = 0.1
    occ = np.zeros((60, 60), dtype=np.int8)
    occ[:50, 30] = 100
    meta = GridMeta(res, 0.0, 0.0)
    grid = build_cost_grid(occ, res, CostConfig(clearance_weight=0.0))
    rows, cols = np.array([10, 10]), np.array([25, 35])      # left and right of the wall
    costs = team_path_costs(grid, occ >= 65, meta.world_to_cell, [(2.0, 1.0), (99.0, 99.0)],
                            rows, cols, reach_m=0.0, escape_radius_m=0.5)
    assert costs.shape == (2, 2)
    assert costs[0, 0] < 1.0                 # 0.5 m by path
    assert costs[0, 1] > 8.0                 # around the wall's end at 5 m and back
    assert np.isinf(costs[1]).all()          # outside the grid: not an agent


def test_crowded_factor_scales_inside_any_region():
    pts = np.array([[0.0, 0.0], [4.0, 0.0], [10.0, 0.0]])
    f = crowded_factor(pts, np.array([[0.0, 0.0, 2.0], [10.0, 1.0, 2.0]]), 0.25)
    np.testing.assert_allclose(f, [0.25, 1.0, 0.25])
    np.testing.assert_allclose(crowded_factor(pts, np.zeros((0, 3)), 0.25), 1.0)


def test_left_claims_are_the_spots_a_team_mate_stood_at_and_left():
    at = (2.0, 3.0)
    claims = {"r2": at}
    # still heading there (a slide within goal_keep_radius is the same claim), or moved on
    # from afar (a better target, not a dead end): nothing left
    for mate in (Teammate("r2", (2.2, 3.1), (2.5, 3.0, 3.0), age=0.0),
                 Teammate("r2", (8.0, 3.0), (9.0, 3.0, 3.0), age=0.0)):
        left, _ = left_claims(claims, [mate], near=1.5)
        assert left == []
    # stood at it, then claimed a new goal far away, or announced no goal: left
    for mate in (Teammate("r2", (2.3, 3.2), (9.0, 3.0, 3.0), age=0.0),
                 Teammate("r2", (2.3, 3.2), None, age=0.0),
                 Teammate("r2", (2.3, 3.2), (2.3, 3.2, 0.0), age=0.0)):
        left, after = left_claims(claims, [mate], near=1.5)
        assert left == [at]
        # reported once: the claim remembered now is the new one (or none)
        assert left_claims(after, [mate], near=1.5)[0] == []
    # a victim claim is no frontier; a mate not heard from now keeps its last claim
    left, after = left_claims(claims, [Teammate("r2", (2.3, 3.2), (9.0, 3.0, 3.0), age=0.0,
                                                victim=True)], near=1.5)
    assert left == [at] and "r2" not in after
    assert left_claims(claims, [], near=1.5) == ([], claims)
    # the first claim seen is only remembered
    left, after = left_claims({}, [Teammate("r3", (0.0, 0.0), (1.0, 1.0, 3.0), age=0.0)], 1.5)
    assert left == [] and after == {"r3": (1.0, 1.0)}


def test_wake_coverage_falls_off_linearly_with_the_distance_to_a_team_mates_path():
    wake = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]])
    pts = np.array([[1.0, 0.0], [1.0, 1.5], [2.0, -3.0], [5.0, 0.0], [-1.0, 0.0]])
    cov = wake_coverage(pts, wake, 3.0)
    assert np.allclose(cov, [1.0, 0.5, 0.0, 0.0, 2.0 / 3.0])
    assert not wake_coverage(pts, wake, 0.0).any()           # off
    assert not wake_coverage(pts, np.zeros((0, 2)), 3.0).any()   # no wake yet
    with pytest.raises(CoordinationError):
        wake_coverage(pts, np.array([[np.nan, 0.0]]), 3.0)


def test_segment_points_fill_a_short_segment_and_only_mark_the_end_of_a_long_one():
    assert segment_points(None, (1.0, 2.0), 3.0) == [(1.0, 2.0)]
    assert segment_points((1.0, 2.0), (1.02, 2.0), 3.0) == []     # did not move
    pts = segment_points((0.0, 0.0), (2.0, 0.0), 3.0)
    assert np.allclose(pts, [(0.5, 0.0), (1.0, 0.0), (1.5, 0.0), (2.0, 0.0)])
    assert segment_points((0.0, 0.0), (8.0, 0.0), 3.0) == [(8.0, 0.0)]   # a gap
