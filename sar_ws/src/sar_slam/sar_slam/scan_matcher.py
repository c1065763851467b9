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

from collections.abc import Callable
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


# The six moves +-dx, +-dy, +-dtheta of one hill-climbing iteration, in this order.
MOVES = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]],
                 dtype=np.float64)

# (indices of the active rows (A,), candidate poses (A, 6, 3)) -> scores (A, 6)
CandidateScore = Callable[[np.ndarray, np.ndarray], np.ndarray]


def subsample_points(points: np.ndarray, max_points: int) -> np.ndarray:
    """Every k-th point so that at most max_points remain (deterministic)."""
    if points.shape[0] <= max_points or max_points <= 0:
        return points
    k = int(np.ceil(points.shape[0] / max_points))
    return points[::k]


def climb(score: CandidateScore, poses: np.ndarray, scores: np.ndarray, linear_step: float,
          angular_step: float, iterations: int, min_linear: float, min_angular: float
          ) -> tuple[np.ndarray, np.ndarray]:
    """GMapping's hill climbing for many poses at once, whatever scores them.

    Each iteration scores, for every pose whose steps have not both fallen below
    (min_linear, min_angular), the six MOVES from it; a pose moves to its best candidate if
    that beats its score, else its steps halve.

    Args:
        score: scores of the candidates of the active rows (CandidateScore).
        poses: (N, 3) start poses.
        scores: (N,) their scores.
        linear_step, angular_step: initial steps (m, rad).
        iterations: at most this many iterations.
        min_linear, min_angular: a pose with both steps below these is done.

    Returns:
        (climbed poses (N, 3), theta wrapped; their scores (N,)).
    """
    n = poses.shape[0]
    cur = np.array(poses, dtype=np.float64)
    best = np.array(scores, dtype=np.float64)
    lin = np.full(n, linear_step)
    ang = np.full(n, angular_step)
    for _ in range(iterations):
        active = np.flatnonzero((lin >= min_linear) | (ang >= min_angular))
        if active.size == 0:
            break
        steps = np.stack([lin[active], lin[active], ang[active]], axis=1)       # (A, 3)
        cand = cur[active, None, :] + MOVES[None] * steps[:, None, :]
        s = score(active, cand)
        k = np.argmax(s, axis=1)
        sbest = s[np.arange(active.size), k]
        better = sbest > best[active]
        moved = active[better]
        cur[moved] = cand[np.arange(active.size), k][better]
        best[moved] = sbest[better]
        stuck = active[~better]
        lin[stuck] *= 0.5
        ang[stuck] *= 0.5
    cur[:, 2] = wrap_angle(cur[:, 2])
    return cur, best


def hill_climb(fields: np.ndarray, field_index: np.ndarray, origins: np.ndarray,
               poses: np.ndarray, points: np.ndarray, resolution: float,
               config: ScanMatcherConfig, start_scores: np.ndarray | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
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
        start_scores: (N,) the score_poses of `poses` on these fields and points when the
            caller has them already (the filter weighs the motion samples by them), else
            None (computed here).

    Returns:
        (matched poses (N, 3), their summed log-likelihood (N,)).
    """
    start = start_scores
    if start is None:
        start = score_poses(fields, field_index, origins, poses[:, None, :], points,
                            resolution)[:, 0]

    def score(active: np.ndarray, cand: np.ndarray) -> np.ndarray:
        return score_poses(fields, field_index[active], origins[active], cand, points,
                           resolution)

    # Particles whose steps fell to mm / sub-mrad are done; only the others are scored.
    return climb(score, poses, start, config.linear_step, config.angular_step,
                 config.iterations, 1e-3, 5e-4)
