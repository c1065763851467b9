"""What the explorer remembers about goals (dissertation 4.1.2): the current goal with its
progress watchdog, the blacklist of goals that proved unreachable or showed no progress, the
trail of positions the robot has driven through (traversable on later plans) and, with
blocked_passage_memory, the spots it was stopped at twice (not traversable for a while)."""

from __future__ import annotations

from dataclasses import replace
from typing import NamedTuple

import cv2
import numpy as np

from sar_common.grid import GridMeta
from sar_explore.path_cost import CostGrid


class BlacklistEntry(NamedTuple):
    """A blacklisted goal (map frame, m) and the time (s) it is forgotten."""

    x: float
    y: float
    expiry: float


class GoalMemory:
    """The current goal, its watchdog figures and the blacklist.

    Attributes:
        goal: the goal (x, y) in the map frame, or None.
        anchor: where the current target was first chosen (re-evaluations that keep the goal
            measure "near" from here).
        utility: U of the goal when it was chosen (NaN for a victim or no goal).
        set_t, best_cost, best_t: when the goal was set, the lowest path cost to it seen and
            when: the progress watchdog.
        region: the goals that shared the current progress clock (a goal set within
            `region_radius` of the previous one inherits its clock; see `set`).
        recoveries, recoveries_base: follower recoveries on this goal, and the follower's
            count when it was set.
        narrow_mode: 0 (False) the goal was found on the normal grid, else the fallback
            level it was found on (`goal_selection.NARROW`, `TIGHT`).
        blacklist: blacklisted goals, forgotten at their expiry.
        forbidden: every (x, y, t) blacklisted so far, expired or not (`growth`).
        growth: a spot blacklisted again (within `radius` of one blacklisted at an earlier
            time) stays blacklisted `growth` times as long as the time before (1: always
            `timeout`, the rule before issue 17).
    """

    def __init__(self, radius: float, timeout: float, region_radius: float = 0.0,
                 growth: float = 1.0) -> None:
        if not (np.isfinite(growth) and growth >= 1.0):
            raise ValueError(f"blacklist growth must be finite and >= 1, got {growth}")
        self.radius = float(radius)
        self.timeout = float(timeout)
        self.growth = float(growth)
        self.forbidden: list[tuple[float, float, float]] = []
        self.region_radius = float(region_radius)
        self.region: list[tuple[float, float]] = []
        self.goal: tuple[float, float] | None = None
        self.anchor: tuple[float, float] | None = None
        self.utility = float("nan")
        self.set_t = 0.0
        self.best_cost = np.inf
        self.last_cost = np.inf
        self.best_t = 0.0
        self.recoveries = 0
        self.recoveries_base = 0
        self.narrow_mode = 0
        self.blacklist: list[BlacklistEntry] = []

    def blacklisted(self, xy: np.ndarray, t: float) -> np.ndarray:
        """Per (N, 2) point: within `radius` of a blacklist entry still valid at t (expired
        entries are dropped)."""
        self.blacklist = [b for b in self.blacklist if b.expiry > t]
        out = np.zeros(len(xy), dtype=bool)
        for bx, by, _ in self.blacklist:
            out |= np.hypot(xy[:, 0] - bx, xy[:, 1] - by) < self.radius
        return out

    def forbid(self, x: float, y: float, t: float) -> None:
        """Blacklist (x, y) from time t for `timeout` seconds, times `growth` for each time
        the spot was blacklisted before (at an earlier time: the goals of one region
        blacklisted together count once). A frontier the robot gave up on again after its
        blacklist expired is one it cannot resolve either way; retrying it at a fixed period
        sent robots round the same dead ends for the rest of the mission (issue 17:
        fig5_9_worlds seed 10, 90 of the team's 288 targets were the robot's own earlier
        ones)."""
        timeout = self.timeout
        if self.growth > 1.0:
            before = sum(1 for fx, fy, ft in self.forbidden
                         if ft < t and np.hypot(x - fx, y - fy) < self.radius)
            timeout *= self.growth ** before
            self.forbidden.append((float(x), float(y), float(t)))
        self.blacklist.append(BlacklistEntry(float(x), float(y), t + timeout))

    def clear(self) -> None:
        """No goal (the blacklist stays)."""
        self.goal = None
        self.anchor = None
        self.region = []
        self.narrow_mode = 0
        self.utility = float("nan")
        self.recoveries = 0

    def set(self, xy: tuple[float, float], u: float, t: float,
            follower_recoveries: int, cost: float = np.inf) -> None:
        """Make (x, y) the goal with utility u and path cost `cost` from the robot now; a new
        goal restarts the watchdog, except one within `region_radius` (> 0) of the current
        goal: it replaces a goal of the same frontier region and keeps the clock (the time
        of the last progress), its own cost now plus the drop made since the last progress
        becoming the one to beat. So the watchdog
        judges whether the robot gets closer, not whether the goal cell moved (a robot that
        could not get closer and re-picked neighbouring cells of one frontier restarted the
        clock at each pick and never gave up: issue 17, 63 s at one spot)."""
        d = np.inf if self.goal is None else float(np.hypot(xy[0] - self.goal[0],
                                                            xy[1] - self.goal[1]))
        self.goal = (float(xy[0]), float(xy[1]))
        self.utility = float(u)
        if d < 1e-6:
            return
        if d <= self.region_radius:
            # The drop already made since the last progress carries over (a robot closing in
            # slowly on goal cells replaced every re-plan would otherwise never show one).
            made = self.best_cost - self.last_cost
            self.region.append(self.goal)
            self.best_cost = float(cost) + (made if np.isfinite(made) and made > 0 else 0.0)
            return
        self.region = [self.goal]
        self.set_t = t
        self.best_cost = np.inf
        self.best_t = t
        self.recoveries = 0
        self.recoveries_base = follower_recoveries

    def no_progress(self, cost_now: float, t: float, progress_min: float,
                    progress_timeout: float) -> bool:
        """The progress watchdog: record `cost_now`, the path cost from the robot to the
        current goal at t, and say whether the goal has shown no progress (unreachable, or
        the cost has not dropped by `progress_min` below its lowest value within
        `progress_timeout`)."""
        self.last_cost = float(cost_now)
        if cost_now < self.best_cost - progress_min:
            self.best_cost, self.best_t = cost_now, t
        return bool(not np.isfinite(cost_now) or t - self.best_t > progress_timeout)

    def forbid_region(self, t: float) -> None:
        """Blacklist the current goal and every goal that shared its progress clock."""
        for x, y in self.region or ([self.goal] if self.goal is not None else []):
            self.forbid(x, y, t)


