"""Loop closure for the offline back end: keyframe pose graph with scan-to-submap matches.

The particle filter closes a loop only as well as its particles cover the drift accumulated
around it; with few particles and a long loop the map ends in doubled walls, and the
back end's single map of the filter's path (`backend.refine_trajectory`) inherits them.
This step runs before it:

1. keyframes of the filter's path (moved / turned by the update thresholds);
2. submaps: for an anchor keyframe, one log-odds map (eqs. 3.14/3.15) of the keyframes within
   `submap_travel` m of path length around it, at their filter poses -- locally consistent
   whatever the loop did;
3. every `query_spacing` m of travel, the keyframe's scan is matched against the submaps of
   the anchors it has travelled at least `min_travel` m away from and that lie within
   `search_radius` m of it: a correlative search (a grid of +-`window` m, +-`window_turn`
   rad on the likelihood field; where it finds no clear match, again on a coarser grid
   widened with the path length between the two, as the filter's drift grows with it) and
   hill climbing. A match is kept if its mean per-beam gain
   over the "far" score reaches `min_gain` and no pose farther than `peak_distance` from it
   scores within `peak_ratio` of it (a corridor or a repeated room gives no loop edge);
4. a sparse pose graph over the keyframes (`pose_graph.optimise`): the filter's relative
   motion between consecutive keyframes, and the kept matches as relative edges weighted by
   their empirical Fisher information (`backend.match_information`) with a robust (Cauchy)
   kernel, so one wrong match cannot bend the graph;
5. every scan keeps its offset from its keyframe: x'_s = x'_k (+) (x_k^-1 (+) x_s).

`refine_with_loops` runs `backend.refine_trajectory` on both the filter's path and the
loop-closed one and keeps the one whose map explains the scans better: where the filter's
loops were consistent, the matches' own centimetres would only move the poses.
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from sar_common.motion import compose, wrap_angle
from sar_slam.backend import (
    BackendConfig,
    build_map,
    field_of,
    keyframes,
    match_information,
    match_scans,
    refine_trajectory,
    relative,
    scan_points,
    score_scans,
    sqrt_information,
)
from sar_slam.inverse_sensor_model import InverseSensorModel, ScanRays
from sar_slam.pose_graph import Edges, optimise

_SUBMAP_CACHE = 64   # likelihood fields of submaps kept


@dataclass(frozen=True)
class LoopClosureConfig:
    """Loop-closure settings (m, rad).

    Attributes:
        min_travel: path length between a query and an anchor before their match is a loop.
        search_radius: anchors within this distance (filter poses) of the query are tried.
        anchors_per_query: at most this many anchors (the nearest) per query.
        query_spacing: path length between two query keyframes.
        submap_travel: a submap holds the keyframes within this path length of its anchor.
        window, window_step: half-width and step of the correlative translation grid.
        window_turn, turn_step: half-width and step of its rotations.
        drift_per_m, turn_drift_per_m: the filter's drift the search allows per metre of
            path between anchor and query: the window (and the search radius with it) and
            the rotation window widen by these, up to max_window and max_window_turn, so a
            long loop's larger error is still found.
        search_beams: end points per scan in the correlative search (the climb uses all).
        min_gain: mean per-beam log-likelihood gain over "far" a match must reach.
        peak_distance, peak_ratio: the best candidate farther than peak_distance (m, or
            5 turn steps) from the match must gain less than peak_ratio of its gain.
        info_gain: factor on the matches' Fisher information (beams' errors correlate).
        max_info: a match's information is scaled down so that its largest diagonal entry
            is at most this (1 / m^2, 1 / rad^2).
        step_sigma_xy, step_sigma_th: standard deviations of a consecutive-keyframe edge,
            each a + b * (distance travelled) + c * |turn|, given as (a, b, c).
        robust: Cauchy scale of the loop edges (whitened units).
        iterations: Gauss-Newton steps.
    """

    min_travel: float = 10.0
    search_radius: float = 4.0
    anchors_per_query: int = 2
    query_spacing: float = 1.0
    submap_travel: float = 3.0
    window: float = 1.0
    window_step: float = 0.1
    window_turn: float = 0.2
    turn_step: float = 0.02
    drift_per_m: float = 0.01
    turn_drift_per_m: float = 0.001
    max_window: float = 3.0
    max_window_turn: float = 0.35
    search_beams: int = 60
    min_gain: float = 1.5
    peak_distance: float = 0.5
    peak_ratio: float = 0.9
    info_gain: float = 0.1
    max_info: float = 1e5
    step_sigma_xy: tuple[float, float, float] = (0.01, 0.02, 0.02)
    step_sigma_th: tuple[float, float, float] = (0.002, 0.005, 0.02)
    robust: float = 3.0
    iterations: int = 10


def path_length(poses: np.ndarray) -> np.ndarray:
    """(N,) cumulative distance along the poses."""
    steps = np.hypot(np.diff(poses[:, 0]), np.diff(poses[:, 1]))
    return np.concatenate([[0.0], np.cumsum(steps)])


def step_edges(x: np.ndarray, config: LoopClosureConfig) -> Edges:
    """Edges between consecutive keyframes: the filter's relative motion."""
    z = relative(x[:-1], x[1:])
    d = np.hypot(z[:, 0], z[:, 1])
    turn = np.abs(z[:, 2])
    a, b, c = config.step_sigma_xy
    s_xy = a + b * d + c * turn
    a, b, c = config.step_sigma_th
    s_th = a + b * d + c * turn
    li = np.zeros((z.shape[0], 3, 3))
    li[:, 0, 0] = li[:, 1, 1] = 1.0 / s_xy
    li[:, 2, 2] = 1.0 / s_th
    n = x.shape[0]
    return Edges(np.arange(n - 1), np.arange(1, n), z, li)


