"""RANSAC over intensity and area correspondences, least-squares refinement (dissertation 4.2.3).

Hypotheses come from two point correspondences (intensity or area centroids; eqs. 4.44-4.46)
or from one area correspondence (theta = difference of component orientations, t = centroid
offset after rotation). Unlike the dissertation's plain "minimum Euclidean error", each
hypothesis is scored with a truncated quadratic (MSAC) over all correspondences, so outliers
cost a constant instead of dominating the sum. Two-point samples are drawn only among pairs
whose separation agrees in both maps (a rigid transform preserves distances), which raises the
chance that a sample is all-inlier from p^2 to roughly p. The best distinct hypotheses are
refined by weighted least squares on their inliers (Kabsch without scale) and returned for
verification.

All coordinates are pixels of the two working images (same resolution); the transform maps
B's pixels into A's: p_A = R(theta) p_B + t.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

INTENSITY = 0
AREA = 1


@dataclass(frozen=True)
class Correspondences:
    """Putative matches B -> A.

    Attributes:
        pts_a, pts_b: (N, 2) pixel coordinates.
        kind: (N,) INTENSITY or AREA.
        weight: (N,) match quality in (0, 1].
        ang_a, ang_b: (N,) orientations (rad) of area matches (NaN for intensity matches).
        orientable: (N,) area matches elongated enough for a one-correspondence hypothesis.
        flip_ambiguous: (N,) area matches whose direction may be off by 180 degrees.
    """

    pts_a: np.ndarray
    pts_b: np.ndarray
    kind: np.ndarray
    weight: np.ndarray
    ang_a: np.ndarray
    ang_b: np.ndarray
    orientable: np.ndarray
    flip_ambiguous: np.ndarray

    def __len__(self) -> int:
        return int(self.pts_a.shape[0])

    @staticmethod
    def concatenate(parts: list[Correspondences]) -> Correspondences:
        parts = [p for p in parts if len(p)]
        if not parts:
            return empty_correspondences()
        return Correspondences(*[np.concatenate([getattr(p, f) for p in parts])
                                 for f in Correspondences.__dataclass_fields__])


def empty_correspondences() -> Correspondences:
    z = np.zeros(0)
    return Correspondences(np.zeros((0, 2)), np.zeros((0, 2)), np.zeros(0, int), z, z, z,
                           np.zeros(0, bool), np.zeros(0, bool))


@dataclass(frozen=True)
class RansacParams:
    """Attributes:
        iterations: two-point hypotheses drawn (cap).
        inlier_tolerance: residual (pixels) below which a correspondence is an inlier.
        length_tolerance: allowed difference (pixels) of a pair's separation in A and B.
        min_separation: two-point samples closer than this (pixels) are too unstable.
        pair_pool: at most this many best correspondences enter the pair pre-filter.
        top_k: distinct best hypotheses returned.
        distinct_translation: hypotheses closer than this (pixels) and ...
        distinct_rotation: ... this (rad) count as the same.
        min_inliers: hypotheses with fewer inliers are dropped.
    """

    iterations: int = 3000
    inlier_tolerance: float = 3.0
    length_tolerance: float = 3.0
    min_separation: float = 8.0
    pair_pool: int = 400
    top_k: int = 10
    distinct_translation: float = 6.0
    distinct_rotation: float = np.deg2rad(4.0)
    min_inliers: int = 3


@dataclass
class Hypothesis:
    """A rigid pixel transform with its support.

    Attributes:
        theta: rotation (rad); tx, ty: translation (pixels).
        score: MSAC score (sum of weighted truncated quadratic support).
        inliers: indices of inlier correspondences.
        source: "intensity", "area" or "mixed" (which kinds supplied the inliers).
    """

    theta: float
    tx: float
    ty: float
    score: float
    inliers: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    source: str = ""

    def matrix(self) -> np.ndarray:
        c, s = np.cos(self.theta), np.sin(self.theta)
        return np.array([[c, -s, self.tx], [s, c, self.ty], [0.0, 0.0, 1.0]])


def two_point_hypotheses(a1: np.ndarray, a2: np.ndarray, b1: np.ndarray, b2: np.ndarray
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eqs. 4.44-4.46, vectorised over rows: theta and t from two correspondences.

    With alpha = x'1 - x'2, beta = x1 - x2, gamma = y'1 - y'2, sigma = y1 - y2 (primes: map A):
    theta = atan2(beta gamma - alpha sigma, alpha beta + sigma gamma) (4.44, the quadrant-safe
    form), tx = x'1 - cos(theta) x1 + sin(theta) y1 (4.45), ty = y'1 - sin(theta) x1 -
    cos(theta) y1 (4.46).
    """
    alpha = a1[:, 0] - a2[:, 0]
    gamma = a1[:, 1] - a2[:, 1]
    beta = b1[:, 0] - b2[:, 0]
    sigma = b1[:, 1] - b2[:, 1]
    theta = np.arctan2(beta * gamma - alpha * sigma, alpha * beta + sigma * gamma)
    c, s = np.cos(theta), np.sin(theta)
    tx = a1[:, 0] - c * b1[:, 0] + s * b1[:, 1]
    ty = a1[:, 1] - s * b1[:, 0] - c * b1[:, 1]
    return theta, tx, ty


