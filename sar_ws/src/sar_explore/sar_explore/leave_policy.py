"""When the robot leaves a crowded region (dissertation 4.1.2, the percolator of eq. 4.12):
while P_find is below the threshold the robot is "leaving" and picks frontiers by U_I alone,
away from where it was; the region it left is remembered as crowded for a while and its
frontiers' gain is reduced."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from sar_common.grid import GridMeta
from sar_explore.explorer_config import ExplorerConfig
from sar_explore.percolator import Percolator

LEAVE, RETURN = "leave", "return"   # what `LeavePolicy.update` reports


class CrowdedZone(NamedTuple):
    """Where the percolator found the region crowded (map frame, m), until `expiry` (s)."""

    x: float
    y: float
    expiry: float


class LeavePolicy:
    """The percolator's verdict every `percolator_period` and the leaving state it drives.

    Attributes:
        leaving: the robot is leaving a crowded region.
        crowded: remembered crowded zones.
        p_find: the last P_find (NaN before the first evaluation).
    """

    def __init__(self, cfg: ExplorerConfig, percolator: Percolator) -> None:
        self.cfg = cfg
        self.percolator = percolator
        self.leaving = False
        self.crowded: list[CrowdedZone] = []
        self.p_find = float("nan")
        self._last_eval_t = -np.inf

    def update(self, t: float, occ: np.ndarray, meta: GridMeta, here: np.ndarray
               ) -> str | None:
        """Evaluate P_find on `occ` if a period has passed (or time went back) and switch the
        leaving state; LEAVE or RETURN when it switched (the goal must then be reselected),
        else None. `here` is the robot's pose."""
        cfg = self.cfg
        if t - self._last_eval_t < cfg.percolator_period and t >= self._last_eval_t:
            return None
        self._last_eval_t = t
        self.p_find = self.percolator.evaluate(occ, meta)
        if cfg.strategy != "percolator" or not np.isfinite(self.p_find):
            return None
        thr = self.percolator.cfg.effective_threshold
        self.crowded = [z for z in self.crowded if z.expiry > t]
        if not self.leaving and self.p_find < thr:
            self.leaving = True
            self.crowded.append(CrowdedZone(float(here[0]), float(here[1]),
                                            t + cfg.crowded_memory))
            return LEAVE
        if self.leaving and self.p_find >= thr + cfg.leave_hysteresis and \
                not self.in_crowded(here[:2]):
            self.leaving = False
            return RETURN
        return None

    def in_crowded(self, xy: np.ndarray) -> bool:
        return any(np.hypot(xy[0] - x, xy[1] - y) < self.cfg.crowded_extent
                   for x, y, _ in self.crowded)

    def gain_factor(self, xy: np.ndarray) -> np.ndarray:
        """Gain multiplier per (N, 2) candidate: crowded_gain_factor inside remembered zones."""
        inside = np.zeros(len(xy), dtype=bool)
        for x, y, _ in self.crowded:
            inside |= np.hypot(xy[:, 0] - x, xy[:, 1] - y) < self.cfg.crowded_extent
        return np.where(inside, self.cfg.crowded_gain_factor, 1.0)
