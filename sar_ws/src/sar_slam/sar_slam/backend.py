"""Optional back end: refine the RBPF's trajectory of every scan (offline, after the filter).

The filter updates only every `linear_update` m / `angular_update` rad; the scans between
updates get the best particle's pose composed with odometry, whose rotation drifts by degrees
on real robots. Most benchmark relations (Kümmerle et al. 2009) are between such scans a few
tenths of a second apart, so their error is the odometry's, not the map's.

The back end (1) builds one map (eqs. 3.14/3.15) from the best particle's path of the keyframe
scans, (2) matches every scan against it on the likelihood field (measurement_model), all scans
at once, by a short rotation sweep and hill climbing, and (3) takes the matched poses of the
scans that matched well ('refine'), or ('graph', use_odometry) optimises a sparse pose graph
over all scans (pose_graph.optimise): calibrated odometry edges between consecutive scans and
the scan-to-map matches. Steps 1-3 repeat `iterations` times, each on the map of the previous
result. Measured (2026-12-18, filter at 10 m range): 'graph' gave Intel 0.036 m / 0.61 deg and
MIT CSAIL 0.037 m / 0.69 deg against 0.030 m / 0.37 deg and 0.033 m / 0.52 deg for 'refine',
so 'refine' is used (by `./sar slam`, after `loop_closure` unless --backend refine).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import cv2
import numpy as np

from sar_common.grid import GridMeta, logodds_to_occupancy
from sar_common.motion import wrap_angle
from sar_slam.inverse_sensor_model import (
    InverseSensorModel,
    ScanRays,
    batch_cell_masks,
    update_logodds,
)
from sar_slam.measurement_model import LikelihoodFieldModel, likelihood_fields, lookup_table
from sar_slam.pose_graph import Edges, optimise
from sar_slam.scan_matcher import climb


@dataclass(frozen=True)
class BackendConfig:
    """Back-end settings.

    Attributes:
        iterations: map-match-optimise rounds.
        keyframe_distance, keyframe_turn: the map is built from the scans moved / turned
            this much (m, rad) since the previous such scan (refine_trajectory's caller
            passes the filter's linear_update / angular_update): every scan at a standstill
            or in slow motion would add its small pose errors and moving people again.
        max_beams: end points per scan used for matching (evenly subsampled).
        rotation_sweep: half-width (rad) of the initial rotation sweep of every scan.
        rotation_steps: candidates of the sweep (odd).
        linear_step, angular_step: initial hill-climbing steps (m, rad).
        match_iterations: hill-climbing iterations.
        min_score_per_beam: mean per-beam log-likelihood gain over "far" below which a
            scan's match is not used (the scan keeps its filter pose).
        wide_sweep: scans below it are matched again over +-wide_sweep rad (0.01 rad
            steps, coarser hill climbing); 0 = no retry.
        likelihood: field of the matching.
        use_odometry: ('graph') instead of taking the matched poses, optimise a pose graph of
            all scans: odometry edges between consecutive scans (gain and noise calibrated
            against the first round's matched steps, calibrate_odometry) and the matches as
            unary edges with their empirical Fisher information (match_information).
        info_gain: factor on that information (the beams' errors are correlated).
        robust: Cauchy scale of both edge kinds (whitened residual units).
        graph_iterations: Gauss-Newton steps per round.
    """

    iterations: int = 2
    keyframe_distance: float = 0.5
    keyframe_turn: float = 0.3
    max_beams: int = 180
    rotation_sweep: float = 0.06
    rotation_steps: int = 13
    linear_step: float = 0.03
    angular_step: float = 0.01
    match_iterations: int = 12
    min_score_per_beam: float = 1.0
    wide_sweep: float = 0.6
    likelihood: LikelihoodFieldModel = LikelihoodFieldModel()
    info_gain: float = 0.1
    robust: float = 3.0
    graph_iterations: int = 5
    use_odometry: bool = False


def scan_points(rays: list[ScanRays], max_beams: int) -> tuple[np.ndarray, np.ndarray]:
    """(S, B, 2) float32 body-frame end points of every scan, padded, and (S, B) valid mask."""
    b = max(1, min(max_beams, max((r.hits.shape[0] for r in rays), default=1)))
    pts = np.zeros((len(rays), b, 2), dtype=np.float32)
    ok = np.zeros((len(rays), b), dtype=bool)
    for i, r in enumerate(rays):
        h = r.hits
        if h.shape[0] > b:
            h = h[np.linspace(0, h.shape[0] - 1, b).round().astype(np.int64)]
        pts[i, :h.shape[0]] = h
        ok[i, :h.shape[0]] = True
    return pts, ok


def build_map(poses: np.ndarray, rays: list[ScanRays], resolution: float,
              sensor: InverseSensorModel) -> tuple[np.ndarray, tuple[int, int]]:
    """One dense log-odds map (eqs. 3.14/3.15) of every scan at its pose.

    Returns:
        (float32 (H, W) log-odds, global (row0, col0) of its cell (0, 0)).
    """
    inv = 1.0 / resolution
    ext = np.array([max(float(np.abs(r.ends).max(initial=0.0)), 1.0) for r in rays]) + 0.1
    lo_x = int(np.floor((poses[:, 0] - ext).min() * inv)) - 2
    lo_y = int(np.floor((poses[:, 1] - ext).min() * inv)) - 2
    hi_x = int(np.ceil((poses[:, 0] + ext).max() * inv)) + 2
    hi_y = int(np.ceil((poses[:, 1] + ext).max() * inv)) + 2
    grid = np.zeros((hi_y - lo_y, hi_x - lo_x), dtype=np.float32)
    for pose, r, e in zip(poses, rays, ext, strict=True):
        if r.ends.shape[0] == 0:
            continue
        c0 = int(np.floor((pose[0] - e) * inv)) - lo_x
        r0 = int(np.floor((pose[1] - e) * inv)) - lo_y
        side = int(np.ceil(2 * e * inv)) + 2
        view = grid[r0:r0 + side, c0:c0 + side]
        h, w = view.shape
        free, occ = batch_cell_masks(r, pose[None, :], np.array([[r0 + lo_y, c0 + lo_x]]),
                                     (1, h, w), resolution)
        update_logodds(view, free.reshape(h, w), occ.reshape(h, w), sensor)
    return grid, (lo_y, lo_x)


def corrected_map(poses: np.ndarray, rays: list[ScanRays], resolution: float,
                  sensor: InverseSensorModel, keyframe_distance: float, keyframe_turn: float,
                  frame_id: str = "map") -> tuple[np.ndarray, GridMeta]:
    """int8 occupancy (-1 unknown, 0..100) of the keyframe scans at the (back end's) poses,
    as build_map, and its GridMeta: the map of the corrected trajectory."""
    kf = keyframes(poses, keyframe_distance, keyframe_turn)
    grid, (row0, col0) = build_map(poses[kf], [rays[k] for k in kf], resolution, sensor)
    return logodds_to_occupancy(grid), GridMeta(resolution, col0 * resolution,
                                                row0 * resolution, 0.0, frame_id)


def score_scans(field: np.ndarray, origin: tuple[int, int], poses: np.ndarray,
                points: np.ndarray, valid: np.ndarray, resolution: float, far: float
                ) -> np.ndarray:
    """(S, K) summed per-beam log-likelihood of every scan's own end points at K candidate
    poses each ((S, K, 3)), on one field with its far border (likelihood_fields)."""
    s, k, _ = poses.shape
    inv = 1.0 / resolution
    c = np.cos(poses[..., 2]).astype(np.float32)[..., None]
    sn = np.sin(poses[..., 2]).astype(np.float32)[..., None]
    px = (points[:, None, :, 0] * inv).astype(np.float32)
    py = (points[:, None, :, 1] * inv).astype(np.float32)
    ox = (poses[..., 0] * inv - origin[1] - 0.5).astype(np.float32)[..., None]
    oy = (poses[..., 1] * inv - origin[0] - 0.5).astype(np.float32)[..., None]
    gu = ox + c * px - sn * py
    gv = oy + sn * px + c * py
    h, w = field.shape
    np.clip(gu, 0, w - 1.001, out=gu)
    np.clip(gv, 0, h - 1.001, out=gv)
    out = np.empty((s, k), dtype=np.float64)
    rows = s * k
    gu = gu.reshape(rows, -1)
    gv = gv.reshape(rows, -1)
    chunk = 30000
    vals = np.empty(gu.shape, dtype=np.float32)
    for a in range(0, rows, chunk):
        vals[a:a + chunk] = cv2.remap(field, gu[a:a + chunk], gv[a:a + chunk],
                                      cv2.INTER_LINEAR)
    vals = vals.reshape(s, k, -1)
    vals[~np.broadcast_to(valid[:, None, :], vals.shape)] = far
    out[...] = vals.sum(axis=-1, dtype=np.float64)
    return out


_MATCH_BLOCK = 2000   # scans matched at once (memory)


def match_scans(field: np.ndarray, origin: tuple[int, int], poses: np.ndarray,
                points: np.ndarray, valid: np.ndarray, resolution: float,
                config: BackendConfig) -> tuple[np.ndarray, np.ndarray]:
    """Every scan matched on the field from its pose: a rotation sweep, then hill climbing.

    Returns:
        (matched poses (S, 3), mean per-beam gain over the far score (S,)).
    """
    n = poses.shape[0]
    if n > _MATCH_BLOCK:
        # Blocks of scans (each scan's match is its own): the candidates' arrays grow with
        # scans x sweep x beams, ~0.5 GB at once for a 14 000-scan log.
        parts = [match_scans(field, origin, poses[a:a + _MATCH_BLOCK],
                             points[a:a + _MATCH_BLOCK], valid[a:a + _MATCH_BLOCK],
                             resolution, config) for a in range(0, n, _MATCH_BLOCK)]
        return (np.concatenate([p[0] for p in parts]),
                np.concatenate([p[1] for p in parts]))
    far = config.likelihood.far_value()
    offs = np.linspace(-config.rotation_sweep, config.rotation_sweep, config.rotation_steps)
    cand = np.repeat(poses[:, None, :], offs.size, axis=1)
    cand[..., 2] += offs[None, :]
    sc = score_scans(field, origin, cand, points, valid, resolution, far)
    k = np.argmax(sc, axis=1)

    def score(active: np.ndarray, c: np.ndarray) -> np.ndarray:
        return score_scans(field, origin, c, points[active], valid[active], resolution, far)

    cur, best = climb(score, cand[np.arange(n), k], sc[np.arange(n), k], config.linear_step,
                      config.angular_step, config.match_iterations, 5e-4, 2e-4)
    nb = np.maximum(valid.sum(axis=1), 1)
    gain = (best - far * valid.shape[1]) / nb
    return cur, gain


def field_of(grid: np.ndarray, origin: tuple[int, int], resolution: float,
             model: LikelihoodFieldModel) -> tuple[np.ndarray, tuple[int, int]]:
    """Likelihood field of a dense log-odds map and the global cell of its (0, 0)."""
    lut = lookup_table(model, resolution)
    f = likelihood_fields(grid[None], resolution, model, lut)[0]
    return f, (origin[0] - 1, origin[1] - 1)



def match_information(field: np.ndarray, origin: tuple[int, int], poses: np.ndarray,
                      points: np.ndarray, valid: np.ndarray, resolution: float) -> np.ndarray:
    """(S, 3, 3) empirical Fisher information of each scan's match: the sum over its beams of
    j j^T, j the gradient of the beam's log-likelihood with respect to the pose. In a corridor
    the beams' gradients all point across it, so the information along it is ~0 and the
    optimisation leaves that direction to odometry."""
    gy, gx = np.gradient(field.astype(np.float32))
    inv = 1.0 / resolution
    c = np.cos(poses[:, 2]).astype(np.float32)[:, None]
    s = np.sin(poses[:, 2]).astype(np.float32)[:, None]
    px = points[..., 0] * inv
    py = points[..., 1] * inv
    wx = c * px - s * py        # rotated end point offsets (cells)
    wy = s * px + c * py
    gu = ((poses[:, 0] * inv - origin[1] - 0.5).astype(np.float32)[:, None] + wx)
    gv = ((poses[:, 1] * inv - origin[0] - 0.5).astype(np.float32)[:, None] + wy)
    h, w = field.shape
    np.clip(gu, 0, w - 1.001, out=gu)
    np.clip(gv, 0, h - 1.001, out=gv)
    ax = cv2.remap(gx, gu.astype(np.float32), gv.astype(np.float32), cv2.INTER_LINEAR) * inv
    ay = cv2.remap(gy, gu.astype(np.float32), gv.astype(np.float32), cv2.INTER_LINEAR) * inv
    ax[~valid] = 0.0
    ay[~valid] = 0.0
    # d(end point)/d(theta) = (-wy, wx) * resolution (m)
    at = ax * (-wy * resolution) + ay * (wx * resolution)
    j = np.stack([ax, ay, at], axis=-1).astype(np.float64)   # (S, B, 3)
    return np.einsum("sba,sbc->sac", j, j)


def relative(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(E, 3) a[k]^-1 b[k] for rows of poses."""
    c, s = np.cos(a[:, 2]), np.sin(a[:, 2])
    dx, dy = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    return np.column_stack([c * dx + s * dy, -s * dx + c * dy, wrap_angle(b[:, 2] - a[:, 2])])


@dataclass(frozen=True)
class OdometryModel:
    """Odometry steps calibrated against scan-matched steps: true ~ gain * odometry, with
    variances var_xy = v0 + v1 d^2 + v2 dth^2 and var_th = w0 + w1 d^2 + w2 dth^2."""

    gain_xy: float
    gain_th: float
    var_xy: tuple[float, float, float]
    var_th: tuple[float, float, float]


def _fit_variance(res2: np.ndarray, d2: np.ndarray, t2: np.ndarray, floor: float
                  ) -> tuple[float, float, float]:
    """Non-negative least squares of squared residuals on (1, d^2, dth^2), the largest 2 %
    left out (matching failures)."""
    from scipy.optimize import nnls

    keep = res2 <= np.quantile(res2, 0.98)
    a = np.column_stack([np.ones(keep.sum()), d2[keep], t2[keep]])
    coef, _ = nnls(a, res2[keep])
    return (max(float(coef[0]), floor ** 2), float(coef[1]), float(coef[2]))


def calibrate_odometry(odom_steps: np.ndarray, match_steps: np.ndarray) -> OdometryModel:
    """Odometry gain and noise from the data: robust regression of the matched steps on the
    odometry steps (both (E, 3) relative poses of consecutive scans)."""
    d = np.hypot(odom_steps[:, 0], odom_steps[:, 1])
    th = odom_steps[:, 2]
    md = np.hypot(match_steps[:, 0], match_steps[:, 1])
    mth = match_steps[:, 2]

    def gain(x: np.ndarray, y: np.ndarray) -> float:
        ok = np.abs(x) > 1e-3
        if ok.sum() < 10:
            return 1.0
        x, y = x[ok], y[ok]
        for _ in range(3):   # least squares through the origin, trimmed at 3 MADs
            g = float((x * y).sum() / (x * x).sum())
            r = y - g * x
            mad = float(np.median(np.abs(r))) * 1.4826 + 1e-9
            keep = np.abs(r) < 3 * mad
            x, y = x[keep], y[keep]
        return float(np.clip(g, 0.5, 2.0))

    g_xy, g_th = gain(d, md), gain(th, mth)
    pred = odom_steps * np.array([g_xy, g_xy, g_th])
    r = match_steps - pred
    r[:, 2] = wrap_angle(r[:, 2])
    d2, t2 = d ** 2, th ** 2
    return OdometryModel(g_xy, g_th,
                         _fit_variance(0.5 * (r[:, 0] ** 2 + r[:, 1] ** 2), d2, t2, 1e-3),
                         _fit_variance(r[:, 2] ** 2, d2, t2, 1e-3))


def odometry_edges(odom: np.ndarray, model: OdometryModel, robust: float) -> Edges:
    """Edges between consecutive scans from the calibrated odometry."""
    z = relative(odom[:-1], odom[1:])
    d2 = z[:, 0] ** 2 + z[:, 1] ** 2
    t2 = z[:, 2] ** 2
    var_xy = model.var_xy[0] + model.var_xy[1] * d2 + model.var_xy[2] * t2
    var_t = model.var_th[0] + model.var_th[1] * d2 + model.var_th[2] * t2
    z = z * np.array([model.gain_xy, model.gain_xy, model.gain_th])
    li = np.zeros((z.shape[0], 3, 3))
    li[:, 0, 0] = li[:, 1, 1] = 1.0 / np.sqrt(var_xy)
    li[:, 2, 2] = 1.0 / np.sqrt(var_t)
    n = odom.shape[0]
    return Edges(np.arange(n - 1), np.arange(1, n), z, li, robust=robust)


def sqrt_information(info: np.ndarray) -> np.ndarray:
    """(E, 3, 3) L with L^T L = info (regularised so that every info is positive definite)."""
    reg = info + np.eye(3)[None] * (1e-6 * np.trace(info, axis1=1, axis2=2)[:, None, None]
                                    + 1e-9)
    return np.transpose(np.linalg.cholesky(reg), (0, 2, 1))


def keyframes(poses: np.ndarray, min_dist: float, min_turn: float) -> np.ndarray:
    """Indices of scans moved at least min_dist or turned min_turn since the last kept one."""
    keep = [0]
    last = poses[0]
    for k in range(1, poses.shape[0]):
        p = poses[k]
        if (np.hypot(p[0] - last[0], p[1] - last[1]) >= min_dist
                or abs(float(wrap_angle(p[2] - last[2]))) >= min_turn):
            keep.append(k)
            last = p
    return np.asarray(keep)


def refine_trajectory(poses: np.ndarray, rays: list[ScanRays], odom: np.ndarray,
                      resolution: float, sensor: InverseSensorModel,
                      config: BackendConfig = BackendConfig()) -> tuple[np.ndarray, dict]:
    """The back end over every scan (see the module docstring).

    Args:
        poses: (S, 3) filter poses of the scans (best particle, odometry-interpolated).
        rays: the S scans in the body frame (ParticleFilterSlam's rays).
        odom: (S, 3) odometry at the scans (jump-corrected, as the filter saw it).
        resolution: map cell (m).
        sensor: inverse sensor model of the map.
        config: back-end settings.

    Returns:
        (refined (S, 3) poses, statistics: keyframes, matched fraction, seconds per step).
    """
    pts, ok = scan_points(rays, config.max_beams)
    odom = np.asarray(odom, float)
    x = np.asarray(poses, float).copy()
    stats: dict = {"rounds": []}
    model = None
    for _ in range(config.iterations):
        t0 = time.perf_counter()
        kf = keyframes(x, config.keyframe_distance, config.keyframe_turn)
        grid, origin = build_map(x[kf], [rays[k] for k in kf], resolution, sensor)
        t1 = time.perf_counter()
        field, forigin = field_of(grid, origin, resolution, config.likelihood)
        matched, gain = match_scans(field, forigin, x, pts, ok, resolution, config)
        good = gain >= config.min_score_per_beam
        retry = np.flatnonzero(~good)
        if retry.size and config.wide_sweep > 0:
            # A scan that does not fit where the filter put it (a fast turn the odometry
            # missed, a bad filter update): search +-wide_sweep rad with coarser steps.
            wide = dataclasses.replace(
                config, rotation_sweep=config.wide_sweep,
                rotation_steps=2 * int(np.ceil(config.wide_sweep / 0.01)) + 1,
                linear_step=4 * config.linear_step, angular_step=2 * config.angular_step,
                match_iterations=config.match_iterations + 4)
            m2, g2 = match_scans(field, forigin, x[retry], pts[retry], ok[retry], resolution,
                                 wide)
            ok2 = g2 > gain[retry]
            matched[retry[ok2]] = m2[ok2]
            gain[retry[ok2]] = g2[ok2]
            good = gain >= config.min_score_per_beam
        t2 = time.perf_counter()
        if config.use_odometry:
            if model is None:
                both = good[:-1] & good[1:]
                model = calibrate_odometry(relative(odom[:-1], odom[1:])[both],
                                           relative(matched[:-1], matched[1:])[both])
                stats["odometry_model"] = dataclasses.asdict(model)
            info = match_information(field, forigin, matched, pts, ok, resolution)
            idx = np.flatnonzero(good)
            li_m = sqrt_information(info[idx]) * np.sqrt(config.info_gain)
            me = Edges(idx, np.full(idx.size, -1), matched[idx], li_m, robust=config.robust)
            oe = odometry_edges(odom, model, config.robust)
            x = optimise(x, [oe, me], iterations=config.graph_iterations)
        else:
            x = np.where(good[:, None], matched, x)
        stats["rounds"].append({"keyframes": int(kf.size), "matched": round(float(good.mean()), 4),
                                "mean_gain": round(float(np.mean(gain)), 4),
                                "map_s": round(t1 - t0, 2), "match_s": round(t2 - t1, 2),
                                "graph_s": round(time.perf_counter() - t2, 2)})
    return x, stats
