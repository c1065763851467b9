"""Closed loop of explorers with the project's simulator core (sar_sim.simulator), no ROS.

Per step: the simulator moves every robot, casts its (noisy) laser and reports victims; each
robot's map is written from its own scan at its true pose (so this measures exploration and
control, not SLAM), its explorer decides, and the commands go back to the simulator. Robots
share announced goals directly (a perfect radio); all maps and goals are in the ``world``
frame because true poses are used. Evaluation/benchmark support, not part of the robot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sar_common.grid import GridMeta
from sar_common.validation import sanitize_scan
from sar_explore.coordination import Teammate
from sar_explore.explore_inputs import body_to_map
from sar_explore.explorer import TO_VICTIM, VICTIM_REACHED, Explorer, ExplorerConfig


def integrate_scan(grid: np.ndarray, meta: GridMeta, pose: np.ndarray, ranges: np.ndarray,
                   angles: np.ndarray, max_range: float) -> None:
    """Write one scan into an int8 map in place: free along each beam (up to the return or
    the maximum range), occupied at the return (a hit-wins rule, no probabilities)."""
    step = 0.5 * meta.resolution
    ts = np.arange(step, max_range + 1e-9, step)
    r = np.where(np.isfinite(ranges), ranges, max_range)
    world = angles + pose[2]
    xs = pose[0] + np.cos(world)[:, None] * ts[None, :]
    ys = pose[1] + np.sin(world)[:, None] * ts[None, :]
    rows, cols = meta.world_to_cell(xs, ys)
    h, w = grid.shape
    inside = (rows >= 0) & (rows < h) & (cols >= 0) & (cols < w)
    free = inside & (ts[None, :] < (r[:, None] - 0.5 * meta.resolution))
    grid[rows[free], cols[free]] = np.where(grid[rows[free], cols[free]] == 100, 100, 0)
    hit = np.isfinite(ranges)
    hx = pose[0] + np.cos(world[hit]) * ranges[hit]
    hy = pose[1] + np.sin(world[hit]) * ranges[hit]
    hr, hc = meta.world_to_cell(hx, hy)
    ok = (hr >= 0) & (hr < h) & (hc >= 0) & (hc < w)
    grid[hr[ok], hc[ok]] = 100


@dataclass
class TeamResult:
    """Outcome of one team mission (lengths m, time s)."""

    success: bool
    reached_by: str
    time: float
    path_lengths: dict[str, float]
    collisions: int
    steps: int

    @property
    def total_path_length(self) -> float:
        return float(sum(self.path_lengths.values()))


class SimLoop:
    """A team of explorers on a sar_sim simulator.

    Args:
        sim: a `sar_sim.simulator.MultiRobotSimulator` (its scenario gives robots/victims).
        cfg: explorer configuration shared by every robot.
        share_goals: announce goals (and, for coordination "assignment", positions and
            crowded regions) to team mates, over a perfect radio.
        map_period: steps between map updates handed to the explorers.
    """

    def __init__(self, sim, cfg: ExplorerConfig | None = None, share_goals: bool = True,
                 map_period: int = 5, dt: float = 0.1) -> None:
        self.sim = sim
        self.dt = dt
        self.cfg = cfg or ExplorerConfig()
        self.share_goals = share_goals
        self.map_period = max(1, int(map_period))
        wm = sim.world.meta
        self.meta = GridMeta(wm.resolution, wm.origin_x, wm.origin_y, 0.0, "world")
        self.ids = list(sim.robot_ids)
        self.explorers = {rid: Explorer(self.cfg) for rid in self.ids}
        self.maps = {rid: np.full(sim.world.occupied.shape, -1, dtype=np.int8)
                     for rid in self.ids}
        self.specs = {s.id: s for s in sim.specs}
        self.poses = {rid: p.copy() for rid, p in sim.true_poses().items()}
        self.lengths = {rid: 0.0 for rid in self.ids}
        self.commands = {rid: (0.0, 0.0) for rid in self.ids}
        self.last = {}
        self.reached_by = ""
        self.explored_patience = 10.0  # s every robot must report "explored" to give up
        self._explored_steps = 0

    def step(self) -> None:
        res = self.sim.step(self.dt, self.commands)
        t = res.time
        goals = {}
        for obs in res.robots:
            rid = obs.robot_id
            spec = self.specs[rid]
            pose = obs.true_pose
            self.lengths[rid] += float(np.hypot(*(pose[:2] - self.poses[rid][:2])))
            self.poses[rid] = pose.copy()
            scan = None
            if obs.scan is not None:
                angles = spec.laser.angles()
                integrate_scan(self.maps[rid], self.meta, pose, obs.scan, angles,
                               spec.laser.max_range)
                scan = sanitize_scan(obs.scan, spec.laser.angle_min, spec.laser.angle_increment,
                                     spec.laser.range_min, spec.laser.max_range)
            exp = self.explorers[rid]
            if res.step % self.map_period == 1 or self.map_period == 1:
                exp.set_map(self.maps[rid], self.meta)
            for v in obs.victims:
                exp.report_victim(body_to_map(pose, v.x, v.y), v.reached)
                if v.reached and not self.reached_by:
                    self.reached_by = rid
            if scan is not None:
                self.last[rid + ":scan"] = scan
            if exp.goal is not None:
                goals[rid] = (exp.goal[0], exp.goal[1], self.cfg.team_goal_radius,
                              float(exp.state == TO_VICTIM))
        for rid in self.ids:
            exp = self.explorers[rid]
            if self.share_goals:
                others = np.array([g for k, g in goals.items() if k != rid],
                                  dtype=float).reshape(-1, 4)
                exp.set_team_goals(others[:, :3], t, others[:, 3] > 0)
                # coordination "assignment": positions and claims as heard this step
                mates = [Teammate(k, (float(self.poses[k][0]), float(self.poses[k][1])),
                                  goals[k][:3] if k in goals else None, 0.0,
                                  bool(k in goals and goals[k][3] > 0))
                         for k in self.ids if k != rid]
                zones = [z for k in self.ids if k != rid
                         for z in [self.explorers[k].crowded_region()] if z is not None]
                exp.set_team(mates, np.array(zones, dtype=float).reshape(-1, 3), rid)
            dec = exp.step(t, self.poses[rid], self.last.get(rid + ":scan"))
            self.last[rid] = dec
            self.commands[rid] = (dec.command.v, dec.command.w)

    def run(self, max_time: float) -> TeamResult:
        """Until any robot reaches a victim (the mission's end) or max_time sim seconds."""
        while self.sim.time_ns * 1e-9 < max_time and not self.reached_by:
            self.step()
            if any(self.last[r].status.state == VICTIM_REACHED for r in self.ids):
                self.reached_by = self.reached_by or next(
                    r for r in self.ids if self.last[r].status.state == VICTIM_REACHED)
            if all(self.last[r].status.state == "explored" for r in self.ids):
                self._explored_steps += 1
                if self._explored_steps * self.dt >= self.explored_patience:
                    break
            else:
                self._explored_steps = 0
        return TeamResult(bool(self.reached_by), self.reached_by, self.sim.time_ns * 1e-9,
                          dict(self.lengths), int(sum(self.sim.collisions().values())),
                          self.sim.step_index)
