"""Choosing the next frontier goal (dissertation 4.1.2, fig. 4.7 steps 1-3): frontier
candidates with their path cost and information gain, the team's coverage of them, the score
by strategy (U = U_I - U_C of eq. 4.8, U_I alone while leaving, or the nearest frontier), the
progress watchdog on the current goal and the rule that keeps a goal that is not clearly
worse. `GoalSelection` is a part of `explorer.Explorer` and works on its state."""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from sar_common.grid import GridMeta
from sar_explore.coordination import (
    NEAREST_CLAIM_COST,
    crowded_factor,
    disc_coverage,
    greedy_assignment,
    stale_claim_coverage,
    team_path_costs,
    wake_coverage,
)
from sar_explore.frontiers import Frontier, frontier_cells, frontier_mask, group_frontiers
from sar_explore.information_gain import (
    information_gain_map,
    observable_unknown,
    opening_area,
)
from sar_explore.map_overlay import overlay_maps
from sar_explore.path_cost import CostField, CostGrid, manhattan_cost, near_cost
from sar_explore.percolation_cluster import (
    cluster_probability,
    cluster_weight_factor,
    local_free_density,
)
from sar_explore.planner import cells_to_points, plan_on_field
from sar_explore.search_coverage import search_view
from sar_explore.utility import team_coverage, team_partition, utility

# Fallback levels of a goal (`GoalMemory.narrow_mode`): found on the normal grid, on the
# narrow grid (no inflation margin) or on the tight grid (footprint half a cell smaller).
NARROW, TIGHT = 1, 2


@dataclass(frozen=True)
class Candidates:
    """Reachable, not blacklisted frontier cells: grid rows/cols, map-frame xy (N, 2), path
    cost U_C, gain U_I and the team's coverage of each (None without live team goals)."""

    rows: np.ndarray
    cols: np.ndarray
    cost: np.ndarray
    gain: np.ndarray
    xy: np.ndarray
    coverage: np.ndarray | None


def through_narrow(grid: CostGrid, cells: np.ndarray) -> bool:
    """Whether the cell path (pruned waypoints, (K, 2) rows/cols) crosses a narrow cell of
    `grid` (clearance between the bare radius and radius + margin), sampled every half cell
    along its segments."""
    if grid.narrow is None or len(cells) == 0:
        return False
    c = np.asarray(cells, dtype=float)
    if len(c) == 1:
        pts = c
    else:
        seg = np.diff(c, axis=0)
        n = np.maximum(1, np.ceil(2 * np.abs(seg).max(axis=1)).astype(int))
        pts = np.vstack([c[i] + seg[i] * np.linspace(0.0, 1.0, n[i] + 1)[:, None]
                         for i in range(len(seg))])
    r = np.clip(np.rint(pts[:, 0]).astype(int), 0, grid.narrow.shape[0] - 1)
    k = np.clip(np.rint(pts[:, 1]).astype(int), 0, grid.narrow.shape[1] - 1)
    return bool(grid.narrow[r, k].any())


