"""Exhaustive rotation x translation search by map correlation (extra hypotheses for 4.2.3).

Keypoints (4.2.1, 4.2.2) are unreliable on the maps robots build in missions: at 0.05 m/cell
the walls are one cell thick, obstacle interiors stay unknown, and the two robots see the
same obstacles from different sides, so SIFT descriptors and component shapes rarely match
and RANSAC (eqs. 4.44-4.46) often has no all-inlier sample. The transform has only three
degrees of freedom, so it can also be searched directly: for every rotation of B (in steps
of ``rotation_step_deg``) the agreement of the two maps for ALL translations is one FFT
cross-correlation, and the best (rotation, translation) peaks become candidates that go
through the same ICP refinement and verification (verification.py) as RANSAC's, including
the ambiguity checks, so repetitive or symmetric places are still rejected.

The correlation score of B placed at (theta, t) on A is a linear agreement count over cells
(the FFT-computable counterpart of the kappa check):

    S = sum O_B * O~_A + w_free sum F_B * F_A - w_conflict (sum O_B * F^-_A + sum F^-_B * O_A)

with O occupied, O~ occupied blurred by the matching tolerance, F free and F^- free eroded by
one cell (so wall noise is not a conflict). Unknown cells score nothing either way.
All coordinates are pixels (u = column, v = row) of the working grids; the transform maps B's
pixels to A's: p_A = R(theta) p_B + t, the convention of ransac.py.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy import fft as sfft


@dataclass(frozen=True)
class CorrelationParams:
    """Attributes:
        rotation_step_deg: rotations of B tried, every this many degrees [deg].
        max_dim: the search runs on grids shrunk to at most this many cells per side
            (walls kept); candidates are mapped back to the working grids [cells].
        blur_sigma: Gaussian spread of A's occupied cells (matching tolerance) [search cells].
        w_free: weight of a free-on-free cell relative to an occupied-on-occupied one.
        w_conflict: penalty of an occupied cell on the other map's (eroded) free space.
        peaks_per_rotation: best translations kept per rotation.
        candidates: best (rotation, translation) peaks returned.
        min_separation: peaks closer than this [search cells] and ``min_separation_deg``
            count as one.
        min_separation_deg: see ``min_separation`` [deg].
    """

    rotation_step_deg: float = 3.0
    max_dim: int = 128
    blur_sigma: float = 1.0
    w_free: float = 0.1
    w_conflict: float = 1.0
    peaks_per_rotation: int = 2
    candidates: int = 8
    min_separation: float = 4.0
    min_separation_deg: float = 10.0

    def __post_init__(self) -> None:
        if not (np.isfinite(self.rotation_step_deg) and 0.0 < self.rotation_step_deg <= 90.0):
            raise ValueError(
                f"rotation_step_deg must be in (0, 90], got {self.rotation_step_deg}")
        if self.max_dim < 16:
            raise ValueError(f"max_dim must be >= 16 cells, got {self.max_dim}")
        if self.candidates < 1 or self.peaks_per_rotation < 1:
            raise ValueError("candidates and peaks_per_rotation must be >= 1")


@dataclass(frozen=True)
class CorrelationPeak:
    """A candidate alignment: rotation [rad], translation [pixels of the grids given to
    :func:`correlation_candidates`] and its correlation score [cells]."""

    theta: float
    tx: float
    ty: float
    score: float

    def matrix(self) -> np.ndarray:
        c, s = np.cos(self.theta), np.sin(self.theta)
        return np.array([[c, -s, self.tx], [s, c, self.ty], [0.0, 0.0, 1.0]])


def _channels(occ: np.ndarray, occupied_threshold: int, free_threshold: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(occupied, free, free eroded by one cell) as float32 masks."""
    occupied = (occ >= occupied_threshold).astype(np.float32)
    free = ((occ >= 0) & (occ < free_threshold)).astype(np.uint8)
    eroded = cv2.erode(free, np.ones((3, 3), np.uint8), borderType=cv2.BORDER_CONSTANT,
                       borderValue=0)
    return occupied, free.astype(np.float32), eroded.astype(np.float32)


def _shrink(occ: np.ndarray, factor: float, occupied_threshold: int, free_threshold: int
            ) -> np.ndarray:
    from sar_merge.render import downsample_grid

    return downsample_grid(occ, factor, occupied_threshold, free_threshold)


