"""Likelihood-field measurement model p(z_t | x_t, m_{t-1}) (line 2 of algorithm 3.2.1).

The dissertation weights each particle by the measurement model against that particle's map
but leaves the model open; this is the likelihood field of Thrun et al. (Probabilistic
Robotics, sec. 6.4), the model GMapping's scan matcher also scores with: each beam end point
is scored by its distance d to the nearest occupied cell,

    log p(z_n | x, m) = log(z_hit * exp(-d^2 / (2 sigma^2)) + z_rand),     d <= max_dist,

and beams are summed in log space. The distance transform of the occupied cells
(cv2.distanceTransform) is computed once per map window and turned into a per-cell log-
likelihood table (likelihood_fields); callers cache it per map content (see particle_filter),
so scoring a pose is one bilinear read per end point (cv2.remap). Cells never observed are not
obstacles: an end point in unknown space gets the "far" score, which is what makes exploration
of new areas possible.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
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


def distance_fields(windows: np.ndarray | Sequence[np.ndarray], resolution: float,
                    model: LikelihoodFieldModel) -> np.ndarray:
    """Quantised distance to the nearest obstacle for a stack of log-odds windows.

    All windows go through ONE cv2.distanceTransform call: they are stacked vertically with
    obstacle-free padding rows at least max_dist deep between them, so no window's obstacles
    reach into its neighbour's capped field. The 3x3 chamfer mask errs by a few per cent of
    the distance, well under sigma at the distances that matter.

    Args:
        windows: (U, H, W) float32 log-odds, or a sequence of U (H, W) float32 views (e.g.
            crops of larger windows: they are thresholded in place, never copied).
        resolution: cell size (m).
        model: field parameters (occupied threshold, max_dist).

    Returns:
        (U, H + 2, W + 2) uint8 distances in quarter cells, saturated at 255, with a
        one-cell border of 255 ("far") around each window: the field's cell (0, 0) is the
        window's cell (-1, -1), so scoring can clip instead of testing bounds.
    """
    u = len(windows)
    h, w = windows[0].shape
    pad = int(np.ceil(model.max_dist / resolution)) + 2
    img = np.ones((u, h + pad, w), dtype=np.uint8)
    thr = np.float32(model.occupied_logodds)
    if isinstance(windows, np.ndarray):
        np.less_equal(windows, thr, out=img[:, :h, :].view(bool))
    else:
        for k, win in enumerate(windows):
            np.less_equal(win, thr, out=img[k, :h, :].view(bool))
    flat = img.reshape(u * (h + pad), w)
    out = np.full((u, h + 2, w + 2), 255, dtype=np.uint8)
    if not flat.all():
        dist = cv2.distanceTransform(flat, cv2.DIST_L2, cv2.DIST_MASK_3)
        q = cv2.convertScaleAbs(dist, alpha=float(DIST_SCALE))  # saturating float -> uint8
        out[:, 1:-1, 1:-1] = q.reshape(u, h + pad, w)[:, :h, :]
    return out


def likelihood_fields(windows: np.ndarray | Sequence[np.ndarray], resolution: float,
                      model: LikelihoodFieldModel, lut: np.ndarray) -> np.ndarray:
    """Per-cell beam log-likelihood fields (float32) of a stack of log-odds windows.

    distance_fields turned into log-likelihoods through `lut` once per field (cv2.LUT, one
    pass), so that scoring a pose is a bilinear read of the field and no longer a gather of
    distances followed by a gather in the table for each of the four neighbours.

    Args:
        windows: (U, H, W) float32 log-odds, or U (H, W) views (distance_fields).
        resolution: cell size (m).
        model: field parameters.
        lut: float32[256] from lookup_table(model, resolution).

    Returns:
        (U, H + 2, W + 2) float32 per-beam log-likelihood, the one-cell border at the far
        value lut[255] (see distance_fields).
    """
    q = distance_fields(windows, resolution, model)
    u, h, w = q.shape
    return cv2.LUT(q.reshape(u * h, w), lut).reshape(u, h, w)


def likelihood_field(logodds: np.ndarray, resolution: float,
                     model: LikelihoodFieldModel) -> np.ndarray:
    """Per-cell beam log-likelihood (float32, same shape) of one log-odds window (for
    inspection and tests; the filter scores through likelihood_fields + score_poses)."""
    lut = lookup_table(model, resolution)
    return likelihood_fields(logodds[None].astype(np.float32), resolution, model,
                             lut)[0, 1:-1, 1:-1]


# cv2.remap addresses its source with 16-bit coordinates (SHRT_MAX rows / columns).
_REMAP_MAX = 32767


def score_poses(fields: np.ndarray, field_index: np.ndarray, origins: np.ndarray,
                poses: np.ndarray, points: np.ndarray, resolution: float,
                interpolate: bool = True) -> np.ndarray:
    """Summed log-likelihood of body-frame end points for many poses on many fields at once.

    Args:
        fields: (U, H, W) float32 per-beam log-likelihood fields with their far border
            (likelihood_fields).
        field_index: (N,) which field each particle uses (particles with identical map
            windows share one).
        origins: (N, 2) int global (row0, col0) of each field's cell (0, 0) (border).
        poses: (N, K, 3) candidate poses per particle (x, y, theta).
        points: (B, 2) end points in the body frame (m).
        resolution: cell size (m).
        interpolate: bilinear interpolation of the per-beam log-likelihood between the four
            nearest cell centres (Hector-SLAM style), so the score varies smoothly below the
            cell size and the matcher is not blind inside a cell; False = the cell's value.
            Points outside a field are clipped onto its far border, so they score far.

    Returns:
        (N, K) float64 log-likelihood sums.
    """
    u_fields, h, w = fields.shape
    n, k, _ = poses.shape
    c = np.cos(poses[..., 2]).astype(np.float32)[..., None]
    s = np.sin(poses[..., 2]).astype(np.float32)[..., None]
    inv = 1.0 / resolution
    px = (points[:, 0] * inv).astype(np.float32)
    py = (points[:, 1] * inv).astype(np.float32)
    if not interpolate:
        ox = (poses[..., 0] * inv - origins[:, 1, None]).astype(np.float32)[..., None]
        oy = (poses[..., 1] * inv - origins[:, 0, None]).astype(np.float32)[..., None]
        # The far border makes clipping equivalent to "outside scores far"; truncation of
        # the clipped (non-negative) value is the floor.
        col = np.clip(ox + c * px - s * py, 0, w - 1).astype(np.int32)
        row = np.clip(oy + s * px + c * py, 0, h - 1).astype(np.int32)
        base = (field_index.astype(np.int32) * (h * w))[:, None, None]
        return fields.reshape(-1)[base + row * w + col].sum(axis=-1, dtype=np.float64)
    # Coordinates relative to cell centres (cell i's centre sits at i + 0.5), clipped so the
    # four neighbours stay inside the particle's own field.
    ox = (poses[..., 0] * inv - origins[:, 1, None] - 0.5).astype(np.float32)[..., None]
    oy = (poses[..., 1] * inv - origins[:, 0, None] - 0.5).astype(np.float32)[..., None]
    gu = ox + c * px - s * py
    gv = oy + s * px + c * py
    np.clip(gu, 0, w - 1.001, out=gu)
    np.clip(gv, 0, h - 1.001, out=gv)
    if u_fields * h < _REMAP_MAX and w < _REMAP_MAX and n * k < _REMAP_MAX:
        # One cv2.remap over the fields stacked vertically does every bilinear read in C
        # (several times faster than four numpy gathers); its 1/32-cell weight
        # quantisation (1.6 mm at 0.05 m) is below the matcher's final steps' effect.
        gv += (field_index.astype(np.float32) * h)[:, None, None]
        vals = cv2.remap(fields.reshape(u_fields * h, w), gu.reshape(n * k, -1),
                         gv.reshape(n * k, -1), cv2.INTER_LINEAR)
        return vals.reshape(n, k, -1).sum(axis=-1, dtype=np.float64)
    c0 = gu.astype(np.int32)
    r0 = gv.astype(np.int32)
    fu = gu - c0
    fv = gv - r0
    i00 = (field_index.astype(np.int32) * (h * w))[:, None, None] + r0 * w + c0
    flat = fields.reshape(-1)
    l00 = flat[i00]
    l01 = flat[i00 + 1]
    l10 = flat[i00 + w]
    l11 = flat[i00 + w + 1]
    top = l00 + fu * (l01 - l00)
    bottom = l10 + fu * (l11 - l10)
    return (top + fv * (bottom - top)).sum(axis=-1, dtype=np.float64)
