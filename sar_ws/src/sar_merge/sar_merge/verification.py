"""Verification of a candidate alignment by map agreement (before fusion, 4.2.4).

RANSAC can be fooled by repeated structure; a wrong merge must be rejected, not published. So
map B is warped into A with the candidate transform and the two maps are compared where both
are known. Each known cell is either occupied or free; agreement is counted with a tolerance
of a cell or so (SLAM maps of two robots never coincide exactly): a cell of B that is occupied
agrees when A has an occupied cell within the tolerance, and likewise for free cells. Raw
agreement depends on how cluttered the map is (in a dense rubble field almost any placement
puts walls near walls), so it is corrected for chance as Cohen's kappa:
kappa = (p_observed - p_chance) / (1 - p_chance), with p_chance from the class frequencies.
kappa is 1 for perfect agreement and about 0 for an unrelated placement, in any density.
Both directions (B on A, A on B) are scored and averaged.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

UNKNOWN_CODE = 0  # grids are warped as uint8 codes occupancy + 1, so 0 = unknown


@dataclass(frozen=True)
class VerificationParams:
    """Attributes:
        tolerance: distance (cells) within which a matching class counts as agreement.
        min_overlap_cells: fewer cells known in both maps -> "no overlap".
        min_overlap_fraction: overlap / smaller map's known cells below this -> rejected.
        min_occupied: fewer occupied cells inside the overlap -> "no structure to verify".
        min_kappa: chance-corrected agreement needed to accept.
        occupied_threshold, free_threshold: occupancy (percent) classes.
    """

    tolerance: float = 1.5
    min_overlap_cells: int = 400
    min_overlap_fraction: float = 0.08
    min_occupied: int = 30
    min_kappa: float = 0.8
    occupied_threshold: int = 65
    free_threshold: int = 25


@dataclass(frozen=True)
class Verification:
    """Attributes:
        accepted: whether the alignment passed.
        kappa: chance-corrected agreement (-1..1), the merge confidence when clipped to 0..1.
        overlap_cells: cells known in both maps.
        overlap_fraction: overlap_cells / known cells of the smaller map.
        agreement: raw agreement share (0..1).
        reason: why it was rejected ("" if accepted).
        occupied_cells: occupied cells of both maps inside the overlap.
        evidence: kappa^4 * occupied_cells, how much structure the alignment explains (a
            perfect fit of a sliver of wall says little, a big overlap that partly
            contradicts says less than its size); used to rank candidates.
    """

    accepted: bool
    kappa: float
    overlap_cells: int
    overlap_fraction: float
    agreement: float
    reason: str
    occupied_cells: int = 0

    @property
    def evidence(self) -> float:
        # kappa^4: disagreement costs far more than extra overlap earns, so a larger but
        # partly contradicting placement (symmetric or repetitive places) does not outrank
        # a smaller consistent one
        return max(self.kappa, 0.0) ** 4 * self.occupied_cells


def encode(occ: np.ndarray) -> np.ndarray:
    """int8 occupancy -> uint8 code (occupancy + 1, unknown = 0) for OpenCV warps."""
    return (np.asarray(occ).astype(np.int16) + 1).astype(np.uint8)


def decode(code: np.ndarray) -> np.ndarray:
    """Inverse of :func:`encode`."""
    return (np.asarray(code).astype(np.int16) - 1).astype(np.int8)


def warp_grid(occ_b: np.ndarray, H_pix: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Eq. 4.48: warp grid B into a grid of ``shape`` with pixel transform H (B -> target),
    nearest neighbour so occupancy values are never blended; outside B is unknown (-1)."""
    code = cv2.warpAffine(encode(occ_b), np.asarray(H_pix, dtype=np.float64)[:2],
                          (int(shape[1]), int(shape[0])), flags=cv2.INTER_NEAREST,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=UNKNOWN_CODE)
    return decode(code)


def _near(mask: np.ndarray, tol: float) -> np.ndarray:
    """Cells within ``tol`` (cells, Euclidean) of a True cell of ``mask``."""
    if not mask.any():
        return np.zeros_like(mask, dtype=bool)
    dt = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 3)
    return dt <= tol


