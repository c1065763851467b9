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

`Explorer` is the facade; its parts live in modules named for what they hold:
`explorer_config` (settings, states, the step's result types), `map_overlay` (map checks, own
map over the merged one), `goal_memory` (current goal, blacklist, trail), `leave_policy` (the
percolator's crowded-region leave logic), `goal_selection` (candidates and the choice of a
goal), `victim_approach` (driving to a victim, standing down for a team mate's).

Deterministic: no clock and no randomness inside; time (s) is an argument.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from sar_common.grid import GridMeta
from sar_common.validation import CleanScan
from sar_explore.coordination import Teammate, left_claims, segment_points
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
from sar_explore.goal_memory import BlockedPassages, GoalMemory, Trail
from sar_explore.goal_selection import GoalSelection
from sar_explore.leave_policy import LEAVE, LeavePolicy
from sar_explore.map_overlay import check_grid, overlay_maps
from sar_explore.path_cost import (
    CostField,
    CostGrid,
    PathCostError,
    build_cost_grid,
    wavefront,
)
from sar_explore.path_follower import (
    REACHED,
    RECOVERING,
    Command,
    PathFollower,
)
from sar_explore.percolator import Percolator
from sar_explore.search_coverage import SearchCoverage
from sar_explore.victim_approach import VictimApproach

__all__ = ["COST_MODELS", "EXPLORED", "EXPLORING", "IDLE", "LEAVING", "RECOVERING_STATE",
           "STANDBY", "STRATEGIES", "TO_VICTIM", "VICTIM_REACHED", "Decision", "Explorer",
           "ExplorerConfig", "ExplorerError", "ExplorerStatusData", "overlay_maps"]


def _claims_moved(old: list[Teammate], new: list[Teammate], distance: float) -> bool:
    """A team mate's claim appeared, disappeared or moved by more than `distance` (m)."""
    before = {m.robot_id: m.goal for m in old}
    for m in new:
        g0 = before.pop(m.robot_id, None)
        if (g0 is None) != (m.goal is None):
            return True
        if g0 is not None and np.hypot(g0[0] - m.goal[0], g0[1] - m.goal[1]) > distance:
            return True
    return any(g is not None for g in before.values())


class Explorer(GoalSelection, VictimApproach):
    """One robot's explorer. Feed maps, team goals and victims as they come; call `step` once
    per control cycle with the current time, pose estimate and latest scan.

    Parts: `memory` (goal memory), `trail`, `leave` (leave policy), `percolator`, `follower`;
    goal selection and the victim approach are mixed in (`goal_selection`,
    `victim_approach`)."""

    def __init__(self, cfg: ExplorerConfig | None = None) -> None:
        self.cfg = cfg or ExplorerConfig()
        self.follower = PathFollower(replace(self.cfg.follower,
                                             robot_radius=self.cfg.cost.robot_radius))
        self.percolator = Percolator(replace(self.cfg.percolator,
                                             robot_radius=self.cfg.cost.robot_radius))
        self.memory = GoalMemory(self.cfg.blacklist_radius, self.cfg.blacklist_timeout,
                                 self.cfg.progress_region_radius, self.cfg.blacklist_growth)
        self.trail = Trail()
        fr = self.cfg.follower.robot_radius
        self.blocked = BlockedPassages(self.cfg.blocked_passage_memory, fr, fr)
        self.leave = LeavePolicy(self.cfg, self.percolator)
        self._own: tuple[np.ndarray, GridMeta] | None = None
        self._global: tuple[np.ndarray, GridMeta, float] | None = None
        self._map_version = 0
        self._team_goals = np.zeros((0, 3))
        self._team_victims = np.zeros(0, dtype=bool)
        self._team_t = -np.inf
        self._mates: list[Teammate] = []
        self._own_id = ""
        self._mate_crowded = np.zeros((0, 3))
        self._claim_since: float | None = None
        self._last_announce_t = -np.inf
        self._victim: tuple[float, float] | None = None
        self._victim_reached = False
        # victim_progress_timeout: the approach's nearest distance so far and since when,
        # and until when a victim that could not be reached is set aside
        self._victim_best = np.inf
        self._victim_best_t: float | None = None
        self._victim_aside_until = -np.inf
        self._victim_stalls: list[tuple[float, float]] = []   # where approaches stalled
        self._last_plan_t = -np.inf
        self._planned_version = -1
        self._team_version = 0      # bumped when a team mate's claim changes (assignment)
        self._planned_team = 0
        self._last_pose: np.ndarray | None = None
        self._distance = 0.0
        self._state = IDLE
        self._frontier_count = 0
        self._frontier_pts: tuple[np.ndarray, ...] = ()
        self._prev_goal: tuple[float, float] | None = None
        self._cache: dict = {}
        self._narrow_cache: dict = {}   # tight -> (key, map bytes, result): _narrow_field
        self._search = SearchCoverage(self.cfg.search_range) if self.cfg.search_range > 0 \
            else None
        self._search_scan: CleanScan | None = None
        # team_search: each team mate's last announced position taken into the search
        # coverage, and the positions still to add (views need the decision map of a step)
        self._mate_at: dict[str, tuple[float, float]] = {}
        self._mate_views: list[tuple[float, float]] = []
        # mate_wake_radius: where team mates have been (their announced positions, filled in
        # along segments up to the radius), and each one's last such point
        self._mate_wake: list[tuple[float, float]] = []
        self._wake_at: dict[str, tuple[float, float]] = {}
        # share_dead_ends: each team mate's last claim seen, and the spots team mates left
        # still to blacklist (at the next step's time)
        self._mate_claims: dict[str, tuple[float, float]] = {}
        self._mate_left: list[tuple[float, float]] = []
        self._last_t: float | None = None
        # Diagnostics (evaluation only, no effect on decisions): sim time (s) and distance
        # (m) spent in each state, goals newly chosen, goals blacklisted, percolator leaves,
        # watchdog timeouts on a clock shared by several goals of one region, spots team
        # mates left (share_dead_ends).
        self.stats: dict = {"time_by_state": {}, "distance_by_state": {}, "goal_switches": 0,
                            "blacklisted": 0, "leaves": 0, "region_timeouts": 0,
                            "mate_dead_ends": 0, "victim_set_aside": 0,
                            "blocked_passages": 0}

    # ----- inputs -------------------------------------------------------------------------
    def set_map(self, occ: np.ndarray, meta: GridMeta) -> None:
        """The robot's own SLAM map (int8, in its map frame). Size may change between calls.

        Raises:
            ExplorerError: malformed map (then the previous map is kept).
        """
        occ = check_grid(occ, meta)
        self._own = (occ.copy(), meta)
        self._map_version += 1

    def set_global_map(self, occ: np.ndarray, meta: GridMeta, t: float) -> None:
        """The merged map in this robot's map frame, received at time t (s)."""
        occ = check_grid(occ, meta)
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

    def set_team(self, mates: list[Teammate], crowded: np.ndarray | None = None,
                 own_id: str = "") -> None:
        """What this robot knows of its team mates (`coordination.Teammate`, in this robot's
        map frame, with their positions and the age of their last announcement) for the
        coordination "assignment", and the regions they found crowded, (R, 3) rows
        (x, y, radius); `own_id` orders this robot among them in the assignment."""
        regions = np.zeros((0, 3)) if crowded is None else \
            np.asarray(crowded, dtype=float).reshape(-1, 3)
        if not np.all(np.isfinite(regions)):
            raise ExplorerError("crowded regions must be finite")
        for m in mates:
            vals = [m.age, *(m.position or ()), *(m.goal or ())]
            if not all(np.isfinite(v) for v in vals) or m.age < 0:
                raise ExplorerError(f"team mate {m.robot_id}: position, goal and age must be "
                                    f"finite (age >= 0)")
        if self.cfg.coordination == "assignment" and \
                _claims_moved(self._mates, mates, self.cfg.goal_keep_radius):
            self._team_version += 1     # a new claim: recompute the assignment now
        self._mates = list(mates)
        self._mate_crowded = regions.copy()
        self._own_id = str(own_id)
        if self.cfg.share_dead_ends:
            left, self._mate_claims = left_claims(self._mate_claims, mates,
                                                  self.cfg.goal_keep_radius)
            self._mate_left += left
        if self.cfg.team_search and self._search is not None:
            for m in mates:
                if m.position is not None:
                    self._queue_mate_views(m.robot_id, m.position)
        if self.cfg.mate_wake_radius > 0:
            for m in mates:
                if m.position is not None:
                    pts = segment_points(self._wake_at.get(m.robot_id), m.position,
                                         self.cfg.mate_wake_radius)
                    if pts:
                        self._mate_wake += pts
                        self._wake_at[m.robot_id] = pts[-1]

    def _queue_mate_views(self, robot_id: str, xy: tuple[float, float]) -> None:
        """Queue the victim-sensor views a team mate had on its way from its previous
        announced position to `xy`: every half metre along the segment when it is at most
        search_range long (announcements come every team_announce_period), else `xy` only
        (a gap: where it drove in between is not known)."""
        pts = segment_points(self._mate_at.get(robot_id), xy, self.cfg.search_range)
        if pts:
            self._mate_views += pts
            self._mate_at[robot_id] = pts[-1]

    def crowded_region(self) -> tuple[float, float, float] | None:
        """The latest region this robot's percolator found crowded and still remembers,
        (x, y, radius) in its map frame (sent to team mates), or None."""
        if not self.leave.crowded:
            return None
        z = self.leave.crowded[-1]
        if self._last_t is not None and z.expiry <= self._last_t:
            return None
        return float(z.x), float(z.y), float(self.cfg.crowded_extent)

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
        return self.memory.goal

    @property
    def state(self) -> str:
        return self._state

    def trail_mask(self, occ: np.ndarray, meta: GridMeta) -> np.ndarray:
        """Cells of `occ`'s grid the robot's centre passed through (`goal_memory.Trail`)."""
        return self.trail.mask(occ, meta)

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

    def _blacklist_goal(self, t: float, region: bool = False) -> None:
        goal = self.memory.goal
        if goal is not None:
            self.stats["blacklisted"] += 1
            if region:   # the watchdog gave up: every goal of its clock's region
                self.memory.forbid_region(t)
            else:
                self.memory.forbid(goal[0], goal[1], t)
        self._clear_goal(t)

    def _clear_goal(self, t: float) -> None:
        self.memory.clear()
        self.follower.set_path(None, t)

    def _set_goal(self, xy: tuple[float, float], u: float, t: float,
                  cost: float = float("inf")) -> None:
        self.memory.set(xy, u, t, self.follower.recoveries, cost)

    def _update_leave_policy(self, t: float, occ: np.ndarray, meta: GridMeta) -> None:
        event = self.leave.update(t, occ, meta, self._last_pose)
        if event == LEAVE:
            self.stats["leaves"] += 1
        if event is not None:
            self._clear_goal(t)  # reselect (by information gain alone while leaving)

    def _field(self, occ: np.ndarray, meta: GridMeta, cell: tuple[int, int]
               ) -> tuple[CostGrid, CostField]:
        key = (self._map_version, cell, meta, self._blocked_now())
        if self._cache.get("key") != key:
            grid, occupied = self._planning_grid(
                build_cost_grid(occ, meta.resolution, self.cfg.cost), occ, meta)
            fld = wavefront(grid, cell, escape_radius_m=self.cfg.cost.lethal_radius + 0.3,
                            occupied=occupied)
            self._cache = {"key": key, "grid": grid, "field": fld}
        return self._cache["grid"], self._cache["field"]

    def _planning_grid(self, grid: CostGrid, occ: np.ndarray, meta: GridMeta,
                       keep_off_blocked: bool = True) -> tuple[CostGrid, np.ndarray]:
        """The grid plans are made on, and the cells the wavefront's escape seeds are not
        seen through: the trail traversable (trail_traversable), then, `keep_off_blocked`,
        the blocked passages neither traversable nor seen through (blocked_passage_memory:
        else a robot standing in a narrow gap seeds its wave beyond the spot in front of
        it). The narrow fallback grids leave them out: where a blocked passage is the only
        way on, it is tried again rather than the robot declaring "explored" in a pocket."""
        if self.cfg.trail_traversable:
            grid = self.trail.traversable_on(grid, occ, meta, self.cfg.occupied_from,
                                             self.cfg.cost.robot_radius)
        occupied = occ >= self.cfg.occupied_from
        if not keep_off_blocked or self._last_pose is None or not self._blocked_now():
            return grid, occupied
        blocked = self.blocked.mask(grid.shape, meta, self._last_t or 0.0,
                                    (float(self._last_pose[0]), float(self._last_pose[1])))
        if not blocked.any():
            return grid, occupied
        return replace(grid, traversable=grid.traversable & ~blocked), occupied | blocked

    def _blocked_now(self) -> tuple:
        return self.blocked.active(self._last_t or 0.0) if self.blocked.spots else ()

    def _on_recovery(self, t: float, pose: np.ndarray) -> None:
        """A recovery the follower began on an exploration path: maybe a blocked passage,
        then re-plan at once round it."""
        mates = [m.position for m in self._mates
                 if m.position is not None and m.age <= self.cfg.contact_age]
        if self.blocked.on_recovery(t, pose, mates):
            self.stats["blocked_passages"] += 1
            self._last_plan_t = -np.inf

    def _narrow_field(self, occ: np.ndarray, meta: GridMeta, pose: np.ndarray,
                      tight: bool = False) -> tuple[CostGrid, CostField] | None:
        """The fallback grid without the inflation margin (and, `tight`, with the footprint
        half a cell smaller) and the wavefront on it from `pose`."""
        r, c = meta.world_to_cell(pose[0], pose[1])
        # Unknown cells become passable at a cost: a gap not fully seen yet (beam spacing,
        # noise) must not wall the robot in for good; the scan safety check guards the rest.
        # Tight: the map marks the whole cell a return falls in, so a mapped obstacle may
        # reach up to a cell beyond the true one and a gap the robot fits through may show
        # up to a cell narrower; letting the footprint reach the obstacle cells' centres
        # instead of their edges finds it (measured: a lone robot on a density-0.7 world,
        # seed 2, sat "explored" in a pocket after 0.7 m; the follower's scan check and
        # squeeze keep the true clearance).
        # The result is a function of the map, the start cell and the trail alone, and the
        # goal selection asks for it again on the same ones (each re-plan that finds nothing
        # reachable with the margin: 62 of the 78 calls of the 3-robot 60 s bench mission),
        # so the last one per level is kept; a hit needs the same map bytes.
        key = (meta, int(r), int(c), self.trail.version, occ.shape, occ.dtype.str)
        data = np.ascontiguousarray(occ).tobytes()
        kept = self._narrow_cache.get(tight)
        if kept is not None and kept[0] == key and kept[1] == data:
            return kept[2]
        radius = self.cfg.cost.robot_radius
        if tight:
            radius = max(0.0, radius - 0.5 * meta.resolution)
        cost = replace(self.cfg.cost, inflation_margin=0.0, robot_radius=radius,
                       unknown_mode="cost" if self.cfg.cost.unknown_mode == "lethal"
                       else self.cfg.cost.unknown_mode)
        try:
            grid, occupied = self._planning_grid(build_cost_grid(occ, meta.resolution, cost),
                                                 occ, meta, keep_off_blocked=False)
            out = grid, wavefront(grid, (int(r), int(c)),
                                  escape_radius_m=cost.lethal_radius + 0.3, occupied=occupied)
        except PathCostError:
            out = None
        self._narrow_cache[tight] = (key, data, out)
        return out

    def _stop(self, t: float, state: str, warnings: tuple[str, ...] = (),
              using_global: bool = False) -> Decision:
        self._state = state
        return self._decision(self.follower.stop(t), "", warnings, using_global)

    def _decision(self, cmd: Command, fstate: str, warnings: tuple[str, ...],
                  using_global: bool) -> Decision:
        goal = self.memory.goal
        changed = goal != self._prev_goal
        self._prev_goal = goal
        t = self._last_t if self._last_t is not None else 0.0
        victim_goal = self._state == TO_VICTIM and goal is not None
        announce = goal is not None and (
            changed or (victim_goal and t - self._last_announce_t
                        >= self.cfg.team_goal_timeout / 3.0))
        if announce:
            self._last_announce_t = t
        status = ExplorerStatusData(
            state=self._state, strategy=self.cfg.strategy, p_find=self.leave.p_find,
            utility=self.memory.utility, goal=goal, frontier_count=self._frontier_count,
            distance_travelled=self._distance, using_global_map=using_global,
            follower_state=fstate, warnings=warnings, leave_events=int(self.stats["leaves"]))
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
        self.trail.record(pose, cfg.jump_distance)
        self._last_pose = pose.copy()
        self.percolator.add_pose(t, pose[0], pose[1])
        if self._search is not None and scan is not None and scan is not self._search_scan \
                and self._own is not None:
            self._search.add_view(pose, scan, self._own[1])
            self._search_scan = scan
        if self._mate_left:
            # a spot a team mate reached and left: blacklisted as if reached here
            for x, y in self._mate_left:
                self.memory.forbid(x, y, t)
            self.stats["mate_dead_ends"] += len(self._mate_left)
            self._mate_left = []
        if self._victim_reached:
            self.memory.goal = None
            return self._stop(t, VICTIM_REACHED)
        if self._victim is None and self._team_claims_victim(t):
            self._clear_goal(t)
            return self._stop(t, STANDBY)
        chosen = self._decision_map(t)
        if chosen is None:
            return self._stop(t, IDLE, ("no map yet",))
        occ, meta, using_global = chosen
        if self._mate_views:
            for xy in self._mate_views:
                self._search.add_visible(xy, occ, meta, cfg.free_below)
            self._mate_views = []
        if not (occ >= 0).any():
            return self._stop(t, IDLE, ("map has no known cells",), using_global)
        r, c = meta.world_to_cell(pose[0], pose[1])
        cell = (int(r), int(c))
        if not (0 <= cell[0] < occ.shape[0] and 0 <= cell[1] < occ.shape[1]):
            return self._stop(t, IDLE, (f"pose ({pose[0]:.2f}, {pose[1]:.2f}) is outside the "
                                        f"map",), using_global)
        warnings: list[str] = []
        victim = self._victim is not None and t >= self._victim_aside_until
        if victim and self._victim_stalled(t, pose):
            victim = False
            warnings.append(f"no progress towards the victim in {cfg.victim_progress_timeout:g} "
                            f"s: exploring for {cfg.victim_retry_after:g} s, then again")
            self._clear_goal(t)
            self._last_plan_t = -np.inf
        if not victim:
            self._update_leave_policy(t, occ, meta)
        need_plan = (self._planned_version != self._map_version or
                     self._planned_team != self._team_version or
                     t - self._last_plan_t >= cfg.replan_period or
                     (self.memory.goal is None and t - self._last_plan_t >= cfg.idle_replan_period)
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
            self._planned_team = self._team_version
            self._last_plan_t = t
        if self.memory.goal is None:
            self._state = EXPLORED
            return self._decision(self.follower.stop(t), "", tuple(warnings), using_global)
        recoveries_before = self.follower.recoveries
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
            if self.memory.goal is None:
                self._state = EXPLORED
                return self._decision(self.follower.stop(t), "", tuple(warnings),
                                      using_global)
            cmd, fstate = self.follower.compute(t, pose, scan)
        if fstate == RECOVERING:
            self._state = RECOVERING_STATE
            self.memory.recoveries = self.follower.recoveries - self.memory.recoveries_base
            if self.follower.recoveries > recoveries_before:
                self._on_recovery(t, pose)
        else:
            self._state = LEAVING if self.leave.leaving else EXPLORING
        return self._decision(cmd, fstate, tuple(warnings), using_global)
