"""The relation-based SLAM metric of Kümmerle et al. 2009 ("On measuring the accuracy of SLAM
algorithms", Autonomous Robots 27(4)).

A relation file holds lines ``t1 t2 x y z roll pitch yaw``: the true pose at scan stamp t2 in
the pose at t1. For each relation the estimated relative pose is d = P(t1)^-1 P(t2), the error
e = d (-) d* = d*^-1 d, and the metric is the mean +- std over all relations of |trans(e)| (m)
and |rot(e)| (deg), as the benchmark's metricEvaluator reports it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sar_common.motion import wrap_angle


@dataclass(frozen=True)
class RelationError:
    """Per-relation errors and their summary."""

    trans: np.ndarray   # (R,) m
    rot_deg: np.ndarray  # (R,) deg

    def summary(self) -> dict:
        return {"relations": int(self.trans.size),
                "trans_mean_m": round(float(self.trans.mean()), 4),
                "trans_std_m": round(float(self.trans.std()), 4),
                "trans_max_m": round(float(self.trans.max()), 4),
                "rot_mean_deg": round(float(self.rot_deg.mean()), 3),
                "rot_std_deg": round(float(self.rot_deg.std()), 3),
                "rot_max_deg": round(float(self.rot_deg.max()), 3)}


def load_relations(path: str | Path) -> np.ndarray:
    """(R, 5) float64 rows t1, t2, x, y, yaw."""
    rows = []
    for line in Path(path).read_text().splitlines():
        f = line.split()
        if len(f) >= 8:
            rows.append((float(f[0]), float(f[1]), float(f[2]), float(f[3]), float(f[7])))
    if not rows:
        raise ValueError(f"{path}: no relation lines")
    return np.asarray(rows)


def load_tum(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """(stamps (S,), poses (S, 3) x, y, yaw) from a TUM trajectory file."""
    data = np.loadtxt(path, ndmin=2)
    yaw = 2.0 * np.arctan2(data[:, 6], data[:, 7])
    return data[:, 0], np.column_stack([data[:, 1], data[:, 2], wrap_angle(yaw)])


def relation_errors(stamps: np.ndarray, poses: np.ndarray, relations: np.ndarray,
                    tolerance_s: float = 1e-3) -> RelationError:
    """Errors of a trajectory over the relations whose both stamps it holds (within
    tolerance_s of a trajectory stamp; relations outside the trajectory are left out).

    Raises:
        ValueError: when no relation falls inside the trajectory.
    """
    order = np.argsort(stamps)
    t, p = np.asarray(stamps)[order], np.asarray(poses)[order]

    def index(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i = np.clip(np.searchsorted(t, q), 1, t.size - 1)
        j = np.where(np.abs(t[i - 1] - q) < np.abs(t[i] - q), i - 1, i)
        return j, np.abs(t[j] - q) <= tolerance_s

    i1, ok1 = index(relations[:, 0])
    i2, ok2 = index(relations[:, 1])
    ok = ok1 & ok2
    if not ok.any():
        raise ValueError("no relation falls inside the trajectory")
    a, b, rel = p[i1[ok]], p[i2[ok]], relations[ok]
    # d = a^-1 b
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    d = np.column_stack([c * dx + s * dy, -s * dx + c * dy, wrap_angle(b[:, 2] - a[:, 2])])
    # e = d*^-1 d: its translation has the norm of d.t - d*.t.
    trans = np.hypot(d[:, 0] - rel[:, 2], d[:, 1] - rel[:, 3])
    rot = np.abs(wrap_angle(d[:, 2] - rel[:, 4])) * (180.0 / math.pi)
    return RelationError(trans, rot)