def correlation_candidates(occ_a: np.ndarray, occ_b: np.ndarray,
                           params: CorrelationParams | None = None,
                           occupied_threshold: int = 65, free_threshold: int = 25
                           ) -> list[CorrelationPeak]:
    """Best rigid placements of grid B on grid A by exhaustive correlation.

    Args:
        occ_a, occ_b: int8 occupancy grids (-1 unknown, 0..100) at the same resolution.
        params: search settings (default :class:`CorrelationParams`).
        occupied_threshold, free_threshold: occupancy classes [percent].

    Returns:
        Up to ``params.candidates`` distinct peaks, best score first, with translations in
        pixels of ``occ_a`` / ``occ_b`` (p_A = R p_B + t); empty if a map has no occupied or
        no free cell.
    """
    p = params or CorrelationParams()
    occ_a, occ_b = np.asarray(occ_a), np.asarray(occ_b)
    factor = min(1.0, p.max_dim / max(occ_a.shape + occ_b.shape))
    sa = _shrink(occ_a, factor, occupied_threshold, free_threshold)
    sb = _shrink(occ_b, factor, occupied_threshold, free_threshold)
    oa, fa, fa_er = _channels(sa, occupied_threshold, free_threshold)
    ob, fb, fb_er = _channels(sb, occupied_threshold, free_threshold)
    if not (oa.any() and ob.any() and fa.any() and fb.any()):
        return []
    oa_blur = cv2.GaussianBlur(oa, (0, 0), p.blur_sigma) if p.blur_sigma > 0 else oa
    if p.blur_sigma > 0:
        oa_blur /= max(float(oa_blur.max()), 1e-6)  # a cell exactly on a wall scores ~1
    hb, wb = sb.shape
    side = int(np.ceil(np.hypot(hb, wb))) + 2  # canvas holding B at any rotation
    ha, wa = sa.shape
    shape = (sfft.next_fast_len(ha + side), sfft.next_fast_len(wa + side))

    def spec(x: np.ndarray) -> np.ndarray:
        return sfft.rfft2(x, shape)

    # A's spectra once; per rotation only B's three channels are transformed
    A_occ_blur, A_free, A_free_er, A_occ = spec(oa_blur), spec(fa), spec(fa_er), spec(oa)
    cb = np.array([(wb - 1) / 2.0, (hb - 1) / 2.0])
    cd = np.array([(side - 1) / 2.0, (side - 1) / 2.0])
    peaks: list[tuple[float, float, int, int]] = []  # (score, theta, du, dv)
    for theta in np.deg2rad(np.arange(0.0, 360.0 - 1e-9, p.rotation_step_deg)):
        c, s = np.cos(theta), np.sin(theta)
        R = np.array([[c, -s], [s, c]])
        M = np.hstack([R, (cd - R @ cb)[:, None]])  # canvas q = R (p - cb) + cd
        warp = [cv2.warpAffine(ch, M, (side, side), flags=cv2.INTER_NEAREST,
                               borderMode=cv2.BORDER_CONSTANT, borderValue=0)
                for ch in (ob, fb, fb_er)]
        Bo, Bf, Bfe = (np.conj(spec(w)) for w in warp)
        # cross-correlation C(t) = sum_q A(q + t) B(q), all channel pairs in one inverse FFT
        S = sfft.irfft2(A_occ_blur * Bo + p.w_free * A_free * Bf
                        - p.w_conflict * (A_free_er * Bo + A_occ * Bfe), shape)
        flat = S.ravel()
        k = min(p.peaks_per_rotation * 8, flat.size)
        top = np.argpartition(flat, -k)[-k:]
        top = top[np.argsort(-flat[top])]
        kept = 0
        for idx in top:
            dv, du = np.unravel_index(idx, shape)
            if any(abs(du - q[2]) < p.min_separation and abs(dv - q[3]) < p.min_separation
                   for q in peaks[len(peaks) - kept:]):
                continue
            peaks.append((float(flat[idx]), float(theta), int(du), int(dv)))
            kept += 1
            if kept >= p.peaks_per_rotation:
                break
    peaks.sort(key=lambda q: -q[0])
    out: list[CorrelationPeak] = []
    chosen: list[tuple[float, np.ndarray]] = []
    for score, theta, du, dv in peaks:
        # circular shift -> signed translation of the canvas in A: t in (-side, ha)
        tu = du - shape[1] if du >= shape[1] - side else du
        tv = dv - shape[0] if dv >= shape[0] - side else dv
        c, s = np.cos(theta), np.sin(theta)
        R = np.array([[c, -s], [s, c]])
        # search grids: p_A = q + t with q = R (p_B - cb) + cd
        t_s = cd - R @ cb + np.array([tu, tv], float)
        # one peak per basin: compared by where B's centre lands (cd + t), not by the
        # translation of B's pixel origin, which swings with the rotation
        centre = np.array([tu, tv], float)
        if any(abs(np.angle(np.exp(1j * (theta - th)))) < np.deg2rad(p.min_separation_deg)
               and np.hypot(*(centre - cc)) < p.min_separation for th, cc in chosen):
            continue
        chosen.append((theta, centre))
        # search-grid pixels -> input-grid pixels: u_in = (u_s + 0.5) / f - 0.5
        t_in = (t_s + 0.5 - R @ np.full(2, 0.5)) / factor - 0.5 + R @ np.full(2, 0.5)
        out.append(CorrelationPeak(theta, float(t_in[0]), float(t_in[1]), score))
        if len(out) >= p.candidates:
            break
    return out
