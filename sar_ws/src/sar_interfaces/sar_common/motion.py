"""The odometry motion model (dissertation algorithm 3.3.1; Thrun et al., Probabilistic
Robotics, table 5.6), shared by the simulator (to corrupt true motion into wheel odometry)
and by SLAM (to sample particle poses). Poses are (x, y, theta) in metres and radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class OdometryNoise:
    """alpha1: rotation noise from rotation, alpha2: rotation from translation (rad^2/m^2),
    alpha3: translation from translation, alpha4: translation from rotation. Unitless variances
    scale factors as in algorithm 3.3.1."""

    alpha1: float = 0.05
    alpha2: float = 0.01
    alpha3: float = 0.05
    alpha4: float = 0.01

    def __post_init__(self) -> None:
        for name in ("alpha1", "alpha2", "alpha3", "alpha4"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")


def wrap_angle(a: np.ndarray | float) -> np.ndarray | float:
    """Wrap angle(s) to [-pi, pi)."""
    if isinstance(a, float):
        # The same IEEE operations as the array form (Python's float % is numpy's
        # remainder), without building an array: most callers wrap one angle.
        return (a + math.pi) % (2.0 * math.pi) - math.pi
    return (np.asarray(a) + np.pi) % (2.0 * np.pi) - np.pi


def odometry_delta(prev: np.ndarray, cur: np.ndarray) -> tuple[float, float, float]:
    """Decompose the motion between two odometry poses into (rot1, trans, rot2).

    A pure rotation (trans ~ 0) is reported entirely as rot1 so that no spurious heading of
    travel is invented.
    """
    dx, dy = float(cur[0] - prev[0]), float(cur[1] - prev[1])
    trans = float(np.hypot(dx, dy))
    dtheta = float(wrap_angle(cur[2] - prev[2]))
    if trans < 1e-6:
        return dtheta, 0.0, 0.0
    rot1 = float(wrap_angle(np.arctan2(dy, dx) - prev[2]))
    # Driving backwards: describe it as a negative translation, not a half turn.
    if abs(rot1) > np.pi / 2:
        rot1 = float(wrap_angle(rot1 + np.pi))
        trans = -trans
    rot2 = float(wrap_angle(dtheta - rot1))
    return rot1, trans, rot2


def odometry_spread(delta: tuple[float, float, float], noise: OdometryNoise
                    ) -> tuple[float, float, float]:
    """Standard deviations of rot1, trans and rot2 for a measured (rot1, trans, rot2)
    (algorithm 3.3.1, lines 2-4)."""
    rot1, trans, rot2 = delta
    a1, a2, a3, a4 = noise.alpha1, noise.alpha2, noise.alpha3, noise.alpha4
    return (math.sqrt(a1 * rot1 ** 2 + a2 * trans ** 2),
            math.sqrt(a3 * trans ** 2 + a4 * (rot1 ** 2 + rot2 ** 2)),
            math.sqrt(a1 * rot2 ** 2 + a2 * trans ** 2))


def apply_odometry_motion(poses: np.ndarray, delta, spread, z: np.ndarray) -> np.ndarray:
    """Algorithm 3.3.1, lines 5-10, with given standard normal draws.

    Args:
        poses: (N, 3) poses.
        delta: (rot1, trans, rot2), each a float or an (N,) array (a delta per pose).
        spread: their standard deviations (odometry_spread), floats or (N,) arrays likewise.
        z: (3, N) standard normal draws for rot1, trans, rot2.

    Returns:
        (N, 3) new poses, angles wrapped.
    """
    rot1, trans, rot2 = delta
    sd_rot1, sd_trans, sd_rot2 = spread
    r1 = rot1 - z[0] * sd_rot1
    tr = trans - z[1] * sd_trans
    r2 = rot2 - z[2] * sd_rot2
    out = np.empty_like(poses)
    heading = poses[:, 2] + r1
    out[:, 0] = poses[:, 0] + tr * np.cos(heading)
    out[:, 1] = poses[:, 1] + tr * np.sin(heading)
    out[:, 2] = wrap_angle(heading + r2)
    return out


def sample_odometry_motion(poses: np.ndarray, delta: tuple[float, float, float],
                           noise: OdometryNoise, rng: np.random.Generator) -> np.ndarray:
    """Apply a noisy (rot1, trans, rot2) to each pose (algorithm 3.3.1, vectorised).

    Args:
        poses: (N, 3) array of poses.
        delta: the measured (rot1, trans, rot2).
        noise: the alphas.
        rng: seeded generator.

    Returns:
        (N, 3) new poses, angles wrapped.
    """
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    # One draw of 3 x n standard normals: the same stream values, in the same order, as
    # three draws of n.
    z = rng.standard_normal((3, poses.shape[0]))
    return apply_odometry_motion(poses, delta, odometry_spread(delta, noise), z)


def compose(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pose composition a (+) b: b expressed in a's frame, returned in a's parent frame.
    Also row-wise for (N, 3) stacks of poses (either may be one (3,) pose)."""
    if np.ndim(a) > 1 or np.ndim(b) > 1:
        a, b = np.asarray(a, float), np.asarray(b, float)
        c, s = np.cos(a[..., 2]), np.sin(a[..., 2])
        return np.stack([a[..., 0] + c * b[..., 0] - s * b[..., 1],
                         a[..., 1] + s * b[..., 0] + c * b[..., 1],
                         wrap_angle(a[..., 2] + b[..., 2])], axis=-1)
    c, s = np.cos(a[2]), np.sin(a[2])
    return np.array([a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1],
                     float(wrap_angle(a[2] + b[2]))])


def inverse(a: np.ndarray) -> np.ndarray:
    """Inverse pose: inverse(a) (+) a = identity."""
    c, s = np.cos(a[2]), np.sin(a[2])
    return np.array([-c * a[0] - s * a[1], s * a[0] - c * a[1], float(wrap_angle(-a[2]))])
