"""Utility of frontier candidates, U = U_I - U_C (dissertation eq. 4.8), with team reduction.

U_I is the expected information gain (eq. 4.9, bits), U_C the cost of getting there (eq. 4.11
Manhattan metres, or wavefront metres). The two are in different units, so each gets a weight
(bits per bit, bits per metre); with both weights 1 it is the dissertation's plain difference.

Multi-robot coordination (end of 4.1.2: "Multiple area coverage is handled by reducing utility
of target locations whenever they are expected to be covered by another robot"): following
Burgard et al. (2005), a candidate's information gain is scaled down by the chance that a team
mate heading for its announced goal covers it -- here 1 at the goal, falling linearly to 0 at
the radius the team mate announced, times a reduction strength.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


class UtilityError(ValueError):
    """Bad weights or array shapes for the utility computation."""


@dataclass(frozen=True)
class UtilityWeights:
    """Attributes:
        info_weight: multiplies U_I (dimensionless, >= 0).
        cost_weight: multiplies U_C (bits per metre, >= 0).
        team_reduction: 0..1, share of U_I removed at another robot's goal.
    """

    info_weight: float = 1.0
    cost_weight: float = 10.0
    team_reduction: float = 0.9

    def __post_init__(self) -> None:
        for name in ("info_weight", "cost_weight"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise UtilityError(f"{name} must be finite and >= 0, got {v}")
        if not 0.0 <= self.team_reduction <= 1.0:
            raise UtilityError(f"team_reduction must be in [0, 1], got {self.team_reduction}")


def team_coverage(points_xy: np.ndarray, team_goals: np.ndarray) -> np.ndarray:
    """Expected share (0..1) of each candidate covered by team mates.

    Args:
        points_xy: (N, 2) candidate positions (m).
        team_goals: (M, 3) rows (x, y, radius) of other robots' goals in the same frame (m).

    Returns:
        (N,) max over team mates of max(0, 1 - d / radius).
    """
    points_xy = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    goals = np.asarray(team_goals, dtype=float).reshape(-1, 3)
    goals = goals[np.all(np.isfinite(goals), axis=1) & (goals[:, 2] > 0)]
    if goals.shape[0] == 0 or points_xy.shape[0] == 0:
        return np.zeros(points_xy.shape[0])
    d = np.hypot(points_xy[:, None, 0] - goals[None, :, 0],
                 points_xy[:, None, 1] - goals[None, :, 1])
    return np.clip(1.0 - d / goals[None, :, 2], 0.0, 1.0).max(axis=1)


def team_partition(points_xy: np.ndarray, own_xy: np.ndarray, team_goals: np.ndarray
                   ) -> np.ndarray:
    """1 for candidates nearer (straight line) to a team mate's announced goal than to this
    robot, else 0: the Voronoi split of the frontiers among the team (each robot keeps the
    frontiers on its side, as in Voronoi-based multi-robot exploration), used as a coverage
    share next to `team_coverage`.

    Args:
        points_xy: (N, 2) candidate positions (m).
        own_xy: (2,) this robot's position (m).
        team_goals: (M, 3) rows (x, y, radius) of other robots' goals (m).
    """
    points_xy = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    goals = np.asarray(team_goals, dtype=float).reshape(-1, 3)
    # radius 0: a position announced without a goal, no claim to split by
    goals = goals[np.all(np.isfinite(goals), axis=1) & (goals[:, 2] > 0)]
    if goals.shape[0] == 0 or points_xy.shape[0] == 0:
        return np.zeros(points_xy.shape[0])
    own = np.hypot(points_xy[:, 0] - float(own_xy[0]), points_xy[:, 1] - float(own_xy[1]))
    other = np.hypot(points_xy[:, None, 0] - goals[None, :, 0],
                     points_xy[:, None, 1] - goals[None, :, 1]).min(axis=1)
    return (other < own).astype(float)


def utility(gain: np.ndarray, cost: np.ndarray, weights: UtilityWeights,
            coverage: np.ndarray | None = None) -> np.ndarray:
    """U = w_I * U_I * (1 - reduction * coverage) - w_C * U_C  (eq. 4.8, bits).

    Args:
        gain: U_I per candidate (bits).
        cost: U_C per candidate (m); inf for unreachable gives -inf utility.
        weights: the weights.
        coverage: optional team coverage per candidate (0..1), see `team_coverage`.
    """
    gain = np.asarray(gain, dtype=float)
    cost = np.asarray(cost, dtype=float)
    if gain.shape != cost.shape:
        raise UtilityError(f"gain {gain.shape} and cost {cost.shape} differ in shape")
    if coverage is not None:
        coverage = np.asarray(coverage, dtype=float)
        if coverage.shape != gain.shape:
            raise UtilityError(f"coverage {coverage.shape} differs from gain {gain.shape}")
        gain = gain * (1.0 - weights.team_reduction * coverage)
    return weights.info_weight * gain - weights.cost_weight * cost
