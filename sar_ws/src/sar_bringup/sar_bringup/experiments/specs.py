"""The dissertation's chapter 5 figures as experiment protocols (`./sar experiment NAME`).

Mission figures (5.9, 5.21, 5.26) run whole missions through the nodes' cores in lockstep
(`sar_bringup.mission_core.run_core_mission`; `tests/test_core_vs_graph.py` compares such a run
with the same run through the ROS graph). Merge figures (5.19, 5.22, 5.23) run the ground
station's merge core (`sar_merge.merger.estimate_transform`) on map pairs with a known transform
cut from rubble worlds (`sar_merge.synthetic`): each robot's map is built from noisy range beams
with its own noise bound (dissertation 5.5), each in its own randomly placed frame.

Definitions the dissertation leaves open (chosen here, stated in every summary):
* a mission's path length counts until a robot reaches the victim (ground truth, summed over
  the team, and the per-robot mean); a mission that times out is not averaged in (it is
  counted by n in the tables);
* a merge is a *success* when it is accepted and lands within 0.3 m (at the centre of B's
  map) and 3 degrees of the true transform;
* the *merge error* (%) is the translation error at the centre of B's map relative to half the
  map side, capped at 100 %; a rejected merge counts as 100 % (no transform found).
"""

from __future__ import annotations

import math

import numpy as np

from sar_bringup.experiments.figures import ExperimentSpec

MISSION = "sar_bringup.mission_core:run_core_mission"
MERGE = "sar_bringup.experiments.specs:run_merge_trial"

SUCCESS_TRANSLATION = 0.3   # m, at the centre of B's map
SUCCESS_ROTATION = 3.0      # deg


def run_merge_trial(config: dict, seed: int) -> dict:
    """One merge of two synthetic robot maps with a known transform.

    Config keys (defaults): density [0.6] occupied share of the world (0..0.95), overlap [0.5]
    nominal share of each window covered by the other, noise_a [5.0] robot A's noise bound
    (percent of the range), noise_diff [0.0] robot B's bound minus A's (percentage points),
    world_cells [250] world side (cells of 0.1 m, the dissertation's 250 x 250), window_cells
    [150] side of each robot's explored square, kind ["slam"] ("full" = noise-free copy).

    Returns:
        accepted, success (1.0/0.0), translation_error [m], rotation_error_deg,
        error_pct [%], overlap_measured, occupied_share, merge_seconds [s].
    """
    from sar_common.grid import GridMeta
    from sar_merge.merger import estimate_transform
    from sar_merge.synthetic import make_pair, pose_error, random_world

    known = {"density", "overlap", "noise_a", "noise_diff", "world_cells", "window_cells",
             "kind"}
    if set(config) - known:
        raise ValueError(f"unknown merge config keys {sorted(set(config) - known)}")
    density = float(config.get("density", 0.6))
    overlap = float(config.get("overlap", 0.5))
    noise_a = float(config.get("noise_a", 5.0)) / 100.0
    noise_b = noise_a + float(config.get("noise_diff", 0.0)) / 100.0
    world_cells = int(config.get("world_cells", 250))
    window = int(config.get("window_cells", 150))
    rng = np.random.default_rng(seed)
    # random_world refuses densities above 0.95 (no free space left to explore).
    world = random_world(world_cells, min(density, 0.95), rng)
    meta = GridMeta(0.1, 0.0, 0.0)
    pair = make_pair(world, meta, window, overlap, rng, kind=str(config.get("kind", "slam")),
                     noise_a=noise_a, noise_b=noise_b)
    res = estimate_transform(pair.occ_a, pair.meta_a, pair.occ_b, pair.meta_b)
    half_side = 0.5 * window * meta.resolution
    if res.accepted:
        t_err, r_err = pose_error((res.x, res.y, res.theta), pair.truth, pair.centre_b)
        r_deg = math.degrees(r_err)
        error_pct = 100.0 * min(1.0, t_err / half_side)
    else:
        t_err, r_deg, error_pct = math.nan, math.nan, 100.0
    ok = bool(res.accepted and t_err <= SUCCESS_TRANSLATION and r_deg <= SUCCESS_ROTATION)
    return {"accepted": bool(res.accepted), "success": 1.0 if ok else 0.0,
            "translation_error": t_err, "rotation_error_deg": r_deg, "error_pct": error_pct,
            "overlap_measured": float(pair.overlap),
            "occupied_share": float((world >= 65).mean()), "reason": res.reason,
            "merge_seconds": float(res.seconds)}


