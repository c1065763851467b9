"""The explorer's decision state machine (dissertation 4.1.2, fig. 4.7 flow chart).

Each control step takes the latest map (own SLAM map, or the merged map from the ground station
expressed in this robot's frame), the pose estimate and the latest clean scan, and returns a
velocity command plus a status. The steps of fig. 4.7:

1. frontier cells and their width filter (`frontiers`),
2. utility per frontier cell, U = U_I - U_C (eq. 4.8) with U_I from eqs. 4.9-4.10
   (`information_gain`) and U_C from a wavefront or eq. 4.11 (`path_cost`), reduced near team
   mates' announced goals (`utility`),
3. the percolator (eq. 4.12, `percolator`): while P_find is below the threshold the robot is
   "leaving" and picks frontiers by U_I alone, away from the crowded region,
4. path on the inflated grid (`planner`) and pure pursuit with a safety stop (`path_follower`).

Strategies: "percolator" (the dissertation's method, default), "nearest_frontier" (its
baseline: the closest reachable frontier) and "utility" (U without the percolator).

Goals that prove unreachable, or show no progress within a timeout, are blacklisted for a
while. A victim detection overrides exploration; a reached victim stops the robot for good.
With no reachable frontier left the state is "explored" and the robot stands still.

Deterministic: no clock and no randomness inside; time (s) is an argument. Settings, states
and the step's result types are in `explorer_config`.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np

from sar_common.grid import GridMeta
from sar_common.motion import wrap_angle
from sar_common.validation import CleanScan
from sar_explore.explorer_config import (  # re-exported: the explorer's public types
    COST_MODELS,
    EXPLORED,
    EXPLORING,
    IDLE,
    LEAVING,
    RECOVERING_STATE,
    STANDBY,
    STRATEGIES,
    TO_VICTIM,
    VICTIM_REACHED,
    Decision,
    ExplorerConfig,
    ExplorerError,
    ExplorerStatusData,
)
from sar_explore.frontiers import Frontier, frontier_cells, frontier_mask, group_frontiers
from sar_explore.information_gain import information_gain_map
from sar_explore.path_cost import (
    CostField,
    CostGrid,
    PathCostError,
    build_cost_grid,
    manhattan_cost,
    near_cost,
    wavefront,
)
from sar_explore.path_follower import (
    REACHED,
    RECOVERING,
    Command,
    PathFollower,
)
from sar_explore.percolation_cluster import (
    cluster_probability,
    cluster_weight_factor,
    local_free_density,
)
from sar_explore.percolator import Percolator
from sar_explore.planner import cells_to_points, plan_on_field
from sar_explore.search_coverage import SearchCoverage, search_view
from sar_explore.utility import team_coverage, team_partition, utility

__all__ = ["COST_MODELS", "EXPLORED", "EXPLORING", "IDLE", "LEAVING", "RECOVERING_STATE",
           "STANDBY", "STRATEGIES", "TO_VICTIM", "VICTIM_REACHED", "Decision", "Explorer",
           "ExplorerConfig", "ExplorerError", "ExplorerStatusData", "overlay_maps"]


def _check_grid(occ: np.ndarray, meta: GridMeta) -> np.ndarray:
    occ = np.asarray(occ)
    if occ.ndim != 2:
        raise ExplorerError(f"map must be 2-D, got shape {occ.shape}")
    if occ.size == 0:
        raise ExplorerError("map is empty (0 cells)")
    if not np.issubdtype(occ.dtype, np.integer):
        raise ExplorerError(f"map must hold integer occupancy, got {occ.dtype}")
    if not (np.isfinite(meta.resolution) and meta.resolution > 0):
        raise ExplorerError(f"map resolution must be > 0, got {meta.resolution}")
    return occ.astype(np.int8, copy=False)


def _through_narrow(grid: CostGrid, cells: np.ndarray) -> bool:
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


def overlay_maps(base: np.ndarray, base_meta: GridMeta, top: np.ndarray, top_meta: GridMeta
                 ) -> np.ndarray | None:
    """Paste the known cells of `top` over `base` where the two grids share resolution and
    orientation and are offset by whole cells; None if they are not aligned that way.

    Used to decide on the merged map while keeping the robot's own, freshest view of its
    surroundings authoritative.
    """
    if (abs(base_meta.resolution - top_meta.resolution) > 1e-9 or
            abs(base_meta.origin_yaw) > 1e-9 or abs(top_meta.origin_yaw) > 1e-9):
        return None
    res = base_meta.resolution
    dc = (top_meta.origin_x - base_meta.origin_x) / res
    dr = (top_meta.origin_y - base_meta.origin_y) / res
    if abs(dc - round(dc)) > 1e-3 or abs(dr - round(dr)) > 1e-3:
        return None
    dr, dc = int(round(dr)), int(round(dc))
    out = base.copy()
    h, w = base.shape
    th, tw = top.shape
    r0, c0 = max(0, dr), max(0, dc)
    r1, c1 = min(h, dr + th), min(w, dc + tw)
    if r0 >= r1 or c0 >= c1:
        return out
    sub = top[r0 - dr:r1 - dr, c0 - dc:c1 - dc]
    known = sub >= 0
    out[r0:r1, c0:c1][known] = sub[known]
    return out


class Explorer:
    """One robot's explorer. Feed maps, team goals and victims as they come; call `step` once
    per control cycle with the current time, pose estimate and latest scan."""

    def __init__(self, cfg: ExplorerConfig | None = None) -> None:
        self.cfg = cfg or ExplorerConfig()
        self.follower = PathFollower(replace(self.cfg.follower,
                                             robot_radius=self.cfg.cost.robot_radius))
        self.percolator = Percolator(replace(self.cfg.percolator,
                                             robot_radius=self.cfg.cost.robot_radius))
        self._own: tuple[np.ndarray, GridMeta] | None = None
        self._global: tuple[np.ndarray, GridMeta, float] | None = None
        self._map_version = 0
        self._team_goals = np.zeros((0, 3))
        self._team_victims = np.zeros(0, dtype=bool)
        self._team_t = -np.inf
        self._claim_since: float | None = None
        self._last_announce_t = -np.inf
        self._victim: tuple[float, float] | None = None
        self._victim_reached = False
        self._blacklist: list[tuple[float, float, float]] = []  # (x, y, expiry time)
        self._goal: tuple[float, float] | None = None
        self._goal_anchor: tuple[float, float] | None = None
        self._goal_utility = float("nan")
        self._goal_set_t = 0.0
        self._goal_best_cost = np.inf
        self._goal_best_t = 0.0
        self._goal_recoveries = 0
        self._recoveries_base = 0
        self._narrow_mode = False
        self._leaving = False
        self._crowded: list[tuple[float, float, float]] = []  # (x, y, expiry time)
        self._p_find = float("nan")
        self._last_pfind_t = -np.inf
        self._last_plan_t = -np.inf
        self._planned_version = -1
        self._last_pose: np.ndarray | None = None
        self._trail: list[list[tuple[float, float]]] = []  # polylines of visited positions
        self._trail_cache: dict | None = None
        self._distance = 0.0
        self._state = IDLE
        self._frontier_count = 0
        self._frontier_pts: tuple[np.ndarray, ...] = ()
        self._prev_goal: tuple[float, float] | None = None
        self._cache: dict = {}
        self._search = SearchCoverage(self.cfg.search_range) if self.cfg.search_range > 0 \
            else None
        self._search_scan: CleanScan | None = None
        self._last_t: float | None = None
        # Diagnostics (evaluation only, no effect on decisions): sim time (s) and distance
        # (m) spent in each state, goals newly chosen, goals blacklisted, percolator leaves.
        self.stats: dict = {"time_by_state": {}, "distance_by_state": {}, "goal_switches": 0,
                            "blacklisted": 0, "leaves": 0}

    # ----- inputs -------------------------------------------------------------------------
    def set_map(self, occ: np.ndarray, meta: GridMeta) -> None:
        """The robot's own SLAM map (int8, in its map frame). Size may change between calls.

        Raises:
            ExplorerError: malformed map (then the previous map is kept).
        """
        occ = _check_grid(occ, meta)
        self._own = (occ.copy(), meta)
        self._map_version += 1

    def set_global_map(self, occ: np.ndarray, meta: GridMeta, t: float) -> None:
        """The merged map in this robot's map frame, received at time t (s)."""
        occ = _check_grid(occ, meta)
        self._global = (occ.copy(), meta, float(t))
        self._map_version += 1

    def set_team_goals(self, goals: np.ndarray, t: float,
                       victims: np.ndarray | None = None) -> None:
        """Other robots' current goals, (M, 3) rows (x, y, radius) in this robot's map frame;
        `victims` (M,) marks goals that are a victim the team mate has in sight."""
        goals = np.asarray(goals, dtype=float).reshape(-1, 3)
        if not np.all(np.isfinite(goals)):
            raise ExplorerError("team goals must be finite")
        flags = np.zeros(len(goals), dtype=bool) if victims is None else \
            np.asarray(victims, dtype=bool).reshape(-1)
        if flags.shape != (len(goals),):
            raise ExplorerError(f"{flags.size} victim flags for {len(goals)} team goals")
        self._team_goals = goals.copy()
        self._team_victims = flags.copy()
        self._team_t = float(t)

    def report_victim(self, xy: tuple[float, float], reached: bool) -> None:
        """A victim detection converted to this robot's map frame (m)."""
        x, y = float(xy[0]), float(xy[1])
        if not (np.isfinite(x) and np.isfinite(y)):
            raise ExplorerError(f"victim position ({x}, {y}) is not finite")
        self._victim = (x, y)
        if reached:
            self._victim_reached = True

    @property
    def goal(self) -> tuple[float, float] | None:
        return self._goal

    @property
    def state(self) -> str:
        return self._state

    # ----- helpers ------------------------------------------------------------------------
    def _decision_map(self, t: float) -> tuple[np.ndarray, GridMeta, bool] | None:
        if self._own is None and self._global is None:
            return None
        if self._global is not None and t - self._global[2] <= self.cfg.global_map_timeout:
            gocc, gmeta, _ = self._global
            if self._own is None:
                return gocc, gmeta, True
            fused = overlay_maps(gocc, gmeta, *self._own)
            if fused is not None:
                return fused, gmeta, True
        if self._own is None:
            return None
        return self._own[0], self._own[1], False

    def _blacklisted(self, xy: np.ndarray, t: float) -> np.ndarray:
        self._blacklist = [b for b in self._blacklist if b[2] > t]
        out = np.zeros(len(xy), dtype=bool)
        for bx, by, _ in self._blacklist:
            out |= np.hypot(xy[:, 0] - bx, xy[:, 1] - by) < self.cfg.blacklist_radius
        return out

    def _blacklist_goal(self, t: float) -> None:
        if self._goal is not None:
            self.stats["blacklisted"] += 1
            self._blacklist.append((self._goal[0], self._goal[1], t + self.cfg.blacklist_timeout))
        self._clear_goal(t)

    def _clear_goal(self, t: float) -> None:
        self._goal = None
        self._goal_anchor = None
        self._narrow_mode = False
        self._goal_utility = float("nan")
        self._goal_recoveries = 0
        self.follower.set_path(None, t)

    def _set_goal(self, xy: tuple[float, float], u: float, t: float) -> None:
        same = self._goal is not None and np.hypot(xy[0] - self._goal[0],
                                                   xy[1] - self._goal[1]) < 1e-6
        self._goal = (float(xy[0]), float(xy[1]))
        self._goal_utility = float(u)
        if not same:
            self._goal_set_t = t
            self._goal_best_cost = np.inf
            self._goal_best_t = t
            self._goal_recoveries = 0
            self._recoveries_base = self.follower.recoveries

    def _field(self, occ: np.ndarray, meta: GridMeta, cell: tuple[int, int]
               ) -> tuple[CostGrid, CostField]:
        key = (self._map_version, cell, meta)
        if self._cache.get("key") != key:
            grid = self._with_trail(build_cost_grid(occ, meta.resolution, self.cfg.cost),
                                    occ, meta)
            fld = wavefront(grid, cell, escape_radius_m=self.cfg.cost.lethal_radius + 0.3,
                            occupied=occ >= self.cfg.occupied_from)
            self._cache = {"key": key, "grid": grid, "field": fld}
        return self._cache["grid"], self._cache["field"]

    def _record_trail(self, pose: np.ndarray, jump: float) -> None:
        """Append the position to the trail (a new polyline after a pose jump); points closer
        than 5 cm to the last one add nothing."""
        xy = (float(pose[0]), float(pose[1]))
        if not self._trail:
            self._trail.append([xy])
            return
        last = self._trail[-1][-1]
        d = float(np.hypot(xy[0] - last[0], xy[1] - last[1]))
        if d > jump:
            self._trail.append([xy])
        elif d >= 0.05:
            self._trail[-1].append(xy)

    def trail_mask(self, occ: np.ndarray, meta: GridMeta) -> np.ndarray:
        """Cells of `occ`'s grid the robot's centre passed through, 4-connected (so the
        planner's no-corner-cutting diagonal rule keeps the trail one connected corridor).

        Drawn incrementally: while the grid keeps its shape and origin only the points added
        since the last call are drawn (a full redraw of a long trail cost ~3 ms per plan)."""
        key = (occ.shape, meta.resolution, meta.origin_x, meta.origin_y, meta.origin_yaw)
        cache = self._trail_cache
        if cache is None or cache["key"] != key or cache["lines"] > len(self._trail):
            cache = {"key": key, "mask": np.zeros(occ.shape, dtype=np.uint8), "lines": 0,
                     "points": 0}
        mask = cache["mask"]
        for i in range(max(cache["lines"] - 1, 0), len(self._trail)):
            line = self._trail[i]
            # continue the last drawn line from its last drawn point; new lines from start
            start = max(cache["points"] - 1, 0) if i == cache["lines"] - 1 else 0
            pts = np.array(line[start:], dtype=float)
            if len(pts) == 0:
                continue
            r, c = meta.world_to_cell(pts[:, 0], pts[:, 1])
            poly = np.stack([np.asarray(c), np.asarray(r)], axis=1).astype(np.int32)
            if len(poly) == 1:
                poly = np.vstack([poly, poly])
            cv2.polylines(mask, [poly.reshape(-1, 1, 2)], False, 1, 1, lineType=4)
        cache["lines"] = len(self._trail)
        cache["points"] = len(self._trail[-1]) if self._trail else 0
        self._trail_cache = cache
        return mask.astype(bool)

    def _with_trail(self, grid: CostGrid, occ: np.ndarray, meta: GridMeta) -> CostGrid:
        """`grid` with the trail traversable where the map shows no obstacle within the
        bare robot radius (a trail cell the map now puts in an obstacle -- pose error, a
        late return -- stays blocked)."""
        if not self.cfg.trail_traversable or not self._trail:
            return grid
        trail = self.trail_mask(occ, meta)
        ok = trail & (occ < self.cfg.occupied_from) & \
            (grid.obstacle_distance >= self.cfg.cost.robot_radius)
        if not (ok & ~grid.traversable).any():
            return grid
        return replace(grid, traversable=grid.traversable | ok)

    def _narrow_field(self, occ: np.ndarray, meta: GridMeta, pose: np.ndarray
                      ) -> tuple[CostGrid, CostField] | None:
        r, c = meta.world_to_cell(pose[0], pose[1])
        # Unknown cells become passable at a cost: a gap not fully seen yet (beam spacing,
        # noise) must not wall the robot in for good; the scan safety check guards the rest.
        cost = replace(self.cfg.cost, inflation_margin=0.0,
                       unknown_mode="cost" if self.cfg.cost.unknown_mode == "lethal"
                       else self.cfg.cost.unknown_mode)
        try:
            grid = self._with_trail(build_cost_grid(occ, meta.resolution, cost), occ, meta)
            return grid, wavefront(grid, (int(r), int(c)),
                                   escape_radius_m=cost.lethal_radius + 0.3,
                                   occupied=occ >= self.cfg.occupied_from)
        except PathCostError:
            return None

    def _stop(self, t: float, state: str, warnings: tuple[str, ...] = (),
              using_global: bool = False) -> Decision:
        self._state = state
        return self._decision(self.follower.stop(t), "", warnings, using_global)

    def _decision(self, cmd: Command, fstate: str, warnings: tuple[str, ...],
                  using_global: bool) -> Decision:
        changed = self._goal != self._prev_goal
        self._prev_goal = self._goal
        t = self._last_t if self._last_t is not None else 0.0
        victim_goal = self._state == TO_VICTIM and self._goal is not None
        announce = self._goal is not None and (
            changed or (victim_goal and t - self._last_announce_t
                        >= self.cfg.team_goal_timeout / 3.0))
        if announce:
            self._last_announce_t = t
        status = ExplorerStatusData(
            state=self._state, strategy=self.cfg.strategy, p_find=self._p_find,
            utility=self._goal_utility, goal=self._goal, frontier_count=self._frontier_count,
            distance_travelled=self._distance, using_global_map=using_global,
            follower_state=fstate, warnings=warnings)
        return Decision(cmd, status, changed, announce, victim_goal, self.follower.path.copy(),
                        self._frontier_pts)

    # ----- the step -----------------------------------------------------------------------
    def step(self, t: float, pose: np.ndarray, scan: CleanScan | None) -> Decision:
        """One control cycle at time t (s) with pose (x, y, theta) in the map frame.

        Never raises on a bad pose or an unusable map: it stops and says why in
        `status.warnings`.
        """
        cfg = self.cfg
        pose = np.asarray(pose, dtype=float).reshape(-1)
        if pose.size != 3 or not np.all(np.isfinite(pose)):
            return self._stop(t, IDLE, ("pose is not a finite (x, y, theta)",))
        if self._last_pose is not None:
            d = float(np.hypot(*(pose[:2] - self._last_pose[:2])))
            if d <= cfg.jump_distance:
                self._distance += d
                by = self.stats["distance_by_state"]
                by[self._state] = by.get(self._state, 0.0) + d
        if self._last_t is not None and t > self._last_t:
            by = self.stats["time_by_state"]
            by[self._state] = by.get(self._state, 0.0) + (t - self._last_t)
        self._last_t = float(t)
        self._record_trail(pose, cfg.jump_distance)
        self._last_pose = pose.copy()
        self.percolator.add_pose(t, pose[0], pose[1])
        if self._search is not None and scan is not None and scan is not self._search_scan \
                and self._own is not None:
            self._search.add_view(pose, scan, self._own[1])
            self._search_scan = scan
        if self._victim_reached:
            self._goal = None
            return self._stop(t, VICTIM_REACHED)
        if self._victim is None and self._team_claims_victim(t):
            self._clear_goal(t)
            return self._stop(t, STANDBY)
        chosen = self._decision_map(t)
        if chosen is None:
            return self._stop(t, IDLE, ("no map yet",))
        occ, meta, using_global = chosen
        if not (occ >= 0).any():
            return self._stop(t, IDLE, ("map has no known cells",), using_global)
        r, c = meta.world_to_cell(pose[0], pose[1])
        cell = (int(r), int(c))
        if not (0 <= cell[0] < occ.shape[0] and 0 <= cell[1] < occ.shape[1]):
            return self._stop(t, IDLE, (f"pose ({pose[0]:.2f}, {pose[1]:.2f}) is outside the "
                                        f"map",), using_global)
        warnings: list[str] = []
        victim = self._victim is not None
        if not victim:
            self._update_percolator(t, occ, meta)
        need_plan = (self._planned_version != self._map_version or
                     t - self._last_plan_t >= cfg.replan_period or
                     (self._goal is None and t - self._last_plan_t >= cfg.idle_replan_period)
                     or (victim and self._victim_moved()))
        grid = fld = None
        if need_plan:
            try:
                grid, fld = self._field(occ, meta, cell)
            except PathCostError as exc:
                # Enclosed by (inflated) obstacles: turn on the spot to look around.
                self._state = RECOVERING_STATE
                cmd = self.follower._limit(Command(0.0, 0.5 * cfg.follower.w_max), t)
                return self._decision(cmd, RECOVERING, (str(exc),), using_global)
        if victim:
            return self._go_to_victim(t, pose, scan, meta, grid, fld, need_plan,
                                      using_global)
        if need_plan:
            self._select_goal(t, pose, occ, meta, grid, fld)
            self._planned_version = self._map_version
            self._last_plan_t = t
        if self._goal is None:
            self._state = EXPLORED
            return self._decision(self.follower.stop(t), "", tuple(warnings), using_global)
        cmd, fstate = self.follower.compute(t, pose, scan)
        if fstate == REACHED:
            # Goal reached: choose the next one right away. The reached spot is blacklisted:
            # a frontier still there once the robot stands as close as it can get cannot be
            # observed from there (otherwise it would be chosen again at once, a deadlock).
            self._blacklist_goal(t)
            try:
                grid, fld = self._field(occ, meta, cell)
            except PathCostError:
                return self._stop(t, RECOVERING_STATE, tuple(warnings), using_global)
            self._select_goal(t, pose, occ, meta, grid, fld)
            self._last_plan_t = t
            if self._goal is None:
                self._state = EXPLORED
                return self._decision(self.follower.stop(t), "", tuple(warnings),
                                      using_global)
            cmd, fstate = self.follower.compute(t, pose, scan)
        if fstate == RECOVERING:
            self._state = RECOVERING_STATE
            self._goal_recoveries = self.follower.recoveries - self._recoveries_base
        else:
            self._state = LEAVING if self._leaving else EXPLORING
        return self._decision(cmd, fstate, tuple(warnings), using_global)

    def _team_claims_victim(self, t: float) -> bool:
        """A team mate is heading for a victim it sees, and this robot has stood down for
        less than stand_down_timeout."""
        claimed = (self.cfg.stand_down_timeout > 0 and bool(self._team_victims.any()) and
                   t - self._team_t <= self.cfg.team_goal_timeout)
        if not claimed:
            self._claim_since = None
            return False
        if self._claim_since is None:
            self._claim_since = t
        return t - self._claim_since <= self.cfg.stand_down_timeout

    def _update_percolator(self, t: float, occ: np.ndarray, meta: GridMeta) -> None:
        if t - self._last_pfind_t < self.cfg.percolator_period and t >= self._last_pfind_t:
            return
        self._last_pfind_t = t
        self._p_find = self.percolator.evaluate(occ, meta)
        if self.cfg.strategy != "percolator" or not np.isfinite(self._p_find):
            return
        thr = self.percolator.cfg.effective_threshold
        self._crowded = [z for z in self._crowded if z[2] > t]
        here = self._last_pose
        if not self._leaving and self._p_find < thr:
            self._leaving = True
            self.stats["leaves"] += 1
            self._crowded.append((float(here[0]), float(here[1]), t + self.cfg.crowded_memory))
            self._clear_goal(t)  # reselect by information gain alone
        elif self._leaving and self._p_find >= thr + self.cfg.leave_hysteresis and \
                not self._in_crowded(here[:2]):
            self._leaving = False
            self._clear_goal(t)

    def _in_crowded(self, xy: np.ndarray) -> bool:
        return any(np.hypot(xy[0] - x, xy[1] - y) < self.cfg.crowded_extent
                   for x, y, _ in self._crowded)

    def _crowded_factor(self, xy: np.ndarray) -> np.ndarray:
        """Gain multiplier per candidate: crowded_gain_factor inside remembered zones."""
        inside = np.zeros(len(xy), dtype=bool)
        for x, y, _ in self._crowded:
            inside |= np.hypot(xy[:, 0] - x, xy[:, 1] - y) < self.cfg.crowded_extent
        return np.where(inside, self.cfg.crowded_gain_factor, 1.0)

    def _goal_grids(self, occ: np.ndarray, meta: GridMeta) -> tuple[np.ndarray, np.ndarray]:
        """The grid frontiers are found on and the U_I map (bits per cell, eq. 4.9): without
        search coverage `occ` and its entropy sums; with it, `occ` with the own map's free
        cells the victim sensor has not covered marked unknown, and U_I plus search_weight
        bits per such cell in R."""
        k = int(round(self.cfg.region_radius / meta.resolution))
        gain = information_gain_map(occ, k)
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
                    gain_map: np.ndarray) -> dict | None:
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
        keep = ~self._blacklisted(xy, t)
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
        if self._crowded and cfg.strategy == "percolator":
            gain = gain * self._crowded_factor(xy)
        if cfg.cost_model == "manhattan":
            cost = manhattan_cost(fld.start, rows, cols, meta.resolution)
        coverage = None
        if t - self._team_t <= cfg.team_goal_timeout and len(self._team_goals):
            coverage = team_coverage(xy, self._team_goals)
            if cfg.team_partition:
                coverage = np.maximum(coverage, cfg.partition_share *
                                      team_partition(xy, pose[:2], self._team_goals))
        return {"rows": rows, "cols": cols, "cost": cost, "gain": gain, "xy": xy,
                "coverage": coverage}

    def _select_goal(self, t: float, pose: np.ndarray, occ: np.ndarray, meta: GridMeta,
                     grid: CostGrid, fld: CostField) -> None:
        cfg = self.cfg
        narrow_mode = self._narrow_mode and self._goal is not None
        if narrow_mode:
            # The current goal was found on the narrow (fallback) grid: judge it there.
            narrow = self._narrow_field(occ, meta, pose)
            if narrow is not None:
                grid, fld = narrow
        reach_cost = near_cost(fld, cfg.frontier_reach, meta.resolution)
        goal_occ, gain_map = self._goal_grids(occ, meta)
        # Progress watchdog on the current goal.
        if self._goal is not None:
            gr, gc = meta.world_to_cell(*self._goal)
            gr, gc = int(gr), int(gc)
            inside = 0 <= gr < occ.shape[0] and 0 <= gc < occ.shape[1]
            cost_now = reach_cost[gr, gc] if inside else np.inf
            if cost_now < self._goal_best_cost - cfg.progress_min:
                self._goal_best_cost, self._goal_best_t = cost_now, t
            if (not np.isfinite(cost_now) or t - self._goal_best_t > cfg.progress_timeout or
                    self._goal_recoveries >= cfg.max_recoveries):
                self._blacklist_goal(t)
        cand = self._candidates(t, pose, occ, meta, reach_cost, fld, goal_occ,
                                       gain_map)
        if cand is None and cfg.narrow_fallback and not narrow_mode:
            # Nothing reachable with the safety margin: try passages just wider than the
            # robot itself, through unknown cells at a cost, before declaring "explored".
            narrow = self._narrow_field(occ, meta, pose)
            if narrow is not None:
                grid, fld = narrow
                reach_cost = near_cost(fld, cfg.frontier_reach, meta.resolution)
                cand = self._candidates(t, pose, occ, meta, reach_cost, fld, goal_occ,
                                       gain_map)
                narrow_mode = cand is not None
        if cand is None:
            self._clear_goal(t)
            return
        gain_eff = cand["gain"]
        if cand["coverage"] is not None:
            gain_eff = gain_eff * (1.0 - cfg.weights.team_reduction * cand["coverage"])
        if cfg.strategy == "nearest_frontier":
            score = -cand["cost"]
        elif self._leaving:
            score = gain_eff.copy()
            far = np.hypot(cand["xy"][:, 0] - pose[0],
                           cand["xy"][:, 1] - pose[1]) >= cfg.leave_min_distance
            if far.any():
                score[~far] = -np.inf
        else:
            score = utility(cand["gain"], cand["cost"], cfg.weights, cand["coverage"])
        u_all = utility(cand["gain"], cand["cost"], cfg.weights, cand["coverage"])
        best = int(np.argmax(score))  # first maximum: deterministic tie-break by cell order
        # Keep the current goal if it is still a live candidate and not clearly worse.
        kept = False
        if self._goal is not None:
            # The frontier recedes as the robot approaches: its cells near the goal still
            # stand for the same target. "Near" is measured from where the target was first
            # chosen (the anchor), not from the last kept cell: otherwise each re-evaluation
            # may move the goal by up to goal_keep_radius and a chain of such steps walks it
            # across the map (measured: a 10 m world, the goal crept 5 m away from the
            # frontier beside the victim in 5 s).
            ax, ay = self._goal_anchor if self._goal_anchor is not None else self._goal
            d = np.hypot(cand["xy"][:, 0] - ax, cand["xy"][:, 1] - ay)
            near = d <= cfg.goal_keep_radius
            gr, gc = meta.world_to_cell(*self._goal)
            goal_gain = float(gain_map[int(gr), int(gc)]) \
                if (0 <= int(gr) < occ.shape[0] and 0 <= int(gc) < occ.shape[1]) else 0.0
            if near.any() and goal_gain >= cfg.min_goal_gain:
                cur = int(np.flatnonzero(near)[np.argmax(score[near])])
                margin = cfg.switch_margin if cfg.strategy != "nearest_frontier" else 1e-9
                if score[best] <= score[cur] + margin:
                    best, kept = cur, True
        goal_cell = (int(cand["rows"][best]), int(cand["cols"][best]))
        cells = plan_on_field(grid, fld, goal_cell, cfg.frontier_reach + meta.resolution)
        if cells is None:
            self.stats["blacklisted"] += 1
            self._blacklist.append((float(cand["xy"][best, 0]), float(cand["xy"][best, 1]),
                                    t + cfg.blacklist_timeout))
            self._clear_goal(t)
            return
        xy = cand["xy"][best]
        same = self._goal is not None and np.hypot(xy[0] - self._goal[0],
                                                   xy[1] - self._goal[1]) < 1e-6
        self._set_goal((float(xy[0]), float(xy[1])), float(u_all[best]), t)
        if not kept or self._goal_anchor is None:
            self._goal_anchor = self._goal
            self.stats["goal_switches"] += 1
        self._narrow_mode = narrow_mode
        pts = cells_to_points(cells, meta)
        pts[0] = pose[:2]
        self.follower.set_path(pts, t, keep_progress=same,
                               squeeze=narrow_mode or _through_narrow(grid, cells))

    def _victim_moved(self) -> bool:
        if self._goal is None or self._victim is None:
            return True
        return bool(np.hypot(self._victim[0] - self._goal[0],
                             self._victim[1] - self._goal[1]) > 0.2)

    def _go_to_victim(self, t: float, pose: np.ndarray, scan: CleanScan | None,
                      meta: GridMeta, grid: CostGrid | None, fld: CostField | None,
                      need_plan: bool, using_global: bool) -> Decision:
        cfg = self.cfg
        self._state = TO_VICTIM
        vx, vy = self._victim
        new_goal = self._goal is None or np.hypot(vx - self._goal[0], vy - self._goal[1]) > 0.2
        self._set_goal((vx, vy), float("nan"), t)
        dist = float(np.hypot(vx - pose[0], vy - pose[1]))
        warnings: tuple[str, ...] = ()
        if dist <= cfg.victim_approach_distance:
            pts = np.array([pose[:2], [vx, vy]])
            self.follower.set_path(pts, t, keep_progress=True)
        elif grid is not None and fld is not None and (need_plan or new_goal):
            gr, gc = meta.world_to_cell(vx, vy)
            cells = plan_on_field(grid, fld, (int(gr), int(gc)),
                                  cfg.victim_approach_distance)
            if cells is None:
                # The victim is seen but the known map offers no way yet: head straight for
                # it; the safety stop and recovery keep the robot off obstacles.
                warnings = ("no planned path to the victim; heading straight for it",)
                pts = np.array([pose[:2], [vx, vy]])
            else:
                pts = cells_to_points(cells, meta)
                pts[0] = pose[:2]
                pts = np.vstack([pts, [vx, vy]])
            self.follower.set_path(pts, t, keep_progress=not new_goal)
            self._planned_version = self._map_version
            self._last_plan_t = t
        # Never stop short: the simulator's reached flag ends the approach, not our estimate.
        follower_cfg = self.follower.cfg
        if dist <= follower_cfg.goal_tolerance:
            heading = float(wrap_angle(np.arctan2(vy - pose[1], vx - pose[0]) - pose[2]))
            cmd = self.follower._limit(Command(0.05 if abs(heading) < 0.5 else 0.0,
                                               float(np.clip(2.0 * heading, -1.0, 1.0))), t)
            return self._decision(cmd, "approaching", warnings, using_global)
        cmd, fstate = self.follower.compute(t, pose, scan)
        return self._decision(cmd, fstate, warnings, using_global)