class Trail:
    """Polylines of the positions the robot's centre passed through (a new line after a pose
    jump), and their cells on a grid."""

    def __init__(self) -> None:
        self.lines: list[list[tuple[float, float]]] = []
        self._cache: dict | None = None

    def record(self, pose: np.ndarray, jump: float) -> None:
        """Append the position to the trail (a new polyline after a pose jump); points closer
        than 5 cm to the last one add nothing."""
        xy = (float(pose[0]), float(pose[1]))
        if not self.lines:
            self.lines.append([xy])
            return
        last = self.lines[-1][-1]
        d = float(np.hypot(xy[0] - last[0], xy[1] - last[1]))
        if d > jump:
            self.lines.append([xy])
        elif d >= 0.05:
            self.lines[-1].append(xy)

    @property
    def version(self) -> tuple[int, int]:
        """(lines, points of the last line): the trail only grows, so equal versions mean
        equal trails."""
        return len(self.lines), len(self.lines[-1]) if self.lines else 0

    def mask(self, occ: np.ndarray, meta: GridMeta) -> np.ndarray:
        """Cells of `occ`'s grid the robot's centre passed through, 4-connected (so the
        planner's no-corner-cutting diagonal rule keeps the trail one connected corridor).

        Drawn incrementally: while the grid keeps its shape and origin only the points added
        since the last call are drawn (a full redraw of a long trail cost ~3 ms per plan)."""
        key = (occ.shape, meta.resolution, meta.origin_x, meta.origin_y, meta.origin_yaw)
        cache = self._cache
        if cache is None or cache["key"] != key or cache["lines"] > len(self.lines):
            cache = {"key": key, "mask": np.zeros(occ.shape, dtype=np.uint8), "lines": 0,
                     "points": 0}
        mask = cache["mask"]
        for i in range(max(cache["lines"] - 1, 0), len(self.lines)):
            line = self.lines[i]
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
        cache["lines"] = len(self.lines)
        cache["points"] = len(self.lines[-1]) if self.lines else 0
        self._cache = cache
        return mask.astype(bool)

    def traversable_on(self, grid: CostGrid, occ: np.ndarray, meta: GridMeta,
                       occupied_from: int, robot_radius: float) -> CostGrid:
        """`grid` with the trail traversable where the map shows no obstacle within the
        bare robot radius (a trail cell the map now puts in an obstacle -- pose error, a
        late return -- stays blocked)."""
        if not self.lines:
            return grid
        trail = self.mask(occ, meta)
        ok = trail & (occ < occupied_from) & (grid.obstacle_distance >= robot_radius)
        if not (ok & ~grid.traversable).any():
            return grid
        return replace(grid, traversable=grid.traversable | ok)


