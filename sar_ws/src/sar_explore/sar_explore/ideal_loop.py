"""Closed-loop evaluation of the explorer without ROS: ideal sensor, ideal mapping, unicycle.

This is test and benchmark support, not part of the robot: it plays the simulator and SLAM
with perfect knowledge so that the explorer's decisions and control can be judged alone.
Each step of `dt` seconds: cast the laser against the true grid (the simulator's exact ray
caster, `sar_sim.raycast`), write the rays into the map (`sim_loop.integrate_scan`: free along
the ray, occupied at the hit), detect the victim (within range, line of sight),
ask the explorer for a command, integrate unicycle kinematics (one Euler step, not the
simulator's exact arcs and contact search: what only this loop does), and count a collision
(the move is undone) when the disc footprint would overlap an obstacle (the simulator's exact
test, `sar_sim.footprint.discs_collide`). Map frame = world frame and the
pose is the true pose (the "true pose" variant of the issue's acceptance test).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sar_common.grid import GridMeta
from sar_common.motion import wrap_angle
from sar_common.validation import sanitize_scan
from sar_explore.explorer import VICTIM_REACHED, Explorer, ExplorerConfig
from sar_explore.sim_loop import integrate_scan
from sar_sim.footprint import discs_collide
from sar_sim.raycast import GridRaycaster


@dataclass
class MissionResult:
    """Outcome of one closed-loop run (lengths m, times s)."""

    success: bool
    time: float
    path_length: float
    collisions: int
    final_state: str
    steps: int
    victim_detected: bool


class IdealLoop:
    """One robot on a known boolean world with an ideal mapper."""

    def __init__(self, occupied: np.ndarray, meta: GridMeta, start: np.ndarray,
                 victim: np.ndarray | None, cfg: ExplorerConfig | None = None,
                 n_beams: int = 360, max_range: float = 6.0, detection_range: float = 3.0,
                 reach_distance: float = 0.5, robot_radius: float = 0.2,
                 dt: float = 0.1, map_period: int = 5) -> None:
        self.occupied = np.asarray(occupied, dtype=bool)
        self.meta = meta
        self.pose = np.asarray(start, dtype=float).copy()
        self.victim = None if victim is None else np.asarray(victim, dtype=float)
        self.explorer = Explorer(cfg or ExplorerConfig())
        self.angles = np.linspace(-np.pi, np.pi, n_beams, endpoint=False)
        self.max_range = max_range
        self.caster = GridRaycaster(self.occupied, meta, max_range)
        self.detection_range = detection_range
        self.reach = reach_distance
        self.radius = robot_radius
        self.dt = dt
        self.map_period = max(1, int(map_period))
        self.map = np.full(self.occupied.shape, -1, dtype=np.int8)
        self.collisions = 0
        self.path_length = 0.0
        self.t = 0.0
        self.steps = 0
        self.detected = False
        self.last_decision = None

    def _cast(self, angles: np.ndarray, max_range: float) -> np.ndarray:
        """Ranges from the robot along world angles (+inf: no return within max_range)."""
        r = self.caster.cast(np.tile(self.pose[:2], (angles.size, 1)), angles, max_range)
        r[r > max_range] = np.inf
        return r

    def sense(self):
        ranges = self._cast(self.angles + self.pose[2], self.max_range)
        integrate_scan(self.map, self.meta, self.pose, ranges, self.angles, self.max_range)
        return sanitize_scan(ranges.astype(np.float32), -np.pi, 2 * np.pi / len(self.angles),
                             0.05, self.max_range)

    def step(self) -> None:
        scan = self.sense()
        if self.steps % self.map_period == 0:
            self.explorer.set_map(self.map, self.meta)
        if self.victim is not None:
            d = float(np.hypot(*(self.victim - self.pose[:2])))
            if d <= self.detection_range:
                bearing = np.arctan2(self.victim[1] - self.pose[1], self.victim[0] - self.pose[0])
                if not np.isfinite(self._cast(np.array([bearing]), d)[0]):
                    self.detected = True
                    self.explorer.report_victim((self.victim[0], self.victim[1]),
                                                d <= self.reach)
        dec = self.explorer.step(self.t, self.pose, scan)
        self.last_decision = dec
        v, w = dec.command.v, dec.command.w
        th = self.pose[2]
        nxt = self.pose + np.array([v * np.cos(th) * self.dt, v * np.sin(th) * self.dt,
                                    w * self.dt])
        nxt[2] = float(wrap_angle(nxt[2]))
        if discs_collide(self.occupied, self.meta, nxt[None, :2], self.radius)[0]:
            self.collisions += 1
            nxt[:2] = self.pose[:2]
        self.path_length += float(np.hypot(*(nxt[:2] - self.pose[:2])))
        self.pose = nxt
        self.t = round(self.t + self.dt, 9)
        self.steps += 1

    def run(self, max_time: float, stop_when_explored: bool = True) -> MissionResult:
        """Step until the victim is reached, the explorer reports "explored" (optional) or
        `max_time` simulated seconds pass."""
        state = ""
        while self.t < max_time:
            self.step()
            state = self.last_decision.status.state
            if state == VICTIM_REACHED or (stop_when_explored and state == "explored"):
                break
        return MissionResult(state == VICTIM_REACHED, self.t, self.path_length,
                             self.collisions, state, self.steps, self.detected)