# ----- shape checks: (xs, {series: (means, stds, samples)}) -> (holds, why) ------------------

def _at(xs: list, series: dict, name: str, x) -> float:
    if name not in series or x not in xs:
        return math.nan
    return series[name][0][xs.index(x)]


def _fmt(v: float) -> str:
    return f"{v:.1f}" if math.isfinite(v) else "n/a"


def check_fig5_9(xs: list, series: dict) -> tuple[bool, str]:
    p1, p3 = _at(xs, series, "percolator", min(xs)), _at(xs, series, "percolator", max(xs))
    n3 = _at(xs, series, "nearest_frontier", max(xs))
    fewer = math.isfinite(p1) and math.isfinite(p3) and p3 < p1
    ratio = n3 / p3 if math.isfinite(n3) and math.isfinite(p3) and p3 > 0 else math.nan
    better = math.isfinite(ratio) and ratio > 1.0
    return fewer and better, (
        f"percolator total path {_fmt(p1)} m with {min(xs)} robot(s) vs {_fmt(p3)} m with "
        f"{max(xs)} ({'shorter' if fewer else 'not shorter'}); with {max(xs)} robots "
        f"nearest-frontier / percolator = {ratio:.2f} (dissertation: about 2)")


def check_fig5_26(xs: list, series: dict) -> tuple[bool, str]:
    parts, better_mid = [], True
    for x in xs:
        p, n = _at(xs, series, "percolator", x), _at(xs, series, "nearest_frontier", x)
        parts.append(f"{x:g}: {_fmt(p)} vs {_fmt(n)} m")
        if 0.4 <= x <= 0.8:
            better_mid &= math.isfinite(p) and math.isfinite(n) and p < n
    mids = [x for x in xs if 0.4 <= x <= 0.8]
    return bool(mids) and better_mid, (
        "percolator vs nearest frontier total path by complexity: " + "; ".join(parts)
        + f" (percolator shorter at {mids}: {'yes' if better_mid else 'no'})")


def check_fig5_21(xs: list, series: dict) -> tuple[bool, str]:
    parts, ok = [], True
    for x in xs:
        m, n = _at(xs, series, "True", x), _at(xs, series, "False", x)
        parts.append(f"{x} robots: {_fmt(m)} m with merging vs {_fmt(n)} m without")
        ok &= math.isfinite(m) and math.isfinite(n) and m < n
    return ok, "; ".join(parts)


def check_fig5_19(xs: list, series: dict) -> tuple[bool, str]:
    means = series["all"][0]
    vals = {x: m for x, m in zip(xs, means, strict=True) if math.isfinite(m)}
    if not vals:
        return False, "no results"
    mid = [vals[x] for x in vals if 0.4 <= x <= 0.85]
    low = [vals[x] for x in vals if x < 0.4]
    high = [vals[x] for x in vals if x > 0.85]
    peak = max(mid) if mid else math.nan
    ok = bool(mid) and all(v < peak for v in low) and all(v < peak for v in high)
    best = max(vals, key=vals.get)
    return ok, (f"success {100 * peak:.0f} % at best in 0.4-0.85 (overall best "
                f"{100 * vals[best]:.0f} % at density {best:g}); below 0.4: "
                f"{[round(100 * v) for v in low]} %, above 0.85: "
                f"{[round(100 * v) for v in high]} %")


def check_fig5_22(xs: list, series: dict) -> tuple[bool, str]:
    means = series["all"][0]
    vals = {x: m for x, m in zip(xs, means, strict=True) if math.isfinite(m)}
    zero = vals.get(min(xs), math.nan)
    from_30 = [vals[x] for x in vals if x >= 0.3]
    ok = math.isfinite(zero) and zero >= 50.0 and bool(from_30) and max(from_30) < 5.0
    return ok, (f"error {_fmt(zero)} % at overlap {min(xs):g}; at overlap >= 0.3 at most "
                f"{_fmt(max(from_30) if from_30 else math.nan)} %")


def check_fig5_23(xs: list, series: dict) -> tuple[bool, str]:
    means = series["all"][0]
    vals = {x: m for x, m in zip(xs, means, strict=True) if math.isfinite(m)}
    upto40 = [vals[x] for x in vals if x <= 40]
    worst = vals.get(max(xs), math.nan)
    tolerable = bool(upto40) and max(upto40) < 10.0
    ok = tolerable and math.isfinite(worst) and worst > max(upto40)
    return ok, (f"error at most {_fmt(max(upto40) if upto40 else math.nan)} % up to 40 points"
                f" of noise-bound difference, {_fmt(worst)} % at {max(xs):g} points")