class BlockedPassage(NamedTuple):
    """A spot (map frame, m) the robot could not pass, and the time (s) it is forgotten."""

    x: float
    y: float
    expiry: float


class BlockedPassages:
    """Where the path follower was stopped again and again: passages the plans keep off.

    The planner lets paths through cells narrower than the robot plus its margin (at a cost)
    and the follower squeezes through them with 2 cm to spare; where the map shows a gap up
    to a cell wider than it is, the robot stops in front of it, recovers, turns back onto the
    same path and stops again (measured: a lone robot in rubble of density 0.3, seed 10,
    recovered 8 times in 35 s at one gap while four goals behind it were blacklisted in turn,
    each re-planned through the gap; the goal blacklist keeps goals, not passages). The
    second recovery within `same_spot` of an earlier one marks a disc of the robot's radius
    just ahead of it (where its front was stopped) as not traversable for `memory` seconds;
    a spot a team mate stands near is not marked (it blocks the way for a while only).
    """

    def __init__(self, memory: float, robot_radius: float, same_spot: float) -> None:
        self.memory = float(memory)
        self.robot_radius = float(robot_radius)
        self.same_spot = float(same_spot)
        self._recoveries: list[tuple[float, float, float]] = []   # (t, x, y)
        self.spots: list[BlockedPassage] = []

    def on_recovery(self, t: float, pose: np.ndarray,
                    mates: list[tuple[float, float]] = ()) -> bool:
        """A follower recovery began at `pose` (x, y, theta); True if it marked a spot."""
        if self.memory <= 0:
            return False
        x, y, th = (float(v) for v in pose[:3])
        self._recoveries = [r for r in self._recoveries if t - r[0] <= self.memory]
        again = any(np.hypot(x - rx, y - ry) <= self.same_spot for _, rx, ry in self._recoveries)
        self._recoveries.append((float(t), x, y))
        if not again or any(np.hypot(x - mx, y - my) <= 1.0 for mx, my in mates):
            return False
        ahead = self.robot_radius + self.same_spot / 2.0
        self.spots.append(BlockedPassage(x + ahead * np.cos(th), y + ahead * np.sin(th),
                                         float(t) + self.memory))
        return True

    def active(self, t: float) -> tuple[BlockedPassage, ...]:
        """The spots not yet forgotten at time t (also the planners' cache key)."""
        self.spots = [s for s in self.spots if s.expiry > t]
        return tuple(self.spots)

    def mask(self, shape: tuple[int, int], meta: GridMeta, t: float,
             position: tuple[float, float]) -> np.ndarray:
        """Cells of a grid (`shape`, `meta`) in the discs of the spots active at time t, but
        for a disc the robot's centre at `position` stands in (it must be able to leave)."""
        return disc_cells(shape, meta, [(s.x, s.y) for s in self.active(t)], self.robot_radius,
                          position)


def disc_cells(shape: tuple[int, int], meta: GridMeta, centres, radius: float,
               position: tuple[float, float] | None = None) -> np.ndarray:
    """Cells of a grid (`shape`, `meta`) within `radius` (m) of any of `centres` ((x, y) in the
    map frame, m), leaving out each disc `position` lies in (a robot standing in one must be
    able to leave it)."""
    h, w = shape
    res = meta.resolution
    reach = int(radius / res) + 1   # a disc's cells lie within its box
    out = np.zeros((h, w), dtype=bool)
    for x, y in centres:
        if position is not None and np.hypot(position[0] - x, position[1] - y) <= radius:
            continue
        sr, sc = (int(v) for v in meta.world_to_cell(x, y))
        r0, r1 = max(sr - reach, 0), min(sr + reach + 1, h)
        c0, c1 = max(sc - reach, 0), min(sc + reach + 1, w)
        if r0 >= r1 or c0 >= c1:
            continue
        rows, cols = np.ogrid[r0:r1, c0:c1]
        out[r0:r1, c0:c1] |= np.hypot(rows - sr, cols - sc) * res <= radius
    return out