def _search(field: np.ndarray, origin: tuple[int, int], pose: np.ndarray, pts: np.ndarray,
            ok: np.ndarray, resolution: float, far: float, config: LoopClosureConfig,
            window: float, turn: float, step: float, turn_step: float, beams: int
            ) -> tuple[np.ndarray, float, float]:
    """Correlative search on a grid of +-window m (step) and +-turn rad (turn_step) around
    `pose` with `beams` end points: (best pose, its per-beam gain, the best gain of a
    candidate away from it)."""
    k = max(1, int(np.ceil(pts.shape[0] / max(beams, 1))))
    sp, so = pts[::k], ok[::k]
    nb = max(int(so.sum()), 1)
    ts = np.arange(-window, window + 1e-9, step)
    rs = np.arange(-turn, turn + 1e-9, turn_step)
    dx, dy, dth = np.meshgrid(ts, ts, rs, indexing="ij")
    cand = np.stack([pose[0] + dx.ravel(), pose[1] + dy.ravel(),
                     pose[2] + dth.ravel()], axis=1)
    sc = score_scans(field, origin, cand[None], sp[None], so[None], resolution, far)[0]
    gain = (sc - far * sp.shape[0]) / nb
    b = int(np.argmax(gain))
    away = (np.hypot(cand[:, 0] - cand[b, 0], cand[:, 1] - cand[b, 1]) > config.peak_distance
            ) | (np.abs(wrap_angle(cand[:, 2] - cand[b, 2])) > 5 * config.turn_step)
    second = float(gain[away].max()) if away.any() else -np.inf
    return cand[b], float(gain[b]), second


def _windows(config: LoopClosureConfig, travel: float | np.ndarray
             ) -> tuple[float | np.ndarray, float | np.ndarray]:
    """(translation, rotation) half-widths of the search after `travel` m of path (either
    a float or an array of them)."""
    return (np.minimum(config.window + config.drift_per_m * travel,
                       max(config.max_window, config.window)),
            np.minimum(config.window_turn + config.turn_drift_per_m * travel,
                       max(config.max_window_turn, config.window_turn)))