class MapAgreement:
    """Scores candidate transforms of B against a fixed map A (A's tolerance masks cached)."""

    def __init__(self, occ_a: np.ndarray, occ_b: np.ndarray, params: VerificationParams):
        self.p = params
        self.occ_a = np.asarray(occ_a)
        self.occ_b = np.asarray(occ_b)
        self.known_a = self.occ_a >= 0
        self.occ_mask_a = self.occ_a >= params.occupied_threshold
        self.free_mask_a = self.known_a & (self.occ_a < params.free_threshold)
        self.near_occ_a = _near(self.occ_mask_a, params.tolerance)
        self.near_free_a = _near(self.free_mask_a, params.tolerance)
        self.n_known_b = int((self.occ_b >= 0).sum())

    @staticmethod
    def _kappa(occ_src: np.ndarray, free_src: np.ndarray, near_occ: np.ndarray,
               near_free: np.ndarray, region: np.ndarray) -> tuple[float, float, int]:
        """Directional kappa: classes of `src` cells in `region` vs. the other map's
        tolerance masks. Returns (kappa, observed agreement, cells counted)."""
        so, sf = occ_src & region, free_src & region
        n = int(so.sum() + sf.sum())
        if n == 0:
            return 0.0, 0.0, 0
        po = (float((so & near_occ).sum()) + float((sf & near_free).sum())) / n
        q_occ = so.sum() / n
        q_free = sf.sum() / n
        nr = max(int(region.sum()), 1)
        pe = q_occ * (near_occ & region).sum() / nr + q_free * (near_free & region).sum() / nr
        if pe >= 1.0 - 1e-9:
            return 0.0, po, n
        return float((po - pe) / (1.0 - pe)), po, n

    def score(self, H_pix: np.ndarray) -> Verification:
        """Warp B by H (B pixels -> A pixels) and score agreement where both are known."""
        p = self.p
        wb = warp_grid(self.occ_b, H_pix, self.occ_a.shape)
        known_b = wb >= 0
        both = known_b & self.known_a
        n_both = int(both.sum())
        smaller = max(1, min(int(self.known_a.sum()), self.n_known_b))
        frac = n_both / smaller
        if n_both < p.min_overlap_cells:
            return Verification(False, 0.0, n_both, frac, 0.0,
                                f"no overlap: {n_both} cells known in both maps "
                                f"(need {p.min_overlap_cells})")
        occ_b = wb >= p.occupied_threshold
        free_b = known_b & (wb < p.free_threshold)
        n_occ = int((occ_b & both).sum() + (self.occ_mask_a & both).sum())
        if n_occ < p.min_occupied:
            return Verification(False, 0.0, n_both, frac, 0.0,
                                f"no structure to verify: {n_occ} occupied cells in the "
                                f"overlap (need {p.min_occupied})", n_occ)
        near_occ_b = _near(occ_b, p.tolerance)
        near_free_b = _near(free_b, p.tolerance)
        # agreement is scored only where both maps commit to a class: a cell between the
        # free and occupied thresholds (a SLAM map's partly observed cells, often large
        # areas on real missions) is no evidence, so a free cell of one map over an
        # uncertain cell of the other must not count as a disagreement
        classed = both & (occ_b | free_b) & (self.occ_mask_a | self.free_mask_a)
        k1, a1, n1 = self._kappa(occ_b, free_b, self.near_occ_a, self.near_free_a, classed)
        k2, a2, n2 = self._kappa(self.occ_mask_a, self.free_mask_a, near_occ_b, near_free_b,
                                 classed)
        kappa = (k1 * n1 + k2 * n2) / max(n1 + n2, 1)
        agree = (a1 * n1 + a2 * n2) / max(n1 + n2, 1)
        if frac < p.min_overlap_fraction:
            return Verification(False, kappa, n_both, frac, agree,
                                f"overlap {frac:.1%} of the smaller map is below "
                                f"{p.min_overlap_fraction:.1%}", n_occ)
        if kappa < p.min_kappa:
            return Verification(False, kappa, n_both, frac, agree,
                                f"maps disagree: agreement kappa {kappa:.2f} < {p.min_kappa}",
                                n_occ)
        return Verification(True, kappa, n_both, frac, agree, "", n_occ)