# Full-size mission settings: a 15 m x 15 m field (150 x 150 cells of 0.1 m; the dissertation
# used 250 x 250 cells), 150 s of sim time, 5 SLAM particles (the filter dominates the cost;
# with the scan-matching proposal 5 particles keep these short missions' maps consistent) so
# that fig5_9's 120 missions finish on a 2-core machine in under two hours.
# The dissertation's team rule is utility reduction alone: the project's addition against
# following a team mate's wake (`mate_wake_radius`, on by default since session 14) is off in
# the figures, so they run the dissertation's method (and repeat the runs made before).
_DISSERTATION_EXPLORE = {"mate_wake_radius": 0.0}
_MISSION_FIXED = {"size": 15.0, "time_limit": 150.0, "particles": 5, "merge": True,
                  "overrides": {"explore": _DISSERTATION_EXPLORE}}
_MISSION_EXTRA = ("path_to_victim_mean", "time_to_victim", "success", "coverage", "collisions")

# Fig. 5.9 at the dissertation's own scale: 25 m x 25 m (250 x 250 cells of 0.1 m), SLAM on
# (5 particles, as above), 20 seeds x 1/2/3 robots x 2 strategies, 900 s of sim time (a lone
# robot in a 25 m field; the limit is meant to let >= 95 % of missions finish: the summaries'
# success tables show whether it did). Every team size runs the first robots of one 3-robot
# scenario, so 1, 2 and 3 robots share start poses and victim.
_FULL_FIXED = {"size": 25.0, "time_limit": 900.0, "particles": 5, "merge": True,
               "comm": "unlimited", "density": 0.5, "scenario_robots": 3,
               "overrides": {"explore": _DISSERTATION_EXPLORE}}
_FULL_QUICK = {"size": 10.0, "time_limit": 30.0, "particles": 5}
# The dissertation's sensing (5.2): 16 infrared distance sensors around the body with
# "unlimited sensing range" -- a 16-beam full-circle scan reaching past the field's diagonal
# (40 m > 25 m x sqrt 2), the percolator's S_max and the SLAM's range set to match -- and the
# Manhattan path cost of eq. 4.11.
IR_RANGE = 40.0
_DISSERTATION_SENSING = {
    "sensing": {"beams": 16, "max_range": IR_RANGE},
    "overrides": {"explore": {**_DISSERTATION_EXPLORE, "cost_model": "manhattan",
                              "sensing_range": IR_RANGE},
                  "slam": {"max_range_used": IR_RANGE - 0.1}}}
# With 16 beams a lone robot maps slowly: at 900 s it had mapped 31 % of the section 5.2
# world and not found the victim (fig5_9_same_world_ir); at 1800 s 9 (same world) and 16
# (20 worlds) of 120 missions had not, so these runs get 3600 s.
_IR_LIMIT = {"time_limit": 3600.0}
_FIG5_9_REPORTED = ("5.2 / fig. 5.9: one, two and three robots, 20 runs each; more robots "
                    "give shorter paths to the victim, and with three robots the percolator's "
                    "path is about half the nearest-frontier strategy's.")


def _fig5_9_full(name: str, title: str, same_world: bool, dissertation_sensing: bool,
                 scale: dict | None = None) -> ExperimentSpec:
    fixed = {**_FULL_FIXED, **(_DISSERTATION_SENSING if dissertation_sensing else {}),
             **(scale or {})}
    if same_world:
        fixed["world_seed"] = 1   # one world, start poses and victim; seeds vary the noise
    return ExperimentSpec(
        name=name, title=title, xlabel="robots", ylabel="total path length (m)",
        runner=MISSION, factors={"robots": [1, 2, 3],
                                 "strategy": ["percolator", "nearest_frontier"]},
        x_factor="robots", series_factor="strategy", metric="path_to_victim_total",
        seeds=20, quick_seeds=1, quick_factors={"robots": [1, 2]}, fixed=fixed,
        quick_fixed=_FULL_QUICK, reported=_FIG5_9_REPORTED, shape_check=check_fig5_9,
        extra_metrics=_MISSION_EXTRA + ("redundant_coverage",))


