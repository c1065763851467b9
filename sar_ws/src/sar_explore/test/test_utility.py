"""Utility (eq. 4.8) with the team's coverage of candidates: around announced goals and the
Voronoi split of the frontiers among the team."""

import numpy as np
import pytest

from sar_explore.utility import (
    UtilityError,
    UtilityWeights,
    team_coverage,
    team_partition,
    utility,
)


def test_team_coverage_falls_linearly_to_the_announced_radius():
    pts = np.array([[0.0, 0.0], [1.5, 0.0], [3.0, 0.0], [9.0, 9.0]])
    cov = team_coverage(pts, np.array([[0.0, 0.0, 3.0]]))
    np.testing.assert_allclose(cov, [1.0, 0.5, 0.0, 0.0])
    assert team_coverage(pts, np.zeros((0, 3))).tolist() == [0.0] * 4


def test_team_partition_gives_each_robot_its_side():
    pts = np.array([[1.0, 0.0], [4.0, 0.0], [6.0, 0.0], [9.0, 0.0]])
    # this robot at x = 0, a team mate's goal at x = 10: the split is at x = 5
    assert team_partition(pts, np.array([0.0, 0.0]),
                          np.array([[10.0, 0.0, 3.0]])).tolist() == [0.0, 0.0, 1.0, 1.0]
    assert team_partition(pts, np.array([0.0, 0.0]), np.zeros((0, 3))).tolist() == [0.0] * 4
    assert team_partition(pts, np.array([0.0, 0.0]),
                          np.array([[np.nan, 0.0, 3.0]])).tolist() == [0.0] * 4
    # a position announced without a goal (radius 0) claims no side
    assert team_partition(pts, np.array([0.0, 0.0]),
                          np.array([[10.0, 0.0, 0.0]])).tolist() == [0.0] * 4


def test_utility_reduces_covered_gain_and_checks_shapes():
    w = UtilityWeights(info_weight=1.0, cost_weight=10.0, team_reduction=0.9)
    u = utility(np.array([100.0, 100.0]), np.array([1.0, 1.0]), w, np.array([0.0, 1.0]))
    np.testing.assert_allclose(u, [90.0, 0.0], atol=1e-9)
    with pytest.raises(UtilityError):
        utility(np.zeros(2), np.zeros(3), w)
    with pytest.raises(UtilityError):
        UtilityWeights(team_reduction=1.5)