class GoalSelection:
    """The goal-selection part of `explorer.Explorer` (its cfg, goal memory, leave policy,
    team goals, search coverage and follower)."""

    def _goal_grids(self, occ: np.ndarray, meta: GridMeta) -> tuple[np.ndarray, np.ndarray]:
        """The grid frontiers are found on and the U_I map (bits per cell, eq. 4.9): without
        search coverage `occ` and its entropy sums; with it, `occ` with the own map's free
        cells the victim sensor has not covered marked unknown, and U_I plus search_weight
        bits per such cell in R."""
        k = int(round(self.cfg.region_radius / meta.resolution))
        # observable_gain: unknown cells behind mapped obstacles (block interiors, the far
        # side of the outer wall) count no bits -- near a wall they are a third of R and
        # drew robots back to it all mission (issue 17, fig5_9_worlds seed 10)
        seen = observable_unknown(occ, 2 * k, self.cfg.free_below) \
            if self.cfg.observable_gain else None
        gain = information_gain_map(occ, k, seen)
        if self.cfg.pocket_gain:
            gain = np.minimum(gain, opening_area(occ, seen))
        goal_occ = self._search_grid(occ, meta)
        if goal_occ is not occ:
            unsearched = ((goal_occ < 0) & (occ >= 0)).astype(np.float32)
            side = 2 * k + 1
            gain = gain + self.cfg.search_weight * cv2.boxFilter(
                unsearched, cv2.CV_32F, (side, side), normalize=False,
                borderType=cv2.BORDER_CONSTANT)
        return goal_occ, gain

    def _search_grid(self, occ: np.ndarray, meta: GridMeta) -> np.ndarray:
        """`occ` with the own map's free cells that the victim sensor has not covered marked
        unknown (`search_coverage.search_view`); `occ` itself when there is nothing to mark."""
        if self._search is None or self._own is None:
            return occ
        covered = self._search.mask_for(meta, occ.shape)
        if covered is None:
            return occ
        own_occ, own_meta = self._own
        if self.cfg.search_team_map:
            return search_view(occ, covered, occ >= 0, self.cfg.free_below)
        if own_occ.shape == occ.shape and own_meta == meta:
            own_known = own_occ >= 0
        else:
            placed = overlay_maps(np.full(occ.shape, -1, dtype=np.int8), meta, own_occ,
                                  own_meta)
            if placed is None:
                return occ
            own_known = placed >= 0
        return search_view(occ, covered, own_known, self.cfg.free_below)

    def _candidates(self, t: float, pose: np.ndarray, occ: np.ndarray, meta: GridMeta,
                    reach_cost: np.ndarray, fld: CostField, goal_occ: np.ndarray,
                    gain_map: np.ndarray) -> Candidates | None:
        """Frontier candidates of `occ` and of `goal_occ` (the map as far as searched), with
        cost from `reach_cost`/`fld` (planned on `occ`) and gain from `gain_map`."""
        cfg = self.cfg
        # Laser frontiers of the map, and with search coverage also the edges of what the
        # victim sensor has covered (frontiers of goal_occ).
        mask = frontier_mask(occ, cfg.free_below, cfg.occupied_from)
        if goal_occ is not occ:
            mask |= frontier_mask(goal_occ, cfg.free_below, cfg.occupied_from)
        groups: list[Frontier] = group_frontiers(mask, meta.resolution, cfg.frontier_extent)
        self._frontier_count = len(groups)
        self._frontier_pts = tuple(cells_to_points(np.stack([g.rows, g.cols], axis=1), meta)
                                   for g in groups)
        rows, cols, _ = frontier_cells(groups)
        if rows.size == 0:
            return None
        cost = reach_cost[rows, cols]
        ok = np.isfinite(cost)
        rows, cols, cost = rows[ok], cols[ok], cost[ok]
        if rows.size == 0:
            return None
        x, y = meta.cell_to_world(rows, cols)
        xy = np.stack([np.asarray(x, dtype=float), np.asarray(y, dtype=float)], axis=1)
        keep = ~self.memory.blacklisted(xy, t)
        if not keep.any():
            return None
        rows, cols, cost, xy = rows[keep], cols[keep], cost[keep], xy[keep]
        gain = gain_map[rows, cols].astype(float)
        if cfg.use_cluster_estimate:
            kc = max(1, int(round(cfg.cluster_radius / meta.resolution)))
            dens = local_free_density(occ, kc, cfg.free_below, cfg.occupied_from)[rows, cols]
            pc = self.percolator.cfg.effective_threshold
            gain = gain * cluster_weight_factor(cluster_probability(dens, pc),
                                                cfg.cluster_weight)
        if cfg.strategy == "percolator":
            factor = self.leave.gain_factor(xy) if self.leave.crowded else None
            if cfg.share_crowded and len(self._mate_crowded):
                mates = crowded_factor(xy, self._mate_crowded, cfg.crowded_gain_factor)
                factor = mates if factor is None else np.minimum(factor, mates)
            if factor is not None:
                gain = gain * factor
        if cfg.cost_model == "manhattan":
            cost = manhattan_cost(fld.start, rows, cols, meta.resolution)
        coverage = None
        if cfg.coordination == "utility_reduction" and \
                t - self._team_t <= cfg.team_goal_timeout and len(self._team_goals):
            coverage = team_coverage(xy, self._team_goals)
            if cfg.team_partition and cfg.partition_by == "goal":
                coverage = np.maximum(coverage, cfg.partition_share *
                                      team_partition(xy, pose[:2], self._team_goals))
        return Candidates(rows, cols, cost, gain, xy, coverage)

    def _path_costs_from(self, origins: list, occ: np.ndarray, meta: GridMeta,
                         grid: CostGrid, cand: Candidates) -> np.ndarray:
        """U_C from each origin (x, y) to each candidate, (len(origins), N): one wavefront per
        origin (eq. 4.11's Manhattan distance with cost_model "manhattan")."""
        cfg = self.cfg
        if cfg.cost_model != "manhattan":
            return team_path_costs(grid, occ >= cfg.occupied_from, meta.world_to_cell,
                                   origins, cand.rows, cand.cols, cfg.frontier_reach,
                                   cfg.cost.lethal_radius + 0.3)
        costs = np.full((len(origins), len(cand.rows)), np.inf)
        for i, (x, y) in enumerate(origins):
            r, c = meta.world_to_cell(x, y)
            if 0 <= int(r) < occ.shape[0] and 0 <= int(c) < occ.shape[1]:
                costs[i] = manhattan_cost((int(r), int(c)), cand.rows, cand.cols,
                                          meta.resolution)
        return costs

    def _position_partition(self, occ: np.ndarray, meta: GridMeta, grid: CostGrid,
                            cand: Candidates) -> np.ndarray | None:
        """1 for candidates a team mate in contact is nearer to by path cost from where it
        announced it is than this robot, else 0 (the Voronoi split of the frontiers among the
        team by travel cost); None with no such team mate."""
        cfg = self.cfg
        origins = [m.position for m in self._mates
                   if m.position is not None and m.age <= cfg.contact_age]
        if not origins:
            return None
        costs = self._path_costs_from(origins, occ, meta, grid, cand)
        return (costs < cand.cost[None, :]).any(axis=0).astype(float)

    def _assigned_coverage(self, occ: np.ndarray, meta: GridMeta, grid: CostGrid,
                           cand: Candidates
                           ) -> np.ndarray | None:
        """Coordination "assignment": the share of each candidate the team mates take
        (`coordination.greedy_assignment` over path costs, the team ordered by robot id),
        with the age-weighted claims of team mates out of contact; None with no team mate."""
        cfg = self.cfg
        mates = self._mates
        if not mates:
            return None
        pre = stale_claim_coverage(cand.xy, mates, cfg.contact_age, cfg.claim_memory)
        agents = [m for m in mates if m.age <= cfg.contact_age and m.position is not None]
        if not agents:
            return pre
        # A team mate heading for a goal explores on from there: its path costs are measured
        # from its goal (from its position when it has none, or its goal cannot be placed).
        origins = [m.goal[:2] if m.goal is not None and m.goal[2] > 0 else m.position
                   for m in agents]
        costs = self._path_costs_from(origins, occ, meta, grid, cand)
        lost = [i for i, m in enumerate(agents)
                if not np.isfinite(costs[i]).any() and origins[i] is not m.position]
        if lost:
            costs[lost] = self._path_costs_from([agents[i].position for i in lost], occ, meta,
                                                grid, cand)
        # What team mates in contact announced they are heading for is taken, whatever the
        # assignment predicts for them.
        for m in agents:
            if m.goal is not None and m.goal[2] > 0:
                pre = np.maximum(pre, disc_coverage(cand.xy, m.goal[:2], m.goal[2]))
        # The path-distance partition: a frontier a team mate is nearer to by path than this
        # robot is on its side (Voronoi split of the frontiers by travel cost, not by
        # straight line), covered to partition_share.
        if cfg.partition_share > 0:
            theirs = (costs < cand.cost[None, :]).any(axis=0)
            pre = np.maximum(pre, cfg.partition_share * theirs)
        nearest = cfg.strategy == "nearest_frontier"
        margin = 0.0 if nearest else cfg.switch_margin
        own_anchor = self.memory.anchor or self.memory.goal
        goals = [own_anchor] + [m.goal[:2] if m.goal is not None and m.goal[2] > 0 else None
                                for m in agents]
        bonus = np.zeros((len(goals), len(cand.rows)))
        for i, g in enumerate(goals):
            if g is not None and margin > 0:
                near = np.hypot(cand.xy[:, 0] - g[0], cand.xy[:, 1] - g[1]) \
                    <= cfg.goal_keep_radius
                bonus[i, near] = margin
        all_costs = np.vstack([cand.cost[None, :], costs])
        radii = np.array([cfg.team_goal_radius] + [
            m.goal[2] if m.goal is not None and m.goal[2] > 0 else cfg.team_goal_radius
            for m in agents])
        order = np.argsort([self._own_id] + [m.robot_id for m in agents], kind="stable")
        if nearest:   # unclaimed frontiers first, then the nearest
            gain, wi, wc = np.full(len(cand.rows), NEAREST_CLAIM_COST), 1.0, 1.0
        else:
            gain, wi, wc = cand.gain, cfg.weights.info_weight, cfg.weights.cost_weight
        cov, _ = greedy_assignment(cand.xy, gain, all_costs[order], bonus[order], radii[order],
                                   wi, wc, cfg.weights.team_reduction, pre,
                                   own=int(np.flatnonzero(order == 0)[0]))
        return cov

    def _select_goal(self, t: float, pose: np.ndarray, occ: np.ndarray, meta: GridMeta,
                     grid: CostGrid, fld: CostField) -> None:
        cfg = self.cfg
        mem = self.memory
        narrow_mode = int(mem.narrow_mode) if mem.goal is not None else 0
        if narrow_mode:
            # The current goal was found on a fallback grid: judge it there.
            narrow = self._narrow_field(occ, meta, pose, tight=narrow_mode == TIGHT)
            if narrow is not None:
                grid, fld = narrow
        reach_cost = near_cost(fld, cfg.frontier_reach, meta.resolution)
        goal_occ, gain_map = self._goal_grids(occ, meta)
        # Progress watchdog on the current goal.
        if mem.goal is not None:
            gr, gc = meta.world_to_cell(*mem.goal)
            gr, gc = int(gr), int(gc)
            inside = 0 <= gr < occ.shape[0] and 0 <= gc < occ.shape[1]
            cost_now = reach_cost[gr, gc] if inside else np.inf
            stalled = mem.no_progress(cost_now, t, cfg.progress_min, cfg.progress_timeout)
            if stalled or mem.recoveries >= cfg.max_recoveries:
                if stalled and len(mem.region) > 1:
                    self.stats["region_timeouts"] += 1
                self._blacklist_goal(t, region=True)
        cand = self._candidates(t, pose, occ, meta, reach_cost, fld, goal_occ, gain_map)
        if cand is None and cfg.narrow_fallback and not narrow_mode:
            # Nothing reachable with the safety margin: try passages just wider than the
            # robot itself, through unknown cells at a cost, then (TIGHT) passages the map
            # shows up to a cell narrower than that, before declaring "explored".
            for level in (NARROW, TIGHT):
                narrow = self._narrow_field(occ, meta, pose, tight=level == TIGHT)
                if narrow is None:
                    continue
                grid_n, fld_n = narrow
                reach_n = near_cost(fld_n, cfg.frontier_reach, meta.resolution)
                cand = self._candidates(t, pose, occ, meta, reach_n, fld_n, goal_occ,
                                        gain_map)
                if cand is not None:
                    grid, fld, narrow_mode, reach_cost = grid_n, fld_n, level, reach_n
                    break
        if cand is None:
            self._clear_goal(t)
            return
        if cfg.coordination == "assignment":
            cand = replace(cand, coverage=self._assigned_coverage(occ, meta, grid, cand))
        elif cfg.team_partition and cfg.partition_by == "position" and cfg.partition_share > 0:
            theirs = self._position_partition(occ, meta, grid, cand)
            if theirs is not None:
                share = cfg.partition_share * theirs
                cand = replace(cand, coverage=share if cand.coverage is None
                               else np.maximum(cand.coverage, share))
        if cfg.mate_wake_radius > 0 and self._mate_wake:
            # ground a team mate drove through is its: the pockets rubble leaves along its
            # path are no reason for this robot to follow it
            wake = wake_coverage(cand.xy, np.asarray(self._mate_wake), cfg.mate_wake_radius)
            anchor = mem.anchor or mem.goal
            if anchor is not None:
                # ...but a target already chosen is not dropped because a wake grew past it
                # (the wakes grow every announcement; measured: goal switches nearly doubled,
                # 72 -> 133 targets in fig5_9_same_world seed 6): the map shows when it is seen
                wake[np.hypot(cand.xy[:, 0] - anchor[0], cand.xy[:, 1] - anchor[1])
                     <= cfg.goal_keep_radius] = 0.0
            cand = replace(cand, coverage=wake if cand.coverage is None
                           else np.maximum(cand.coverage, wake))
        gain_eff = cand.gain
        if cand.coverage is not None:
            gain_eff = gain_eff * (1.0 - cfg.weights.team_reduction * cand.coverage)
        if cfg.strategy == "nearest_frontier":
            score = -cand.cost
            if cfg.coordination == "assignment" and cand.coverage is not None:
                score = score - NEAREST_CLAIM_COST * cfg.weights.team_reduction * cand.coverage
        elif self.leave.leaving:
            score = (gain_eff.copy() if cfg.leave_score == "gain"
                     else utility(cand.gain, cand.cost, cfg.weights, cand.coverage))
            far = np.hypot(cand.xy[:, 0] - pose[0],
                           cand.xy[:, 1] - pose[1]) >= cfg.leave_min_distance
            if far.any():
                score[~far] = -np.inf
            if cfg.leave_own_side and cand.coverage is not None:
                ours = (cand.coverage <= 0.0) & np.isfinite(score)
                if ours.any():
                    score[~ours] = -np.inf
        else:
            score = utility(cand.gain, cand.cost, cfg.weights, cand.coverage)
        u_all = utility(cand.gain, cand.cost, cfg.weights, cand.coverage)
        best = int(np.argmax(score))  # first maximum: deterministic tie-break by cell order
        # Keep the current goal if it is still a live candidate and not clearly worse.
        kept = False
        if mem.goal is not None:
            # The frontier recedes as the robot approaches: its cells near the goal still
            # stand for the same target. "Near" is measured from where the target was first
            # chosen (the anchor), not from the last kept cell: otherwise each re-evaluation
            # may move the goal by up to goal_keep_radius and a chain of such steps walks it
            # across the map (measured: a 10 m world, the goal crept 5 m away from the
            # frontier beside the victim in 5 s).
            ax, ay = mem.anchor if mem.anchor is not None else mem.goal
            d = np.hypot(cand.xy[:, 0] - ax, cand.xy[:, 1] - ay)
            near = d <= cfg.goal_keep_radius
            gr, gc = meta.world_to_cell(*mem.goal)
            goal_gain = float(gain_map[int(gr), int(gc)]) \
                if (0 <= int(gr) < occ.shape[0] and 0 <= int(gc) < occ.shape[1]) else 0.0
            if near.any() and goal_gain >= cfg.min_goal_gain:
                cur = int(np.flatnonzero(near)[np.argmax(score[near])])
                margin = cfg.switch_margin if cfg.strategy != "nearest_frontier" else 1e-9
                if score[best] <= score[cur] + margin:
                    best, kept = cur, True
        goal_cell = (int(cand.rows[best]), int(cand.cols[best]))
        cells = plan_on_field(grid, fld, goal_cell, cfg.frontier_reach + meta.resolution)
        if cells is None:
            self.stats["blacklisted"] += 1
            mem.forbid(float(cand.xy[best, 0]), float(cand.xy[best, 1]), t)
            self._clear_goal(t)
            return
        xy = cand.xy[best]
        same = mem.goal is not None and np.hypot(xy[0] - mem.goal[0],
                                                 xy[1] - mem.goal[1]) < 1e-6
        self._set_goal((float(xy[0]), float(xy[1])), float(u_all[best]), t,
                       float(reach_cost[goal_cell]))
        if not kept or mem.anchor is None:
            mem.anchor = mem.goal
            self.stats["goal_switches"] += 1
        mem.narrow_mode = narrow_mode
        pts = cells_to_points(cells, meta)
        pts[0] = pose[:2]
        self.follower.set_path(pts, t, keep_progress=same,
                               squeeze=narrow_mode or through_narrow(grid, cells))