def _fig5_26(name: str, title: str, seeds: int, fixed: dict) -> ExperimentSpec:
    return ExperimentSpec(
        name=name, title=title,
        xlabel="environment complexity (obstacle density)", ylabel="total path length (m)",
        runner=MISSION,
        factors={"density": [0.0, 0.25, 0.5, 0.75, 1.0],
                 "strategy": ["percolator", "nearest_frontier"]},
        x_factor="density", series_factor="strategy", metric="path_to_victim_total",
        seeds=seeds, quick_seeds=1, quick_factors={"density": [0.25, 0.75]},
        fixed={**fixed, "comm": "unlimited", "robots": 2},
        quick_fixed={"size": 10.0, "time_limit": 30.0, "particles": 5},
        reported="5.5 / figs. 5.24-5.26: two robots; percolator and closest frontier are "
                 "similar at complexity 0 and 0.25, the percolator is clearly better at 0.5 and "
                 "0.75, and the gap shrinks at 1.",
        shape_check=check_fig5_26, extra_metrics=_MISSION_EXTRA)


# The radio range is a radio's, not a share of the field: 8 m on the 15 m field and on the
# dissertation's 25 m one (where it leaves the robots out of contact for longer).
def _fig5_21(name: str, title: str, seeds: int, fixed: dict) -> ExperimentSpec:
    return ExperimentSpec(
        name=name, title=title, xlabel="robots", ylabel="total path length (m)",
        runner=MISSION, factors={"robots": [2, 3], "merge": [True, False]},
        x_factor="robots", series_factor="merge", metric="path_to_victim_total",
        seeds=seeds, quick_seeds=1, quick_factors={"robots": [2]},
        fixed={**fixed, "comm": "radio", "radio_range": 8.0, "density": 0.5,
               "strategy": "percolator"},
        quick_fixed={"size": 10.0, "radio_range": 6.0, "time_limit": 40.0, "particles": 5},
        reported="5.4 / fig. 5.21: with a limited radio range, two and three robots; merging "
                 "the maps at the ground station shortens the paths (assuming >= 35 % overlap "
                 "and <= 40 % noise-bound difference).",
        shape_check=check_fig5_21,
        extra_metrics=_MISSION_EXTRA + ("merges_accepted", "merge_translation_error"))


