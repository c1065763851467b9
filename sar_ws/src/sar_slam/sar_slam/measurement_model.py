"""Likelihood-field measurement model p(z_t | x_t, m_{t-1}) (line 2 of algorithm 3.2.1).

The dissertation weights each particle by the measurement model against that particle's map
but leaves the model open; this is the likelihood field of Thrun et al. (Probabilistic
Robotics, sec. 6.4), the model GMapping's scan matcher also scores with: each beam end point
is scored by its distance d to the nearest occupied cell,

    log p(z_n | x, m) = log(z_hit * exp(-d^2 / (2 sigma^2)) + z_rand),     d <= max_dist,

and beams are summed in log space. The distance transform of the occupied cells
(cv2.distanceTransform) is computed once per map window and turned into a per-cell log-
likelihood table; callers cache it per map content (see particle_filter), so scoring a pose is
one gather over the end points. Cells never observed are not obstacles: an end point in
unknown space gets the "far" score, which is what makes exploration of new areas possible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class LikelihoodFieldModel:
    """Parameters of the likelihood field.

    Attributes:
        sigma: standard deviation of the end-point error (m).
        z_hit: weight of the Gaussian hit term.
        z_rand: weight of the uniform random/unexplained term (keeps one bad beam from
            vetoing a pose).
        max_dist: distances are capped here (m); beyond it every end point scores alike.
        occupied_logodds: a cell with log-odds above this is an obstacle for the field.
    """

    sigma: float = 0.05
    z_hit: float = 0.95
    z_rand: float = 0.05
    max_dist: float = 0.5
    occupied_logodds: float = 0.6

    def __post_init__(self) -> None:
        if not (self.sigma > 0 and self.max_dist > 0 and self.z_hit > 0 and self.z_rand > 0):
            raise ValueError("sigma, max_dist, z_hit and z_rand must be > 0")

    def far_value(self) -> float:
        """Per-beam log-likelihood of an end point at max_dist or farther (or unknown)."""
        return math.log(self.z_hit * math.exp(-0.5 * (self.max_dist / self.sigma) ** 2)
                        + self.z_rand)

    def best_value(self) -> float:
        """Per-beam log-likelihood of an end point exactly on an obstacle."""
        return math.log(self.z_hit + self.z_rand)


DIST_SCALE = 4  # distance fields hold uint8 quarter-cells: 0.25-cell steps, 63 cells max


def lookup_table(model: LikelihoodFieldModel, resolution: float) -> np.ndarray:
    """float32[256]: per-beam log-likelihood for each quantised distance (quarter cells);
    entry 255 (saturated: at least 63.75 cells away, or outside the window) is the far value.
    """
    d = np.arange(256, dtype=np.float64) / DIST_SCALE * resolution
    d = np.minimum(d, model.max_dist)
    lut = np.log(model.z_hit * np.exp(-0.5 * (d / model.sigma) ** 2) + model.z_rand)
    lut[255] = model.far_value()
    return lut.astype(np.float32)


def distance_fields(windows: np.ndarray, resolution: float,
                    model: LikelihoodFieldModel) -> np.ndarray:
    """Quantised distance to the nearest obstacle for a stack of log-odds windows.

    All windows go through ONE cv2.distanceTransform call: they are stacked vertically with
    obstacle-free padding rows at least max_dist deep between them, so no window's obstacles
    reach into its neighbour's capped field. The 3x3 chamfer mask errs by a few per cent of
    the distance, well under sigma at the distances that matter.

    Args:
        windows: (U, H, W) float32 log-odds.
        resolution: cell size (m).
        model: field parameters (occupied threshold, max_dist).

    Returns:
        (U, H + 2, W + 2) uint8 distances in quarter cells, saturated at 255, with a
        one-cell border of 255 ("far") around each window: the field's cell (0, 0) is the
        window's cell (-1, -1), so scoring can clip instead of testing bounds.
    """
    u, h, w = windows.shape
    pad = int(np.ceil(model.max_dist / resolution)) + 2
    img = np.ones((u, h + pad, w), dtype=np.uint8)
    np.less_equal(windows, np.float32(model.occupied_logodds), out=img[:, :h, :].view(bool))
    flat = img.reshape(u * (h + pad), w)
    out = np.full((u, h + 2, w + 2), 255, dtype=np.uint8)
    if not flat.all():
        dist = cv2.distanceTransform(flat, cv2.DIST_L2, cv2.DIST_MASK_3)
        q = cv2.convertScaleAbs(dist, alpha=float(DIST_SCALE))  # saturating float -> uint8
        out[:, 1:-1, 1:-1] = q.reshape(u, h + pad, w)[:, :h, :]
    return out


def likelihood_field(logodds: np.ndarray, resolution: float,
                     model: LikelihoodFieldModel) -> np.ndarray:
    """Per-cell beam log-likelihood (float32, same shape) of one log-odds window (for
    inspection and tests; the filter scores through distance_fields + lookup_table)."""
    q = distance_fields(logodds[None].astype(np.float32), resolution, model)[0, 1:-1, 1:-1]
    return lookup_table(model, resolution)[q]


def score_poses(fields: np.ndarray, field_index: np.ndarray, origins: np.ndarray,
                poses: np.ndarray, points: np.ndarray, resolution: float,
                lut: np.ndarray, interpolate: bool = True) -> np.ndarray:
    """Summed log-likelihood of body-frame end points for many poses on many fields at once.

    Args:
        fields: (U, H, W) uint8 quantised distance fields with their 255 border
            (distance_fields).
        field_index: (N,) which field each particle uses (particles with identical map
            windows share one).
        origins: (N, 2) int global (row0, col0) of each field's cell (0, 0) (border).
        poses: (N, K, 3) candidate poses per particle (x, y, theta).
        points: (B, 2) end points in the body frame (m).
        resolution: cell size (m).
        lut: float32[256] from lookup_table; points outside the window score lut[255].
        interpolate: bilinear interpolation of the per-beam log-likelihood between the four
            nearest cell centres (Hector-SLAM style), so the score varies smoothly below the
            cell size and the matcher is not blind inside a cell; False = the cell's value.

    Returns:
        (N, K) float64 log-likelihood sums.
    """
    _, h, w = fields.shape
    c = np.cos(poses[..., 2]).astype(np.float32)[..., None]
    s = np.sin(poses[..., 2]).astype(np.float32)[..., None]
    inv = 1.0 / resolution
    px = (points[:, 0] * inv).astype(np.float32)
    py = (points[:, 1] * inv).astype(np.float32)
    ox = (poses[..., 0] * inv - origins[:, 1, None]).astype(np.float32)[..., None]
    oy = (poses[..., 1] * inv - origins[:, 0, None]).astype(np.float32)[..., None]
    gx = ox + c * px - s * py
    gy = oy + s * px + c * py
    base = (field_index.astype(np.int32) * (h * w))[:, None, None]
    flat = fields.reshape(-1)
    if not interpolate:
        # The 255 border makes clipping equivalent to "outside scores far"; truncation of the
        # clipped (non-negative) value is the floor.
        col = np.clip(gx, 0, w - 1).astype(np.int32)
        row = np.clip(gy, 0, h - 1).astype(np.int32)
        return lut[flat[base + row * w + col]].sum(axis=-1, dtype=np.float64)
    # Relative to cell centres: cell i's centre sits at i + 0.5.
    u = np.clip(gx - 0.5, 0, w - 1.001)
    v = np.clip(gy - 0.5, 0, h - 1.001)
    c0 = u.astype(np.int32)
    r0 = v.astype(np.int32)
    fu = u - c0
    fv = v - r0
    i00 = base + r0 * w + c0
    l00 = lut[flat[i00]]
    l01 = lut[flat[i00 + 1]]
    l10 = lut[flat[i00 + w]]
    l11 = lut[flat[i00 + w + 1]]
    top = l00 + fu * (l01 - l00)
    bottom = l10 + fu * (l11 - l10)
    return (top + fv * (bottom - top)).sum(axis=-1, dtype=np.float64)