def _match(field: np.ndarray, origin: tuple[int, int], pose: np.ndarray, pts: np.ndarray,
           ok: np.ndarray, resolution: float, far: float, config: LoopClosureConfig,
           travel: float) -> tuple[np.ndarray, float] | None:
    """The correlative search of one query against one submap: first +-window; where that
    finds no clear match and the drift allowed after `travel` m is larger, the widened
    window at 1.5 times the steps and half the beams (the climb then refines it). Returns the
    best candidate and its gain, or None."""
    levels = [(config.window, config.window_turn, config.window_step, config.turn_step,
               config.search_beams)]
    window, turn = _windows(config, travel)
    if window > config.window + 1e-9 or turn > config.window_turn + 1e-9:
        levels.append((window, turn, 1.5 * config.window_step, 1.5 * config.turn_step,
                       max(config.search_beams // 2, 1)))
    for level in levels:
        best, gain, second = _search(field, origin, pose, pts, ok, resolution, far, config,
                                     *level)
        if gain >= config.min_gain and second < config.peak_ratio * gain:
            return best, gain
    return None


def close_loops(poses: np.ndarray, rays: list[ScanRays], resolution: float,
                sensor: InverseSensorModel, config: LoopClosureConfig = LoopClosureConfig(),
                match_config: BackendConfig | None = None) -> tuple[np.ndarray, dict]:
    """The loop-closed poses of every scan (see the module docstring) and statistics.

    Args:
        poses: (S, 3) filter poses of the scans.
        rays: the S scans in the body frame.
        resolution: map cell (m).
        sensor: inverse sensor model of the submaps.
        config: loop-closure settings.
        match_config: `backend.BackendConfig`: the keyframe thresholds, and the climb's
            likelihood field and steps.
    """
    mc = match_config or BackendConfig()
    climb_cfg = dataclasses.replace(mc, rotation_sweep=0.0, rotation_steps=1)
    x = np.asarray(poses, float)
    kf = keyframes(x, mc.keyframe_distance, mc.keyframe_turn)
    xk = x[kf]
    stats: dict = {"keyframes": int(kf.size), "queries": 0, "tried": 0, "loops": 0}
    if kf.size < 3:
        return x.copy(), stats
    krays = [rays[k] for k in kf]
    pts, ok = scan_points(krays, mc.max_beams)
    far = mc.likelihood.far_value()
    along = path_length(xk)
    # The fields of the anchors used last (~1 MB each with a 12 m laser; a long log
    # revisits thousands of anchors, and queries near in time use anchors near in space).
    submaps: OrderedDict[int, tuple[np.ndarray, tuple[int, int]]] = OrderedDict()
    stats["submaps_built"] = 0

    def submap(a: int) -> tuple[np.ndarray, tuple[int, int]]:
        if a in submaps:
            submaps.move_to_end(a)
        else:
            near = np.flatnonzero(np.abs(along - along[a]) <= config.submap_travel)
            grid, origin = build_map(xk[near], [krays[k] for k in near], resolution, sensor)
            submaps[a] = field_of(grid, origin, resolution, mc.likelihood)
            stats["submaps_built"] += 1
            if len(submaps) > _SUBMAP_CACHE:
                submaps.popitem(last=False)
        return submaps[a]

    ei, ej, ez, einfo = [], [], [], []
    next_query = 0.0
    for j in range(kf.size):
        if along[j] < next_query or not ok[j].any():
            continue
        next_query = along[j] + config.query_spacing
        old = np.flatnonzero(along <= along[j] - config.min_travel)
        if old.size == 0:
            continue
        d = np.hypot(xk[old, 0] - xk[j, 0], xk[old, 1] - xk[j, 1])
        # the search radius widens with the window after the path between them
        reach = config.search_radius + _windows(config, along[j] - along[old])[0] \
            - config.window
        inside = d <= reach
        near = old[inside]
        if near.size == 0:
            continue
        stats["queries"] += 1
        # The nearest anchors, one per stretch of path (not two neighbours of one pass).
        chosen: list[int] = []
        for a in near[np.argsort(d[inside])]:
            if all(abs(along[a] - along[c]) > 2 * config.submap_travel for c in chosen):
                chosen.append(int(a))
            if len(chosen) >= config.anchors_per_query:
                break
        for a in chosen:
            stats["tried"] += 1
            field, forigin = submap(a)
            found = _match(field, forigin, xk[j], pts[j], ok[j], resolution, far, config,
                           along[j] - along[a])
            if found is None:
                continue
            m, g = match_scans(field, forigin, found[0][None], pts[j][None], ok[j][None],
                               resolution, climb_cfg)
            if g[0] < config.min_gain:
                continue
            info = match_information(field, forigin, m, pts[j][None], ok[j][None],
                                     resolution)[0] * config.info_gain
            # The match's information is about j's pose in the map frame; the edge's error
            # is in the anchor's frame (e_map = R(theta_a) e_a): I_a = T^T I_map T.
            ca, sa = np.cos(xk[a, 2]), np.sin(xk[a, 2])
            rot = np.array([[ca, -sa, 0.0], [sa, ca, 0.0], [0.0, 0.0, 1.0]])
            info = rot.T @ info @ rot
            scale = min(1.0, config.max_info / max(float(np.max(np.diag(info))), 1e-12))
            ei.append(a)
            ej.append(j)
            ez.append(relative(xk[a][None], m)[0])
            einfo.append(info * scale)
    stats["loops"] = len(ei)
    if not ei:
        return x.copy(), stats
    loops = Edges(np.asarray(ei), np.asarray(ej), np.asarray(ez),
                  sqrt_information(np.asarray(einfo)), robust=config.robust)
    xo = optimise(xk, [step_edges(xk, config), loops], iterations=config.iterations, fixed=0)

    def residual(p: np.ndarray) -> list[float]:
        e = relative(relative(p[loops.i], p[loops.j]), loops.z)
        d = np.hypot(e[:, 0], e[:, 1])
        return [round(float(np.median(d)), 3), round(float(np.quantile(d, 0.9)), 3),
                round(float(np.degrees(np.median(np.abs(e[:, 2])))), 2)]

    stats["loop_residual_before"] = residual(xk)    # m median, m p90, deg median
    stats["loop_residual_after"] = residual(xo)
    # Every scan keeps its offset from the keyframe at or before it.
    owner = np.searchsorted(kf, np.arange(x.shape[0]), side="right") - 1
    out = compose(xo[owner], relative(xk[owner], x))
    moved = np.hypot(*(out[:, :2] - x[:, :2]).T)
    stats["max_shift_m"] = round(float(moved.max()), 3)
    stats["median_shift_m"] = round(float(np.median(moved)), 3)
    return out, stats


def refine_with_loops(poses: np.ndarray, rays: list[ScanRays], odom: np.ndarray,
                      resolution: float, sensor: InverseSensorModel, config: BackendConfig,
                      loops: LoopClosureConfig = LoopClosureConfig()) -> tuple[np.ndarray, dict]:
    """`backend.refine_trajectory` of the filter's path and of its loop-closed path
    (`close_loops`): the one whose map explains the scans better (the last round's mean
    per-beam gain) is returned with its statistics, which hold `loop_closure` (close_loops's,
    with both gains and `kept`). Where the filter's loops were consistent, the matches' own
    small errors would only move the poses."""
    refined, stats = refine_trajectory(poses, rays, odom, resolution, sensor, config)
    closed, loop_stats = close_loops(poses, rays, resolution, sensor, loops,
                                     match_config=config)
    if loop_stats["loops"]:
        closed, closed_stats = refine_trajectory(closed, rays, odom, resolution, sensor, config)
        loop_stats["mean_gain"] = [stats["rounds"][-1]["mean_gain"],
                                   closed_stats["rounds"][-1]["mean_gain"]]
        loop_stats["kept"] = loop_stats["mean_gain"][1] > loop_stats["mean_gain"][0]
        if loop_stats["kept"]:
            refined, stats = closed, closed_stats
    stats["loop_closure"] = loop_stats
    return refined, stats