EXPERIMENTS: dict[str, ExperimentSpec] = {
    "fig5_9_same_world": _fig5_9_full(
        "fig5_9_same_world", "Fig. 5.9, section 5.2 protocol: one 25 m world, 20 noise seeds",
        same_world=True, dissertation_sensing=False),
    "fig5_9_worlds": _fig5_9_full(
        "fig5_9_worlds", "Fig. 5.9 over 20 worlds of 25 m", same_world=False,
        dissertation_sensing=False),
    "fig5_9_same_world_ir": _fig5_9_full(
        "fig5_9_same_world_ir", "Fig. 5.9, 5.2 protocol, 16 IR sensors (unlimited range), "
        "Manhattan cost", same_world=True, dissertation_sensing=True, scale=_IR_LIMIT),
    # The same at 15 m (150 x 150 cells), 600 s, run when a 25 m mission with 16 beams took
    # ~6 min of wall time (session 8, under load; 33-52 s on the code of session 13).
    "fig5_9_same_world_ir_15m": _fig5_9_full(
        "fig5_9_same_world_ir_15m", "Fig. 5.9, 5.2 protocol at 15 m, 16 IR sensors, Manhattan "
        "cost", same_world=True, dissertation_sensing=True,
        scale={"size": 15.0, "time_limit": 600.0}),
    "fig5_9_worlds_ir": _fig5_9_full(
        "fig5_9_worlds_ir", "Fig. 5.9 over 20 worlds, 16 IR sensors (unlimited range), "
        "Manhattan cost", same_world=False, dissertation_sensing=True, scale=_IR_LIMIT),
    "fig5_9": ExperimentSpec(
        name="fig5_9", title="Path length until the victim is found (fig. 5.9)",
        xlabel="robots", ylabel="total path length (m)", runner=MISSION,
        factors={"robots": [1, 2, 3], "strategy": ["percolator", "nearest_frontier"]},
        x_factor="robots", series_factor="strategy", metric="path_to_victim_total",
        seeds=20, quick_seeds=1, quick_factors={"robots": [1, 2]},
        fixed={"comm": "unlimited", "density": 0.5, **_MISSION_FIXED},
        quick_fixed={"size": 10.0, "time_limit": 30.0, "particles": 5},
        reported="5.2 / fig. 5.9: one, two and three robots, 20 runs each; more robots give "
                 "shorter paths to the victim, and with three robots the percolator's path is "
                 "about half the nearest-frontier strategy's.",
        shape_check=check_fig5_9, extra_metrics=_MISSION_EXTRA),
    "fig5_26": _fig5_26("fig5_26", "Environment complexity vs. total distance (figs. 5.24-5.26)",
                        seeds=10, fixed=_MISSION_FIXED),
    "fig5_26_full": _fig5_26(
        "fig5_26_full", "Figs. 5.24-5.26 at the dissertation's scale (25 m, SLAM on)",
        seeds=20, fixed={k: v for k, v in _FULL_FIXED.items()
                                if k not in ("density", "scenario_robots")}),
    "fig5_21": _fig5_21("fig5_21", "Limited radio range: with vs. without map merging "
                        "(fig. 5.21)", seeds=10, fixed=_MISSION_FIXED),
    "fig5_21_full": _fig5_21(
        "fig5_21_full", "Fig. 5.21 at the dissertation's scale (25 m, SLAM on)", seeds=20,
        fixed=_FULL_FIXED),
    # 5.4's "robots share their maps when they enter their communication range": the same
    # with maps, merged maps and alignments carried from robot to robot (the relay's
    # store_and_forward), so a robot's map reaches the station through a mate in range later.
    "fig5_21_carry": _fig5_21(
        "fig5_21_carry", "Fig. 5.21 at 25 m, maps carried robot to robot (store and forward)",
        seeds=20, fixed={**_FULL_FIXED, "overrides": {
            **_FULL_FIXED["overrides"], "radio_relay": {"store_and_forward": True}}}),
    "fig5_19": ExperimentSpec(
        name="fig5_19", title="Map-merge success vs. obstacle density (figs. 5.19-5.20)",
        xlabel="obstacle density", ylabel="merge success rate", runner=MERGE,
        factors={"density": [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95]},
        x_factor="density", series_factor=None, metric="success", seeds=10, quick_seeds=1,
        quick_factors={"density": [0.1, 0.6, 0.9]},
        fixed={"overlap": 0.5, "noise_a": 5.0, "noise_diff": 0.0},
        quick_fixed={"world_cells": 160, "window_cells": 100},
        reported="5.3 / figs. 5.19-5.20: about 85 % success at density 0.65-0.75; low below "
                 "0.4 and above 0.85 (too few features); more than 15 % wrong matches break "
                 "the merge.", kind="line", shape_check=check_fig5_19,
        extra_metrics=("error_pct", "translation_error", "overlap_measured",
                       "occupied_share")),
    "fig5_22": ExperimentSpec(
        name="fig5_22", title="Merge error vs. overlap (fig. 5.22)",
        xlabel="overlap (share of each map)", ylabel="merge error (%)", runner=MERGE,
        factors={"overlap": [0.0, 0.1, 0.2, 0.3, 0.4, 0.6, 0.8, 1.0]},
        x_factor="overlap", series_factor=None, metric="error_pct", seeds=10, quick_seeds=1,
        quick_factors={"overlap": [0.0, 0.5, 1.0]},
        # Zero overlap puts the windows 1.1 sides apart: 2.1 x 11 m fits the 25 m world.
        fixed={"density": 0.6, "noise_a": 5.0, "noise_diff": 0.0, "window_cells": 110},
        quick_fixed={"world_cells": 160, "window_cells": 70},
        reported="5.5 / fig. 5.22: about 100 % error at zero overlap, under 5 % from about "
                 "30 % overlap, tending to 0 at full overlap.", kind="line",
        shape_check=check_fig5_22,
        extra_metrics=("success", "translation_error", "overlap_measured")),
    "fig5_23": ExperimentSpec(
        name="fig5_23", title="Merge error vs. noise-bound difference (fig. 5.23)",
        xlabel="noise-bound difference (percentage points)", ylabel="merge error (%)",
        runner=MERGE, factors={"noise_diff": [0.0, 10.0, 20.0, 40.0, 60.0, 80.0, 95.0]},
        x_factor="noise_diff", series_factor=None, metric="error_pct", seeds=10,
        quick_seeds=1, quick_factors={"noise_diff": [0.0, 40.0, 90.0]},
        fixed={"density": 0.6, "overlap": 0.5, "noise_a": 5.0},
        quick_fixed={"world_cells": 160, "window_cells": 100},
        reported="5.5 / fig. 5.23: merge error vs. the difference between two robots' range-"
                 "noise bounds (e.g. 10 % vs 15 % = 5 points): tolerable up to 40 points, "
                 "failing toward 100.", kind="line", shape_check=check_fig5_23,
        extra_metrics=("success", "translation_error")),
}
