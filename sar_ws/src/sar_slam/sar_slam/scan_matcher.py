"""Per-particle scan matching for the improved proposal (Grisetti et al. 2007, GMapping).

The dissertation's proposal is the odometry motion model alone (algorithm 3.3.1); with an
accurate laser, the observation likelihood is far more peaked than the motion model, so most
odometry samples land where the scan does not fit and the filter degenerates. GMapping
replaces the proposal by one that includes the latest scan: each particle's motion sample is
refined by scan matching against that particle's map, and the new pose is drawn from a
Gaussian around the match.

Matching here is GMapping's hill climbing, vectorised over all particles at once: every
iteration scores, for each particle, the six moves +-dx, +-dy, +-dtheta from its current
pose on its likelihood field (measurement_model.score_poses), moves to the best if it beats
the current score, and halves the step sizes of particles that could not improve; particles
whose steps have shrunk below 1 mm / 0.5 mrad drop out. A bounded number of iterations keeps
the cost (and lockstep runs) predictable.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from sar_common.motion import wrap_angle
from sar_slam.measurement_model import score_poses


@dataclass(frozen=True)
class ScanMatcherConfig:
    """Hill-climbing settings.

    Attributes:
        linear_step: initial translation step (m).
        angular_step: initial rotation step (rad).
        iterations: hill-climbing iterations (each halves the step on no improvement).
        max_beams: end points used for matching (evenly subsampled beyond this).
        proposal_sigma_xy: std of the Gaussian drawn around the match (m).
        proposal_sigma_theta: std of the Gaussian around the match (rad).
        min_score_per_beam: mean per-beam log-likelihood gain over the "far" score below
            which a match is not trusted and the odometry sample is kept (GMapping's
            minimumScore); 0 disables the test.
    """

    linear_step: float = 0.05
    angular_step: float = 0.05
    iterations: int = 14
    max_beams: int = 180
    proposal_sigma_xy: float = 0.005
    proposal_sigma_theta: float = 0.002
    min_score_per_beam: float = 1.0


_MOVES = np.array([[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0],
                   [0, 0, 1], [0, 0, -1]], dtype=np.float64)


def subsample_points(points: np.ndarray, max_points: int) -> np.ndarray:
    """Every k-th point so that at most max_points remain (deterministic)."""
    if points.shape[0] <= max_points or max_points <= 0:
        return points
    k = int(np.ceil(points.shape[0] / max_points))
    return points[::k]


def hill_climb(fields: np.ndarray, field_index: np.ndarray, origins: np.ndarray,
               poses: np.ndarray, points: np.ndarray, resolution: float,
               config: ScanMatcherConfig) -> tuple[np.ndarray, np.ndarray]:
    """Refine every particle's pose on its own likelihood field.

    Args:
        fields: (U, H, W) float32 per-beam log-likelihood fields
            (measurement_model.likelihood_fields).
        field_index: (N,) field of each particle.
        origins: (N, 2) global (row0, col0) of the windows.
        poses: (N, 3) start poses (the motion samples).
        points: (B, 2) body-frame end points (already subsampled).
        resolution: cell size (m).
        config: steps and iterations.

    Returns:
        (matched poses (N, 3), their summed log-likelihood (N,)).
    """
    n = poses.shape[0]
    cur = poses.astype(np.float64).copy()
    lin = np.full(n, config.linear_step)
    ang = np.full(n, config.angular_step)
    best = score_poses(fields, field_index, origins, cur[:, None, :], points,
                       resolution)[:, 0]
    for _ in range(config.iterations):
        # Particles whose steps fell to mm / sub-mrad are done; only the others are scored.
        active = np.flatnonzero((lin >= 1e-3) | (ang >= 5e-4))
        if active.size == 0:
            break
        steps = np.stack([lin[active], lin[active], ang[active]], axis=1)       # (A, 3)
        cand = cur[active, None, :] + _MOVES[None, 1:, :] * steps[:, None, :]
        scores = score_poses(fields, field_index[active], origins[active], cand, points,
                             resolution)
        k = np.argmax(scores, axis=1)
        sbest = scores[np.arange(active.size), k]
        better = sbest > best[active]
        moved = active[better]
        cur[moved] = cand[np.arange(active.size), k][better]
        best[moved] = sbest[better]
        stuck = active[~better]
        lin[stuck] *= 0.5
        ang[stuck] *= 0.5
    cur[:, 2] = wrap_angle(cur[:, 2])
    return cur, best
