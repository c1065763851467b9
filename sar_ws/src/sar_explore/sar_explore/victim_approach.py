"""The victim overrides exploration (dissertation 4.1.2): a detected victim becomes the goal and
the robot drives up to it (planned while the map offers a way, straight otherwise); a team mate
heading for a victim it sees makes this robot stand down for a while. `VictimApproach` is a
part of `explorer.Explorer` and works on its state."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from sar_common.grid import GridMeta
from sar_common.motion import wrap_angle
from sar_common.validation import CleanScan
from sar_explore.explorer_config import TO_VICTIM, Decision
from sar_explore.goal_memory import disc_cells
from sar_explore.path_cost import CostField, CostGrid, PathCostError, wavefront
from sar_explore.path_follower import Command
from sar_explore.planner import cells_to_points, lines_of_sight, plan_on_field


class VictimApproach:
    """The victim part of `explorer.Explorer` (its cfg, goal memory, follower, victim and
    team goals)."""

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

    def _victim_stalled(self, t: float, pose: np.ndarray) -> bool:
        """victim_progress_timeout: the approach has not come progress_min nearer the
        victim (estimated distances) for that long. Then the victim is set aside until
        t + victim_retry_after, and the watch starts afresh when the approach resumes."""
        cfg = self.cfg
        if cfg.victim_progress_timeout <= 0:
            return False
        dist = float(np.hypot(self._victim[0] - pose[0], self._victim[1] - pose[1]))
        if self._victim_best_t is None or dist < self._victim_best - cfg.progress_min:
            self._victim_best, self._victim_best_t = dist, t
            return False
        if t - self._victim_best_t <= cfg.victim_progress_timeout:
            return False
        self._victim_aside_until = t + cfg.victim_retry_after
        self._victim_best_t = None
        self._victim_stalls.append((float(pose[0]), float(pose[1])))
        self.stats["victim_set_aside"] += 1
        return True

    def _plan_round_stalls(self, t: float, pose: np.ndarray, meta: GridMeta, grid: CostGrid,
                           victim_cell: tuple[int, int]) -> np.ndarray | None:
        """After a stalled approach: a cell path to the victim that keeps off the spots where
        approaches stalled (discs of victim_approach_distance + robot radius, unless the
        robot stands in one), on the decision map's `grid` and else on the narrow grid -- the
        way in from another side, once the exploration in between has mapped it. None if
        there is none.

        The follower may squeeze along such a path whichever grid it was planned on (unlike
        an ordinary approach path): the approaches it replaces stalled in clutter. Measured
        on the 18 bench missions with an approach over 40 s, squeezing only on narrow-grid
        paths made 3 slower (416 -> 531 s, 289 -> 297 s, 459 -> 472 s) and none faster
        (`docs/results/bench_team/victim_watchdog/`)."""
        decision_map = self._decision_map(t)
        if decision_map is None or decision_map[1] != meta:
            return None
        occ = decision_map[0]
        r, c = meta.world_to_cell(pose[0], pose[1])
        start = (int(r), int(c))
        radius = self.cfg.victim_approach_distance + self.cfg.cost.robot_radius
        keep_off = disc_cells(occ.shape, meta, self._victim_stalls, radius,
                              (float(pose[0]), float(pose[1])))
        if not keep_off.any():
            return None
        narrow = self._narrow_field(occ, meta, pose)
        for base in (grid, narrow[0] if narrow else None):
            if base is None:
                continue
            kept = replace(base, traversable=base.traversable & ~keep_off)
            try:
                fld = wavefront(kept, start, escape_radius_m=self.cfg.cost.lethal_radius + 0.3,
                                occupied=occ >= self.cfg.occupied_from)
            except PathCostError:
                continue
            cells = plan_on_field(kept, fld, victim_cell, self.cfg.victim_approach_distance)
            if cells is not None:
                return cells
        return None

    def _victim_moved(self) -> bool:
        goal = self.memory.goal
        if goal is None or self._victim is None:
            return True
        return bool(np.hypot(self._victim[0] - goal[0], self._victim[1] - goal[1]) > 0.2)

    def _round_to_victim(self, t: float, pose: np.ndarray, meta: GridMeta,
                         victim_cell: tuple[int, int]) -> np.ndarray | None:
        """With no way to the victim on the known map (with the safety margin): a cell path
        round what blocks the straight line, or None to head straight.

        Straight is right while the robot's footprint fits along the line on the narrow grid
        (bare radius, unknown cells passable): the gap ahead is just not mapped yet. When it
        does not fit (the victim is seen through a gap narrower than the robot), heading
        straight ends in the safety stop, a back-off and the same try again, for good; the
        path is then planned on the narrow grid, round the obstacle, and the map opens on
        the way."""
        decision_map = self._decision_map(t)
        if decision_map is None or decision_map[1] != meta:
            return None
        narrow = self._narrow_field(decision_map[0], meta, pose)
        if narrow is None:
            return None
        grid, fld = narrow
        h, w = grid.shape
        vr, vc = victim_cell
        if not (0 <= vr < h and 0 <= vc < w):
            return None
        if lines_of_sight(grid.traversable, fld.start, np.array([victim_cell]))[0]:
            return None
        return plan_on_field(grid, fld, victim_cell, self.cfg.victim_approach_distance)

    def _go_to_victim(self, t: float, pose: np.ndarray, scan: CleanScan | None,
                      meta: GridMeta, grid: CostGrid | None, fld: CostField | None,
                      need_plan: bool, using_global: bool) -> Decision:
        cfg = self.cfg
        self._state = TO_VICTIM
        vx, vy = self._victim
        goal = self.memory.goal
        new_goal = goal is None or np.hypot(vx - goal[0], vy - goal[1]) > 0.2
        self._set_goal((vx, vy), float("nan"), t)
        dist = float(np.hypot(vx - pose[0], vy - pose[1]))
        warnings: tuple[str, ...] = ()
        if dist <= cfg.victim_approach_distance:
            pts = np.array([pose[:2], [vx, vy]])
            self.follower.set_path(pts, t, keep_progress=True)
        elif grid is not None and fld is not None and (need_plan or new_goal):
            gr, gc = meta.world_to_cell(vx, vy)
            cells = self._plan_round_stalls(t, pose, meta, grid, (int(gr), int(gc))) \
                if self._victim_stalls else None
            squeeze = cells is not None
            if cells is None:
                cells = plan_on_field(grid, fld, (int(gr), int(gc)),
                                      cfg.victim_approach_distance)
                squeeze = False
            if cells is None:
                cells = self._round_to_victim(t, pose, meta, (int(gr), int(gc)))
                squeeze = cells is not None
            if cells is None:
                # The victim is seen but the known map offers no way yet: head straight for
                # it; the safety stop and recovery keep the robot off obstacles.
                warnings = ("no planned path to the victim; heading straight for it",)
                pts = np.array([pose[:2], [vx, vy]])
            else:
                pts = cells_to_points(cells, meta)
                pts[0] = pose[:2]
                pts = np.vstack([pts, [vx, vy]])
            self.follower.set_path(pts, t, keep_progress=not new_goal, squeeze=squeeze)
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
