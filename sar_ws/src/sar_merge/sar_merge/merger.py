"""Public map-merging API: align map B to map A (dissertation 4.2, fig. 4.13).

Pipeline: rescale both grids to a common (the coarser) resolution; render them (render.py);
intensity keypoints (SIFT, 4.2.1) and/or area keypoints (connected components, 4.2.2);
RANSAC over both kinds of hypotheses with least-squares refinement (4.2.3); trimmed ICP on
occupied cells; chance-corrected agreement check of every candidate (verification.py); reject
when the best candidate fails, or when a clearly different candidate explains the maps almost
as well (symmetric or repetitive places: an ambiguous merge is not published).

The result maps a point of B's frame into A's frame, p_A = R(theta) p_B + (x, y), with the
frames defined by the GridMeta origins (as map_server YAML origins define them).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace

import numpy as np

from sar_common.grid import GridMeta
from sar_merge.area_keypoints import extract_components, match_components
from sar_merge.correlation_search import CorrelationParams, correlation_candidates
from sar_merge.geometry import matrix_to_xytheta, pixel_to_frame_transform
from sar_merge.icp_refine import NearestOccupied, icp_rigid
from sar_merge.intensity_keypoints import detect_sift, match_ratio
from sar_merge.ransac import (
    AREA,
    INTENSITY,
    Correspondences,
    Hypothesis,
    RansacParams,
    empty_correspondences,
    ransac_rigid,
)
from sar_merge.render import downsample_grid, obstacle_mask, render_intensity, rescale_grid
from sar_merge.verification import MapAgreement, VerificationParams

KEYPOINT_MODES = ("hybrid", "sift", "area")


class MergeInputError(ValueError):
    """The grids or parameters given to the merger are malformed."""


@dataclass(frozen=True)
class MergeParams:
    """Every tunable of the merger (units in brackets). Defaults are not tuned to one world;
    ``./sar bench merge`` measures them over densities, overlaps and noise levels.

    Attributes:
        keypoints: "hybrid" (both kinds, the dissertation's method), "sift" or "area".
        unknown_as: how unknown cells are rendered for SIFT, "free", "grey" or "both"
            (SIFT on each rendering, matches pooled).
        blur_sigma: Gaussian blur before SIFT [cells].
        sift_max_features: SIFT keypoints kept per map.
        sift_contrast: DoG contrast threshold (4.2.1 uses 0.02).
        sift_ratio: Lowe ratio for descriptor matches.
        sift_second_ratio: > 0 keeps the two nearest candidates of keypoints failing the
            ratio test when d1 < this * d2 (repetitive places); 0 = off.
        occupied_threshold: occupancy from which a cell is an obstacle [percent].
        free_threshold: occupancy below which a known cell is free [percent].
        area_binarisation: "occupied" (threshold, as in 4.2.2) or "filled" (enclosed
            not-free regions become solid blobs, see ``render.obstacle_mask``).
        area_min: smallest component used as an area keypoint [cells at working resolution].
        area_max_ratio: largest allowed area ratio of matched components.
        area_max_shape: largest shape-descriptor distance of matched components.
        area_candidates: candidate A components per B component.
        area_min_eccentricity: components rounder than this give no one-point hypothesis.
        ransac: RANSAC thresholds (pixels at working resolution).
        icp: refine on occupied cells with ICP.
        icp_max_distance: ICP pair trimming distance [cells].
        icp_iterations: ICP rounds.
        verification: map-agreement thresholds.
        ambiguity_ratio: reject if a distinct runner-up that passes verification reaches this
            share of the best candidate's evidence (kappa x occupied overlap cells) ...
        ambiguity_kappa_margin: ... and its kappa is within this margin of the best's.
        consistent_rival_ratio: also ambiguous: a rival with at least this share of the
            evidence ...
        consistent_rival_margin: ... whose kappa is within this (small) margin of the best's.
        symmetry_step_deg: before accepting, B is also tried rotated about the overlap's
            centre in steps of this angle [deg] (0 = off): in a symmetric place (a hexagonal
            arena, a square room) one of these explains the maps as well and the merge is
            rejected as ambiguous even if RANSAC never proposed the rival.
        max_candidates: RANSAC candidates verified.
        correlation: in "hybrid" mode, when no RANSAC candidate passes verification, also
            search rotation x translation exhaustively by map correlation
            (correlation_search.py) and verify its best peaks like RANSAC's candidates; on
            missions' SLAM maps (one-cell walls, unknown obstacle interiors) keypoint
            matches are often too few for RANSAC.
        correlation_params: settings of that search.
        max_work_dim: keypoints and RANSAC run on grids shrunk to at most this many cells
            per side (walls kept, ``render.downsample_grid``); ICP and the final check use
            full resolution.
        seed: seed of the RANSAC / ICP generator (runs repeat exactly).
    """

    keypoints: str = "hybrid"
    unknown_as: str = "free"
    blur_sigma: float = 1.0
    sift_max_features: int = 800
    sift_contrast: float = 0.02
    sift_ratio: float = 0.85
    sift_second_ratio: float = 0.0
    occupied_threshold: int = 65
    free_threshold: int = 25
    area_binarisation: str = "filled"
    area_min: int = 6
    area_max_ratio: float = 1.6
    area_max_shape: float = 1.2
    area_candidates: int = 3
    area_min_eccentricity: float = 0.25
    ransac: RansacParams = field(default_factory=RansacParams)
    icp: bool = True
    icp_max_distance: float = 3.0
    icp_iterations: int = 15
    verification: VerificationParams = field(default_factory=VerificationParams)
    ambiguity_ratio: float = 0.5
    ambiguity_kappa_margin: float = 0.15
    consistent_rival_ratio: float = 0.2
    consistent_rival_margin: float = 0.05
    symmetry_step_deg: float = 30.0
    max_candidates: int = 10
    correlation: bool = True
    correlation_params: CorrelationParams = field(default_factory=CorrelationParams)
    max_work_dim: int = 256
    seed: int = 0

    def __post_init__(self) -> None:
        if self.keypoints not in KEYPOINT_MODES:
            raise MergeInputError(
                f"keypoints must be one of {KEYPOINT_MODES}, got {self.keypoints!r}")
        if self.unknown_as not in ("free", "grey", "both"):
            raise MergeInputError(
                f"unknown_as must be 'free', 'grey' or 'both', got {self.unknown_as!r}")
        if not 0.0 < self.ambiguity_ratio <= 1.0:
            raise MergeInputError(f"ambiguity_ratio must be in (0, 1], got {self.ambiguity_ratio}")


@dataclass
class MergeResult:
    """Outcome of :func:`estimate_transform`.

    Attributes:
        accepted: whether the transform may be used.
        x, y: translation [m]; theta: rotation [rad]; p_A = R(theta) p_B + (x, y).
        confidence: 0..1, the verification kappa of the chosen transform.
        inliers: RANSAC inliers supporting it.
        method: "sift", "area" or "hybrid" (which keypoint kinds supported it), or
            "correlation" (the exhaustive search found it).
        reason: why it was rejected ("" if accepted).
        seconds: wall time of the estimate [s].
        details: diagnostics (overlap, runner-up kappa, matches for drawing).
    """

    accepted: bool
    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0
    confidence: float = 0.0
    inliers: int = 0
    method: str = ""
    reason: str = ""
    seconds: float = 0.0
    details: dict = field(default_factory=dict)

    def summary(self) -> dict:
        """The JSON-able fields of the offline tool's last line."""
        return {"accepted": bool(self.accepted), "x": round(float(self.x), 6),
                "y": round(float(self.y), 6), "theta": round(float(self.theta), 6),
                "confidence": round(float(self.confidence), 4), "inliers": int(self.inliers),
                "method": self.method, "seconds": round(float(self.seconds), 4),
                **({"reason": self.reason} if self.reason else {})}


def _check_grid(name: str, occ: np.ndarray, meta: GridMeta) -> np.ndarray:
    occ = np.asarray(occ)
    if occ.ndim != 2 or occ.size == 0:
        raise MergeInputError(f"map {name} must be a non-empty 2-D grid, got shape {occ.shape}")
    if not (np.isfinite(meta.resolution) and meta.resolution > 0):
        raise MergeInputError(f"map {name}: resolution must be > 0, got {meta.resolution}")
    if not all(np.isfinite(v) for v in (meta.origin_x, meta.origin_y, meta.origin_yaw)):
        raise MergeInputError(f"map {name}: origin must be finite")
    if occ.min() < -1 or occ.max() > 100:
        raise MergeInputError(f"map {name}: occupancy values must be -1 or 0..100")
    return occ.astype(np.int8, copy=False)


def _usable(name: str, occ: np.ndarray, params: MergeParams) -> str:
    """Reason why a grid cannot be merged, or ""."""
    known = int((occ >= 0).sum())
    if known == 0:
        return f"map {name} is empty (all cells unknown)"
    if known < params.verification.min_overlap_cells:
        return f"map {name} has only {known} known cells"
    if not (occ >= params.occupied_threshold).any():
        return f"map {name} has no occupied cells (no features to match)"
    return ""


def _intensity_correspondences(img_a, img_b, known_a, known_b, params: MergeParams
                               ) -> Correspondences:
    fa = detect_sift(img_a, None, params.sift_max_features, params.sift_contrast)
    fb = detect_sift(img_b, None, params.sift_max_features, params.sift_contrast)
    ia, ib, sc = match_ratio(fa, fb, params.sift_ratio, params.ransac.pair_pool * 2,
                             params.sift_second_ratio)
    n = ia.size
    nan = np.full(n, np.nan)
    return Correspondences(fa.points[ia], fb.points[ib], np.full(n, INTENSITY), sc, nan, nan,
                           np.zeros(n, bool), np.zeros(n, bool))


def _area_correspondences(occ_a, occ_b, params: MergeParams) -> Correspondences:
    def mask(occ):
        return obstacle_mask(occ, params.area_binarisation, params.occupied_threshold,
                             params.free_threshold)

    fa = extract_components(mask(occ_a), params.area_min)
    fb = extract_components(mask(occ_b), params.area_min)
    ia, ib, sc = match_components(fa, fb, params.area_max_ratio, params.area_max_shape,
                                  params.area_candidates)
    if ia.size == 0:
        return empty_correspondences()
    orientable = ((fa.eccentricity[ia] >= params.area_min_eccentricity)
                  & (fb.eccentricity[ib] >= params.area_min_eccentricity))
    return Correspondences(fa.centroids[ia], fb.centroids[ib], np.full(ia.size, AREA), sc,
                           fa.angles[ia], fb.angles[ib], orientable,
                           fa.flip_ambiguous[ia] | fb.flip_ambiguous[ib])


def _occupied_points(occ: np.ndarray, threshold: int) -> np.ndarray:
    rows, cols = np.nonzero(occ >= threshold)
    return np.column_stack([cols, rows]).astype(float)


def _distinct(H1: np.ndarray, H2: np.ndarray, params: MergeParams,
              centre: np.ndarray | None = None) -> bool:
    """Whether two pixel transforms place B differently: rotation apart by the RANSAC
    threshold, or B's ``centre`` (pixels; default the pixel origin) moved by the translation
    threshold. Measured at B's centre, a 1 degree difference is not mistaken for a shift of
    the grid corner far from the map's content."""
    dth = abs(np.arctan2(H1[1, 0], H1[0, 0]) - np.arctan2(H2[1, 0], H2[0, 0]))
    dth = min(dth, 2 * np.pi - dth)
    c = np.zeros(2) if centre is None else np.asarray(centre, float)
    dt = np.hypot(*((H1[:2, :2] - H2[:2, :2]) @ c + H1[:2, 2] - H2[:2, 2]))
    return dth >= params.ransac.distinct_rotation or dt >= params.ransac.distinct_translation


def _translation_vote(corr: Correspondences, theta: float, tol: float) -> np.ndarray | None:
    """For a fixed rotation, the translation most correspondences agree on (a Hough vote
    over t_i = a_i - R b_i in bins of ``tol`` pixels), or None without 3 votes."""
    if len(corr) < 3:
        return None
    c, s = np.cos(theta), np.sin(theta)
    t = corr.pts_a - corr.pts_b @ np.array([[c, -s], [s, c]]).T
    keys = np.floor(t / tol).astype(np.int64)
    _, inv, counts = np.unique(keys, axis=0, return_inverse=True, return_counts=True)
    best = int(np.argmax(counts))
    if counts[best] < 3:
        return None
    tt = np.median(t[inv.ravel() == best], axis=0)
    return np.array([[c, -s, tt[0]], [s, c, tt[1]], [0.0, 0.0, 1.0]])


def _symmetric_rival(best_H, wa, pts_b, nearest_a: NearestOccupied, agreement: MapAgreement,
                     params: MergeParams, rng: np.random.Generator,
                     corr: Correspondences | None = None):
    """The strongest distinct alternative among rotations of the best transform by multiples
    of ``symmetry_step_deg``: each rotation is tried about the overlap's centre and with the
    translation the keypoint correspondences vote for, then refined by ICP and verified.
    Returns (Verification, H, None) or None."""
    moved = pts_b @ best_H[:2, :2].T + best_H[:2, 2]
    u = np.rint(moved[:, 0]).astype(np.int64)
    v = np.rint(moved[:, 1]).astype(np.int64)
    inside = (u >= 0) & (u < wa.shape[1]) & (v >= 0) & (v < wa.shape[0])
    inside[inside] &= wa[v[inside], u[inside]] >= 0
    if inside.sum() < 3:
        return None
    c = moved[inside].mean(axis=0)
    best = None
    for phi in np.deg2rad(np.arange(params.symmetry_step_deg, 360.0 - 1e-6,
                                    params.symmetry_step_deg)):
        cs, sn = np.cos(phi), np.sin(phi)
        Rc = np.array([[cs, -sn, c[0] - cs * c[0] + sn * c[1]],
                       [sn, cs, c[1] - sn * c[0] - cs * c[1]], [0.0, 0.0, 1.0]])
        starts = [Rc @ best_H]
        if corr is not None:
            theta = float(np.arctan2(best_H[1, 0], best_H[0, 0])) + phi
            Hv = _translation_vote(corr, theta, params.ransac.inlier_tolerance)
            if Hv is not None:
                starts.append(Hv)
        for H in starts:
            if params.icp:
                H = icp_rigid(nearest_a, pts_b, H, rng, 2.0 * params.icp_max_distance,
                              max(4, params.icp_iterations // 2), max_points=1000).H
            if not _distinct(H, best_H, params, pts_b.mean(axis=0)):
                continue
            ver = agreement.score(H)
            if ver.kappa >= params.verification.min_kappa and (
                    best is None or ver.evidence > best[0].evidence):
                best = (ver, H, None)
    return best


def _coarse_to_fine(scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Pixel maps between a coarse grid (``scale`` coarse cells per fine cell) and the fine
    one, both with the same corner origin: u_f = (u_c + 0.5) / scale - 0.5."""
    C2F = np.array([[1 / scale, 0, 0.5 / scale - 0.5], [0, 1 / scale, 0.5 / scale - 0.5],
                    [0, 0, 1.0]])
    return C2F, np.linalg.inv(C2F)


CROP_MARGIN = 4   # cells of unknown kept around the known bounding box


def _crop_to_known(grid: np.ndarray, meta: GridMeta, resolution: float
                   ) -> tuple[np.ndarray, GridMeta, tuple[int, int]]:
    """The grid cut to the bounding box of its known cells (plus CROP_MARGIN), the meta of
    the cut grid (same frame: the origin moves to the cut's corner) and (row0, col0)."""
    import dataclasses

    rows = np.flatnonzero((grid >= 0).any(axis=1))
    cols = np.flatnonzero((grid >= 0).any(axis=0))
    if rows.size == 0:
        return grid, meta, (0, 0)
    r0, r1 = max(0, rows[0] - CROP_MARGIN), min(grid.shape[0], rows[-1] + 1 + CROP_MARGIN)
    c0, c1 = max(0, cols[0] - CROP_MARGIN), min(grid.shape[1], cols[-1] + 1 + CROP_MARGIN)
    if (r0, c0, r1, c1) == (0, 0) + grid.shape:
        return grid, meta, (0, 0)
    c, s = np.cos(meta.origin_yaw), np.sin(meta.origin_yaw)
    dx, dy = c0 * resolution, r0 * resolution
    cut = dataclasses.replace(meta, origin_x=meta.origin_x + c * dx - s * dy,
                              origin_y=meta.origin_y + s * dx + c * dy)
    return np.ascontiguousarray(grid[r0:r1, c0:c1]), cut, (int(r0), int(c0))


def estimate_transform(grid_a: np.ndarray, meta_a: GridMeta, grid_b: np.ndarray,
                       meta_b: GridMeta, params: MergeParams | None = None) -> MergeResult:
    """Estimate the rigid transform taking B's frame into A's (p_A = R p_B + t).

    Keypoints, RANSAC and the choice among candidates run on a coarse copy of the grids
    (at most ``max_work_dim`` cells per side); ICP and the final verification run at the
    coarser of the two input resolutions, so accuracy is that of the maps, runtime bounded.

    Args:
        grid_a, grid_b: int8 occupancy grids (-1 unknown, 0..100), grid convention.
        meta_a, meta_b: their resolutions and origins; resolutions may differ.
        params: tunables (default :class:`MergeParams`).

    Returns:
        MergeResult; ``accepted`` False with ``reason`` for empty or all-unknown maps, maps
        without obstacles, no overlap, disagreeing or ambiguous alignments.

    Raises:
        MergeInputError: malformed grids (not 2-D, values outside -1..100, bad resolution).
    """
    t0 = time.perf_counter()
    params = params or MergeParams()
    occ_a = _check_grid("A", grid_a, meta_a)
    occ_b = _check_grid("B", grid_b, meta_b)

    def done(res: MergeResult) -> MergeResult:
        res.seconds = time.perf_counter() - t0
        return res

    res = max(meta_a.resolution, meta_b.resolution)  # work at the coarser resolution
    wa = rescale_grid(occ_a, meta_a.resolution / res)
    wb = rescale_grid(occ_b, meta_b.resolution / res)
    for name, g in (("A", wa), ("B", wb)):
        why = _usable(name, g, params)
        if why:
            return done(MergeResult(False, reason=why))
    # Only the known part of a map carries evidence: crop each to its known bounding box
    # (the frame is kept through the origin), so a small explored area on a large canvas is
    # not shrunk to a few cells by max_work_dim.
    wa, meta_a, crop_a = _crop_to_known(wa, meta_a, res)
    wb, meta_b, crop_b = _crop_to_known(wb, meta_b, res)
    scale = min(1.0, params.max_work_dim / max(wa.shape + wb.shape))
    ca = downsample_grid(wa, scale, params.occupied_threshold, params.free_threshold)
    cb = downsample_grid(wb, scale, params.occupied_threshold, params.free_threshold)
    rng = np.random.default_rng(params.seed)
    parts = []
    if params.keypoints in ("hybrid", "sift"):
        # "both": SIFT on either rendering, correspondences pooled (free-rendered images see
        # obstacles only; grey-rendered ones also the explored region's shape, which
        # survives range noise better but is more symmetric)
        modes = ("free", "grey") if params.unknown_as == "both" else (params.unknown_as,)
        for mode in modes:
            img_a = render_intensity(ca, mode, params.blur_sigma,
                                     params.occupied_threshold, params.free_threshold)
            img_b = render_intensity(cb, mode, params.blur_sigma,
                                     params.occupied_threshold, params.free_threshold)
            parts.append(_intensity_correspondences(img_a, img_b, ca >= 0, cb >= 0, params))
    if params.keypoints in ("hybrid", "area"):
        parts.append(_area_correspondences(ca, cb, params))
    corr = Correspondences.concatenate(parts)
    details: dict = {"n_intensity": int((corr.kind == INTENSITY).sum()),
                     "n_area": int((corr.kind == AREA).sum()), "resolution": res,
                     "work_scale": scale, "corr": corr, "crop_a": crop_a, "crop_b": crop_b}
    hyps = ransac_rigid(corr, params.ransac, rng, use_two_point=True,
                        use_one_area=params.keypoints != "sift") if len(corr) else []
    hyps = hyps[: params.max_candidates]
    # coarse stage: refine, verify and compare the candidates
    cver = MapAgreement(ca, cb, params.verification) if scale < 1.0 else None
    fver = MapAgreement(wa, wb, params.verification)
    agreement = cver or fver
    pts_cb = _occupied_points(cb, params.occupied_threshold)
    near_ca = NearestOccupied(ca >= params.occupied_threshold, ca >= 0)

    def refine_and_score(candidates: list[Hypothesis]) -> list:
        out = []
        for h in candidates:
            H = h.matrix()
            if params.icp:
                H = icp_rigid(near_ca, pts_cb, H, rng, params.icp_max_distance,
                              params.icp_iterations, max_points=2000).H
            out.append((agreement.score(H), H, h))
        return out

    scored = refine_and_score(hyps)
    if (params.correlation and params.keypoints == "hybrid"
            and not any(s[0].accepted for s in scored)):
        # keypoints gave no verified candidate (the usual case on missions' SLAM maps): add
        # the exhaustive search's peaks; they also compete as rivals in the ambiguity test
        scored += refine_and_score([
            Hypothesis(pk.theta, pk.tx, pk.ty, pk.score, source="correlation")
            for pk in correlation_candidates(ca, cb, params.correlation_params,
                                             params.occupied_threshold,
                                             params.free_threshold)])
    if not scored:
        why = ("no keypoint correspondences" if len(corr) < 1
               else "RANSAC found no consistent transform")
        return done(MergeResult(False, reason=why, details=details))
    # Rank by evidence among candidates that pass; a failing candidate only leads if none pass.
    scored.sort(key=lambda s: (not s[0].accepted, -s[0].evidence))
    best_v, best_H, best_h = scored[0]
    rivals = [s for s in scored[1:] if s[0].kappa >= params.verification.min_kappa
              and _distinct(s[1], best_H, params, pts_cb.mean(axis=0))]
    # the rival that comes closest to making the merge ambiguous (highest kappa-weighted
    # evidence is first in the list already; prefer an equally consistent one if present)
    runner = max(rivals, key=lambda s: (s[0].kappa >= best_v.kappa
                                        - params.consistent_rival_margin, s[0].evidence),
                 default=None)
    if best_v.accepted and params.symmetry_step_deg > 0:
        sym = _symmetric_rival(best_H, ca, pts_cb, near_ca, agreement, params, rng, corr)
        if sym is not None and (runner is None or sym[0].evidence > runner[0].evidence
                                or sym[0].kappa > runner[0].kappa):
            runner = sym
    # fine stage: ICP and verification at full resolution
    if scale < 1.0:
        C2F, F2C = _coarse_to_fine(scale)
        best_H = C2F @ best_H @ F2C
        if params.icp:
            near_wa = NearestOccupied(wa >= params.occupied_threshold, wa >= 0)
            best_H = icp_rigid(near_wa, _occupied_points(wb, params.occupied_threshold),
                               best_H, rng, params.icp_max_distance / scale,
                               params.icp_iterations).H
        best_v = fver.score(best_H)
    details.update({"kappa": best_v.kappa, "overlap_cells": best_v.overlap_cells,
                    "overlap_fraction": best_v.overlap_fraction, "H_pix": best_H,
                    "inlier_idx": best_h.inliers, "evidence": best_v.evidence,
                    "runner_up_kappa": runner[0].kappa if runner else None,
                    "runner_up_evidence": runner[0].evidence if runner else None,
                    "coarse_kappa": scored[0][0].kappa, "coarse_evidence": scored[0][0].evidence,
                    "candidates": len(scored)})
    inliers = best_h.inliers
    if best_h.source == "correlation" and len(corr):
        # no sample behind it: report the keypoint matches the chosen transform explains
        Hc = scored[0][1]
        resid = np.hypot(*(corr.pts_b @ Hc[:2, :2].T + Hc[:2, 2] - corr.pts_a).T)
        inliers = np.nonzero(resid < params.ransac.inlier_tolerance)[0]
        details["inlier_idx"] = inliers
    T = pixel_to_frame_transform(best_H, meta_a, meta_b, res)
    x, y, theta = matrix_to_xytheta(T)
    src = best_h.source
    method = "correlation" if src == "correlation" else (
        params.keypoints if params.keypoints != "hybrid" else (
            "hybrid" if src == "mixed" else ("area" if src == "area" else "sift")))
    out = MergeResult(False, x, y, theta, float(np.clip(best_v.kappa, 0.0, 1.0)),
                      int(inliers.size), method, "", 0.0, details)
    if not best_v.accepted:
        out.reason = best_v.reason
        return done(out)
    coarse_best = scored[0][0]
    strong_rival = runner is not None and (
        runner[0].evidence >= params.ambiguity_ratio * coarse_best.evidence
        and runner[0].kappa >= coarse_best.kappa - params.ambiguity_kappa_margin)
    # an equally consistent placement with less overlap: the symmetric-arena case, where the
    # larger (wrong) overlap fits perfectly too
    consistent_rival = runner is not None and (
        runner[0].evidence >= params.consistent_rival_ratio * coarse_best.evidence
        and runner[0].kappa >= coarse_best.kappa - params.consistent_rival_margin)
    if strong_rival or consistent_rival:
        Hr = runner[1]
        if scale < 1.0:
            Hr = C2F @ Hr @ F2C
        rx, ry, rth = matrix_to_xytheta(pixel_to_frame_transform(Hr, meta_a, meta_b, res))
        out.reason = (f"ambiguous: a different transform ({rx:.2f}, {ry:.2f}, "
                      f"{np.rad2deg(rth):.1f} deg) explains the maps almost as well (evidence "
                      f"{runner[0].evidence:.0f} vs {coarse_best.evidence:.0f})")
        return done(out)
    out.accepted = True
    return done(out)


def with_keypoints(params: MergeParams, keypoints: str) -> MergeParams:
    """A copy of ``params`` restricted to one keypoint kind (for comparisons)."""
    return replace(params, keypoints=keypoints)
