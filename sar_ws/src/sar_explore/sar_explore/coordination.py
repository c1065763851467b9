"""Team coordination: which frontiers a robot leaves to its team mates.

Two modes (explorer parameter ``coordination``):

* ``"utility_reduction"`` -- the dissertation's rule (end of 4.1.2): a candidate's information
  gain is reduced where a team mate's announced goal is expected to cover it
  (`utility.team_coverage`, plus the straight-line Voronoi share `utility.team_partition`).
  Kept so the dissertation's figures can be reproduced.
* ``"assignment"`` -- a real division of the work: the greedy assignment of Burgard et al.
  (2005, "Coordinated multi-robot exploration", IEEE T-RO 21(3), Table I) over *path* costs.
  Every robot runs the same assignment for the whole team it knows of, on its own decision map,
  and takes its own part: repeatedly the (robot, frontier) pair of highest utility
  U = w_I U_I (1 - r P) - w_C U_C (eq. 4.8) is fixed, and the gain of the cells around the
  fixed frontier is reduced for everyone after it (P, linear to 0 at the announced radius). A
  team mate's U_C is its path cost from its announced goal (where it explores on from), or
  from its announced position while it has none -- one wavefront per team mate on the
  decision map, `team_path_costs` -- and its current goal keeps the same switch margin the
  explorer gives its own goal, so the assignment predicts what the mate will do rather than
  reassigning it. The candidates the team mates fixed before this robot's turn come out as a
  coverage share per candidate, which the explorer's selection applies as in eq. 4.8, together
  with the announced goals themselves (taken, whatever the assignment predicts) and the
  path-distance partition: a frontier a team mate is nearer to by path than this robot counts
  as covered to ``partition_share`` (the Voronoi split of ``team_partition``, by travel cost
  instead of straight line).

  Team mates out of contact (last heard longer ago than ``contact_age``) are not agents of the
  assignment; their last known claims still cover the candidates around them, weighted by
  `claim_weight` (1 when fresh, falling linearly to 0 at ``claim_memory``), so a robot that
  lost its link does not at once go where its mate said it would go.

With ``mate_wake_radius`` > 0 (either mode) the ground a team mate has driven through is
covered by it too (`wake_coverage`): rubble leaves small unknown pockets all along a robot's
path, and without this rule the frontiers of those pockets draw its team mates after it
(issue 17, `docs/results/bench_team/team_spread/`).

Regions team mates' percolators found crowded (eq. 4.12) travel with the team goals and scale
the gain inside them like the robot's own crowded regions (`crowded_factor`).

Pure functions over arrays, no state: the explorer owns the inputs and the cost grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from sar_explore.path_cost import CostGrid, PathCostError, near_cost, wavefront

COORDINATION_MODES = ("assignment", "utility_reduction")
# nearest_frontier under "assignment": a candidate a team mate takes counts as this much
# farther (m), so every unclaimed frontier comes before any claimed one (the nearest-frontier
# rule of Yamauchi's multi-robot frontier exploration with claims), whatever the world's size.
NEAREST_CLAIM_COST = 1.0e4


class CoordinationError(ValueError):
    """Bad input to a coordination function (shapes, non-finite values)."""


@dataclass(frozen=True)
class Teammate:
    """What this robot knows of one team mate, in this robot's map frame.

    Attributes:
        robot_id: the team mate.
        position: (x, y) where it was when it last announced (m), or None.
        goal: (x, y, radius) of its announced goal (m); None or radius 0 = no claim.
        age: seconds since that announcement (>= 0).
        victim: the goal is a victim it has in sight.
    """

    robot_id: str
    position: tuple[float, float] | None
    goal: tuple[float, float, float] | None
    age: float
    victim: bool = False


def claim_weight(age: float | np.ndarray, contact_age: float, claim_memory: float
                 ) -> np.ndarray:
    """Weight (0..1) of a claim announced `age` seconds ago: 1 up to `contact_age`, falling
    linearly to 0 at `claim_memory` (a mate out of contact may have moved on; its claim is
    honoured less the older it is, not dropped at once)."""
    age = np.asarray(age, dtype=float)
    if claim_memory <= contact_age:
        return (age <= contact_age).astype(float)
    return np.clip((claim_memory - age) / (claim_memory - contact_age), 0.0, 1.0)


def disc_coverage(points_xy: np.ndarray, centre: tuple[float, float], radius: float
                  ) -> np.ndarray:
    """max(0, 1 - d / radius) per point: the share a robot heading for `centre` is expected
    to cover (the falloff of `utility.team_coverage`)."""
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    if not (radius > 0):
        return np.zeros(len(pts))
    d = np.hypot(pts[:, 0] - centre[0], pts[:, 1] - centre[1])
    return np.clip(1.0 - d / radius, 0.0, 1.0)


def stale_claim_coverage(points_xy: np.ndarray, mates: list[Teammate], contact_age: float,
                         claim_memory: float) -> np.ndarray:
    """Coverage (0..1) per point from the claims of team mates out of contact (age >
    contact_age), each weighted by `claim_weight`."""
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    cov = np.zeros(len(pts))
    for m in mates:
        if m.age <= contact_age or m.goal is None or not m.goal[2] > 0:
            continue
        w = float(claim_weight(m.age, contact_age, claim_memory))
        if w > 0:
            cov = np.maximum(cov, w * disc_coverage(pts, m.goal[:2], m.goal[2]))
    return cov


def segment_points(prev: tuple[float, float] | None, xy: tuple[float, float],
                   max_gap: float, step: float = 0.5) -> list[tuple[float, float]]:
    """Where a team mate was between two announced positions: the points every `step` along
    the segment from `prev` (excluded) to `xy` (included) when it is at most `max_gap` long,
    else `xy` alone (a gap: where it drove in between is not known); none when it moved less
    than 5 cm."""
    x, y = float(xy[0]), float(xy[1])
    if prev is None:
        return [(x, y)]
    d = float(np.hypot(x - prev[0], y - prev[1]))
    if d < 0.05:
        return []
    out: list[tuple[float, float]] = []
    if d <= max_gap:
        n = int(np.ceil(d / step))
        out = [(prev[0] + (x - prev[0]) * k / n, prev[1] + (y - prev[1]) * k / n)
               for k in range(1, n)]
    out.append((x, y))
    return out


def wake_coverage(points_xy: np.ndarray, wake_xy: np.ndarray, radius: float) -> np.ndarray:
    """Coverage (0..1) per point by the ground team mates have driven through: 1 - d / radius
    with d the distance to the nearest point of their wakes, (K, 2) positions (the falloff of
    `disc_coverage`, around a path instead of a goal)."""
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    wake = np.asarray(wake_xy, dtype=float).reshape(-1, 2)
    if not (radius > 0) or len(wake) == 0 or len(pts) == 0:
        return np.zeros(len(pts))
    if not (np.all(np.isfinite(pts)) and np.all(np.isfinite(wake))):
        raise CoordinationError("points and wake must be finite")
    d, _ = cKDTree(wake).query(pts, k=1)
    return np.clip(1.0 - d / radius, 0.0, 1.0)


def team_path_costs(grid: CostGrid, occupied: np.ndarray, cell_of, positions: list,
                    rows: np.ndarray, cols: np.ndarray, reach_m: float,
                    escape_radius_m: float) -> np.ndarray:
    """Path cost (m) from each team mate's position to each candidate cell: one wavefront
    per team mate over the decision map's cost grid (not one search per frontier), read out
    with the same reach rule as the robot's own cost (`path_cost.near_cost`).

    Args:
        grid: the decision map's cost grid.
        occupied: bool mask of occupied cells (the wavefront's sight test).
        cell_of: (x, y) -> (row, col) on that grid (`GridMeta.world_to_cell`).
        positions: (x, y) per team mate (m, this robot's map frame).
        rows, cols: the candidate cells.
        reach_m: a cell counts as reached from this close (the explorer's frontier_reach).
        escape_radius_m: start-cell escape radius of the wavefront.

    Returns:
        (len(positions), N) costs; a row is inf where that team mate cannot be placed on the
        grid (outside it, or enclosed on this robot's map).
    """
    rows = np.asarray(rows, dtype=np.int64)
    cols = np.asarray(cols, dtype=np.int64)
    out = np.full((len(positions), rows.size), np.inf)
    h, w = grid.shape
    for i, (x, y) in enumerate(positions):
        r, c = cell_of(float(x), float(y))
        r, c = int(r), int(c)
        if not (0 <= r < h and 0 <= c < w):
            continue
        try:
            fld = wavefront(grid, (r, c), escape_radius_m=escape_radius_m, occupied=occupied)
        except PathCostError:
            continue
        out[i] = near_cost(fld, reach_m, grid.resolution)[rows, cols]
    return out


def greedy_assignment(points_xy: np.ndarray, gain: np.ndarray, costs: np.ndarray,
                      bonus: np.ndarray, radii: np.ndarray, info_weight: float,
                      cost_weight: float, reduction: float,
                      pre_coverage: np.ndarray | None = None, own: int = 0
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Burgard et al. (2005) greedy assignment of frontier cells to robots.

    Args:
        points_xy: (N, 2) candidate cells (m).
        gain: (N,) U_I per candidate (bits).
        costs: (A, N) U_C of each agent to each candidate (m; inf = unreachable).
        bonus: (A, N) bits added to an agent's utility (its current goal's switch margin).
        radii: (A,) radius each agent is expected to cover around its target (m).
        info_weight, cost_weight, reduction: eq. 4.8's weights and the reduction r (0..1).
        pre_coverage: (N,) coverage already claimed (team mates out of contact), or None.
        own: index of this robot among the agents.

    Returns:
        coverage: (N,) 0..1, what the agents fixed before `own` cover (with pre_coverage);
        target: (A,) candidate index fixed per agent, -1 for agents not fixed (the loop stops
        at `own`, and agents that reach no candidate are never fixed).
    """
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    gain = np.asarray(gain, dtype=float).reshape(-1)
    costs = np.asarray(costs, dtype=float)
    bonus = np.asarray(bonus, dtype=float)
    radii = np.asarray(radii, dtype=float).reshape(-1)
    n = len(pts)
    if gain.shape != (n,) or costs.ndim != 2 or costs.shape[1] != n or \
            bonus.shape != costs.shape or radii.shape != (costs.shape[0],):
        raise CoordinationError(f"shapes: points {pts.shape}, gain {gain.shape}, costs "
                                f"{costs.shape}, bonus {bonus.shape}, radii {radii.shape}")
    if not 0 <= own < costs.shape[0]:
        raise CoordinationError(f"own agent {own} outside 0..{costs.shape[0] - 1}")
    cov = np.zeros(n) if pre_coverage is None else \
        np.clip(np.asarray(pre_coverage, dtype=float).reshape(n), 0.0, 1.0)
    target = np.full(costs.shape[0], -1, dtype=np.int64)
    if n == 0:
        return cov, target
    open_ = np.isfinite(costs).any(axis=1)
    open_[own] = True
    while open_[own]:
        idx = np.flatnonzero(open_)
        u = info_weight * gain * (1.0 - reduction * cov)
        score = u[None, :] - cost_weight * costs[idx] + bonus[idx]
        score[~np.isfinite(costs[idx])] = -np.inf
        flat = int(np.argmax(score))   # first maximum: ties by agent order, then cell order
        k, f = idx[flat // n], flat % n
        if not np.isfinite(score.flat[flat]):
            break
        target[k] = f
        open_[k] = False
        if k == own:
            break
        cov = np.maximum(cov, disc_coverage(pts, pts[f], radii[k]))
    return cov, target


def left_claims(claims: dict[str, tuple[float, float]], mates: list[Teammate],
                near: float) -> tuple[list[tuple[float, float]], dict[str, tuple[float, float]]]:
    """Spots team mates stood at and left (explorer parameter ``share_dead_ends``).

    A team mate's claim that moves on -- its goal now farther than `near` from the claim
    remembered in `claims`, or no goal -- while its announced position is within `near` of the
    old claim: the mate got there, or as close as it could, and chose anew. A frontier still
    there is one it could not resolve from there (a robot blacklists the spot it reached for
    the same reason). Victim claims are not frontiers and are left out.

    Args:
        claims: robot id -> (x, y) of its last claim seen (this robot's map frame).
        mates: the team as now known (`Teammate`, same frame).
        near: how close counts as "at" the claim (m; the explorer's goal_keep_radius).

    Returns:
        the spots left, and the claims to remember for the next call (mates not in `mates`
        keep their entry: an announcement that expired is still the last claim seen).
    """
    left: list[tuple[float, float]] = []
    out = dict(claims)
    for m in mates:
        goal = m.goal[:2] if m.goal is not None and m.goal[2] > 0 and not m.victim else None
        old = out.get(m.robot_id)
        if old is not None and m.position is not None:
            moved = goal is None or np.hypot(goal[0] - old[0], goal[1] - old[1]) > near
            there = np.hypot(m.position[0] - old[0], m.position[1] - old[1]) <= near
            if moved and there:
                left.append((float(old[0]), float(old[1])))
                out.pop(m.robot_id)
        if goal is not None:
            out[m.robot_id] = (float(goal[0]), float(goal[1]))
    return left, out


def crowded_factor(points_xy: np.ndarray, regions: np.ndarray, factor: float) -> np.ndarray:
    """Gain multiplier per point: `factor` inside any crowded region, (R, 3) rows
    (x, y, radius), else 1."""
    pts = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    reg = np.asarray(regions, dtype=float).reshape(-1, 3)
    if len(reg) == 0 or len(pts) == 0:
        return np.ones(len(pts))
    d = np.hypot(pts[:, None, 0] - reg[None, :, 0], pts[:, None, 1] - reg[None, :, 1])
    inside = (d < reg[None, :, 2]).any(axis=1)
    return np.where(inside, float(factor), 1.0)