def one_area_hypotheses(corr: Correspondences) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One area correspondence: theta = orientation difference, t = c_A - R c_B (4.2.3).

    Ambiguous directions add the hypothesis rotated by a further 180 degrees.
    """
    idx = np.nonzero((corr.kind == AREA) & corr.orientable)[0]
    if idx.size == 0:
        z = np.zeros(0)
        return z, z, z
    th = corr.ang_a[idx] - corr.ang_b[idx]
    amb = corr.flip_ambiguous[idx]
    th = np.concatenate([th, th[amb] + np.pi])
    src = np.concatenate([idx, idx[amb]])
    c, s = np.cos(th), np.sin(th)
    pb, pa = corr.pts_b[src], corr.pts_a[src]
    tx = pa[:, 0] - (c * pb[:, 0] - s * pb[:, 1])
    ty = pa[:, 1] - (s * pb[:, 0] + c * pb[:, 1])
    return th, tx, ty


def score_hypotheses(corr: Correspondences, theta: np.ndarray, tx: np.ndarray, ty: np.ndarray,
                     tol: float, chunk: int = 512) -> np.ndarray:
    """MSAC score of each hypothesis: sum_i max(0, 1 - r_i^2 / tol^2).

    Match quality is not used as a weight: descriptor similarity says little about whether a
    match is geometrically right, and weighting lets confident junk outvote true matches."""
    out = np.empty(theta.size)
    pb, pa = corr.pts_b, corr.pts_a
    for s0 in range(0, theta.size, chunk):
        sl = slice(s0, s0 + chunk)
        c, s = np.cos(theta[sl])[:, None], np.sin(theta[sl])[:, None]
        rx = c * pb[None, :, 0] - s * pb[None, :, 1] + tx[sl, None] - pa[None, :, 0]
        ry = s * pb[None, :, 0] + c * pb[None, :, 1] + ty[sl, None] - pa[None, :, 1]
        r2 = rx * rx + ry * ry
        out[sl] = np.maximum(0.0, 1.0 - r2 / tol ** 2).sum(axis=1)
    return out


def residuals(corr: Correspondences, H: np.ndarray) -> np.ndarray:
    """Euclidean residuals (pixels) of every correspondence under pixel transform H."""
    pb = corr.pts_b @ H[:2, :2].T + H[:2, 2]
    return np.linalg.norm(pb - corr.pts_a, axis=1)


def kabsch_2d(pb: np.ndarray, pa: np.ndarray, w: np.ndarray | None = None
              ) -> tuple[float, float, float]:
    """Weighted least-squares rigid fit (no scale): argmin sum w |R pb + t - pa|^2.

    Returns:
        (theta, tx, ty).
    """
    w = np.ones(len(pb)) if w is None else np.asarray(w, float)
    ws = w.sum()
    cb = (w[:, None] * pb).sum(0) / ws
    ca = (w[:, None] * pa).sum(0) / ws
    qb, qa = pb - cb, pa - ca
    # closed form for 2-D: theta = atan2(sum w (qb x qa), sum w (qb . qa))
    sxy = (w * (qb[:, 0] * qa[:, 1] - qb[:, 1] * qa[:, 0])).sum()
    sdot = (w * (qb[:, 0] * qa[:, 0] + qb[:, 1] * qa[:, 1])).sum()
    theta = float(np.arctan2(sxy, sdot))
    c, s = np.cos(theta), np.sin(theta)
    t = ca - np.array([c * cb[0] - s * cb[1], s * cb[0] + c * cb[1]])
    return theta, float(t[0]), float(t[1])


def _consistent_pairs(corr: Correspondences, params: RansacParams,
                      rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j) whose separations agree in both maps, sampled up to the budget."""
    # Balanced pool: the best matches of each kind, so one kind cannot crowd out the other.
    kinds = np.unique(corr.kind)
    per_kind = max(2, params.pair_pool // max(len(kinds), 1))
    order = np.concatenate([
        idx[np.argsort(-corr.weight[idx], kind="stable")[:per_kind]]
        for idx in (np.nonzero(corr.kind == k)[0] for k in kinds)])
    n = order.size
    if n < 2:
        z = np.zeros(0, int)
        return z, z
    pa, pb = corr.pts_a[order], corr.pts_b[order]
    i, j = np.triu_indices(n, k=1)
    da = np.linalg.norm(pa[i] - pa[j], axis=1)
    db = np.linalg.norm(pb[i] - pb[j], axis=1)
    ok = (np.abs(da - db) <= params.length_tolerance) & (db >= params.min_separation)
    i, j = i[ok], j[ok]
    if i.size > params.iterations:
        pick = rng.choice(i.size, size=params.iterations, replace=False)
        i, j = i[pick], j[pick]
    return order[i], order[j]


def _distinct(theta: np.ndarray, tx: np.ndarray, ty: np.ndarray, score: np.ndarray,
              params: RansacParams) -> list[int]:
    """Indices of the best hypotheses, greedily suppressing near-duplicates."""
    chosen: list[int] = []
    for k in np.argsort(-score, kind="stable"):
        if score[k] <= 0:
            break
        dup = False
        for c in chosen:
            dth = abs((theta[k] - theta[c] + np.pi) % (2 * np.pi) - np.pi)
            if (dth < params.distinct_rotation
                    and np.hypot(tx[k] - tx[c], ty[k] - ty[c]) < params.distinct_translation):
                dup = True
                break
        if not dup:
            chosen.append(int(k))
            if len(chosen) >= params.top_k * 3:
                break
    return chosen


def refine_on_inliers(corr: Correspondences, H: np.ndarray, tol: float, rounds: int = 3
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Alternate inlier selection and weighted Kabsch; returns (H, inlier indices)."""
    inl = np.nonzero(residuals(corr, H) < tol)[0]
    for _ in range(rounds):
        if inl.size < 2:
            break
        th, tx, ty = kabsch_2d(corr.pts_b[inl], corr.pts_a[inl], corr.weight[inl])
        c, s = np.cos(th), np.sin(th)
        H = np.array([[c, -s, tx], [s, c, ty], [0.0, 0.0, 1.0]])
        new = np.nonzero(residuals(corr, H) < tol)[0]
        if np.array_equal(new, inl):
            break
        inl = new
    return H, inl


def ransac_rigid(corr: Correspondences, params: RansacParams, rng: np.random.Generator,
                 use_two_point: bool = True, use_one_area: bool = True) -> list[Hypothesis]:
    """Run hypothesis generation, MSAC scoring and refinement (4.2.3).

    Args:
        corr: correspondences (any mix of kinds).
        params: thresholds.
        rng: seeded generator (sampling of two-point hypotheses).
        use_two_point: draw hypotheses from pairs of correspondences (eqs. 4.44-4.46).
        use_one_area: draw hypotheses from single oriented area correspondences.

    Returns:
        Up to ``params.top_k`` distinct refined hypotheses, best score first (may be empty).
    """
    thetas, txs, tys = [np.zeros(0)], [np.zeros(0)], [np.zeros(0)]
    if use_two_point and len(corr) >= 2:
        i, j = _consistent_pairs(corr, params, rng)
        if i.size:
            th, tx, ty = two_point_hypotheses(corr.pts_a[i], corr.pts_a[j],
                                              corr.pts_b[i], corr.pts_b[j])
            thetas.append(th)
            txs.append(tx)
            tys.append(ty)
    if use_one_area:
        th, tx, ty = one_area_hypotheses(corr)
        thetas.append(th)
        txs.append(tx)
        tys.append(ty)
    theta, tx, ty = np.concatenate(thetas), np.concatenate(txs), np.concatenate(tys)
    if theta.size == 0:
        return []
    score = score_hypotheses(corr, theta, tx, ty, params.inlier_tolerance)
    out: list[Hypothesis] = []
    for k in _distinct(theta, tx, ty, score, params):
        c, s = np.cos(theta[k]), np.sin(theta[k])
        H = np.array([[c, -s, tx[k]], [s, c, ty[k]], [0.0, 0.0, 1.0]])
        H, inl = refine_on_inliers(corr, H, params.inlier_tolerance)
        if inl.size < params.min_inliers:
            continue
        kinds = set(corr.kind[inl].tolist())
        source = "mixed" if len(kinds) > 1 else ("area" if AREA in kinds else "intensity")
        th_r = float(np.arctan2(H[1, 0], H[0, 0]))
        sc = float(score_hypotheses(corr, np.array([th_r]), np.array([H[0, 2]]),
                                    np.array([H[1, 2]]), params.inlier_tolerance)[0])
        out.append(Hypothesis(th_r, float(H[0, 2]), float(H[1, 2]), sc, inl, source))
    # refinement can make two hypotheses converge: suppress duplicates again
    out.sort(key=lambda h: -h.score)
    final: list[Hypothesis] = []
    for h in out:
        if all(abs((h.theta - f.theta + np.pi) % (2 * np.pi) - np.pi) >= params.distinct_rotation
               or np.hypot(h.tx - f.tx, h.ty - f.ty) >= params.distinct_translation
               for f in final):
            final.append(h)
        if len(final) >= params.top_k:
            break
    return final
