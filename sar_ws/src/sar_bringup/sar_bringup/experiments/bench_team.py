"""`./sar bench team`: does the team search as a team? Whole missions through the in-process
runner (`sar_bringup.mission_core.run_core_mission`, the nodes' cores in lockstep) on a fixed
set of world families, 1 robot against the team on the same world and the same victim.

World families (``FAMILIES``; every world comes from the one generator, ``sar_sim.world``):

* ``rubble_0.3`` / ``rubble_0.5`` / ``rubble_0.7``: generated rubble fields of that density;
* ``remnants_0.3`` / ``remnants_0.5`` / ``remnants_0.7``: the same with building remnants
  (rooms with breached walls, ``./sar world --buildings``);
* ``nav2_depot``, ``nav2_tb3_sandbox``, ``nav2_warehouse``: the Nav2 map_server maps vendored
  in tests/data/maps (``./sar world --from-map``);
* ``willow_garage``, ``fetch_office``: windows of public maps of real buildings, vendored in
  tests/data/maps with their sources and licenses (tests/data/maps/SOURCES.md).

Seed s of a family fixes the world (generated families) or the start poses and the victim
(map families) and every noise seed. The world is made for the largest team size; a team of n
robots runs its first n. A lone robot starts from one of the team's starts: with
``--lone-start rotate`` (the default) from start ((s - 1) mod team) + 1, so over seeds every
start is the lone robot's equally often (the generators are not symmetric in their starts:
on the map families the victim lies nearest the first start in about half of the seeds,
`place_in_world` picks it at random and the others farthest from it; on generated fields the
first start, on the west side, is nearest in about 40 %); with ``first`` always from the
first robot's start (the protocol of the bench's results before 2026-12-23); with ``all``
once from each team start, the seed's lone time being the mean over the starts (the expected
time of a robot entering at one of the team's entry points, free of which start a seed's
rotation happened to draw). Each seed runs
every strategy and, for teams, every value of the explorer's ``coordination`` parameter that
the explorer declares (none before it has one); a lone robot has no team mates to coordinate
with and runs once per strategy.

Per cell: success share, median time to the victim (timeouts counted at the time limit: a
censored time), mean time over successes, total path, redundant coverage (laser-mapped
cells seen by more than one robot: issue 17's target) and redundant search (cells the victim
sensor swept from more than one robot's true path, `metrics.search_sweep`). Paired over seeds:
the team's speed-up (time of 1 robot / time of the team), the percolator's speed-up over
nearest frontier (time NF / time percolator) and, with several coordination modes, each mode
against the baseline; each with the Wilcoxon signed-rank test (``experiments.paired``).

Writes into ``--out``: runs.jsonl (raw rows, resumable: an interrupted run goes on where it
stopped), missions.csv (one row per mission), cells.csv, pairs.csv, summary.md (the command,
the commit, the machine load, every table and the targets of issue 17) and run.json. The last
line printed is JSON.
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

RUNNER = "sar_bringup.mission_core:run_core_mission"
STRATEGIES = ("percolator", "nearest_frontier")
BASELINE_COORDINATION = "utility_reduction"   # the dissertation's utility reduction (4.1.2)
# issue 17's targets
TEAM_SPEEDUP_TARGET = 2.5
REDUNDANT_TARGET = 0.20
PERCOLATOR_TARGET = 1.5
PERCOLATOR_TARGET_DENSITIES = (0.5, 0.7)
ALPHA = 0.05
# A mission that found the victim within this (s) had it in sight from its start: no robot or
# strategy could have been faster, so a pair of two such missions says nothing (a map too
# small to put the victim out of sight of every start, e.g. the 5 m TurtleBot3 sandbox).
FOUND_AT_START_S = 1.0


@dataclass(frozen=True)
class Family:
    """A kind of world. ``config`` holds the run_core_mission keys that make it."""

    name: str
    description: str
    config: dict = field(default_factory=dict)
    density: float | None = None       # generated families: the target density
    map_yaml: str = ""                 # map families: path under tests/data/maps


def _generated(density: float, buildings: bool) -> Family:
    name = f"{'remnants' if buildings else 'rubble'}_{density:g}"
    what = "rubble with building remnants" if buildings else "rubble"
    return Family(name, f"generated {what}, density {density:g}",
                  {"density": density, **({"buildings": True} if buildings else {})},
                  density=density)


FAMILIES: dict[str, Family] = {f.name: f for f in (
    *(_generated(d, False) for d in (0.3, 0.5, 0.7)),
    *(_generated(d, True) for d in (0.3, 0.5, 0.7)),
    Family("nav2_depot", "Nav2 depot (simulated, 30 x 15 m)", map_yaml="nav2_depot/depot.yaml"),
    Family("nav2_tb3_sandbox", "Nav2 TurtleBot3 sandbox (simulated; a 19 x 19 m map "
           "around 5 x 5 m of free space, too small to keep the victim out of sight)",
           map_yaml="nav2_tb3_sandbox/tb3_sandbox.yaml"),
    Family("nav2_warehouse", "Nav2 warehouse (simulated, 30 x 50 m)",
           map_yaml="nav2_warehouse/warehouse.yaml"),
    Family("willow_garage", "Willow Garage office, real (25 x 25 m window, 0.1 m)",
           map_yaml="willow_garage/willow_window.yaml"),
    Family("fetch_office", "Fetch Robotics office, real (25 x 25 m window, 0.05 m)",
           map_yaml="fetch_office/fetch_office_window.yaml"),
)}


class BenchInputError(ValueError):
    """A bad option (one line)."""


# ----- what the explorer offers --------------------------------------------------------------

def coordination_modes() -> list[str]:
    """The values of the explorer's ``coordination`` parameter: the tuple its settings are
    validated against, so a new mode appears here by itself."""
    from sar_explore import explorer_config

    return [str(m) for m in explorer_config.COORDINATION_MODES]


def ideal_localisation_available() -> bool:
    """Whether the mission engine offers missions without SLAM (ideal localisation)."""
    import inspect

    from sar_bringup.mission_core import CoreMission

    return "slam" in inspect.signature(CoreMission.__init__).parameters


# ----- the trial grid ------------------------------------------------------------------------

LONE_STARTS = ("rotate", "first", "all")


def lone_start(seed: int, team: int, mode: str = "rotate") -> int:
    """The team start (1-based) a lone robot of this seed starts from: ((seed - 1) mod team)
    + 1 with "rotate", 1 with "first" (with "all": the first of `lone_starts`)."""
    return (int(seed) - 1) % int(team) + 1 if mode == "rotate" else 1


def lone_starts(seed: int, team: int, mode: str = "rotate") -> list[int]:
    """Every team start (1-based) a lone robot of this seed starts from: each of the team's
    with "all" (one lone mission per start), else [`lone_start`]."""
    return list(range(1, int(team) + 1)) if mode == "all" else [lone_start(seed, team, mode)]


def starts_as_grid(row: dict, team: int, mode: str) -> bool:
    """Whether a recorded row's robots start as `trial_grid` starts them in `mode` (a lone
    robot from one of `lone_starts`, a team from its own starts)."""
    robots = int(row["config"].get("robots", 0))
    want = lone_starts(int(row["seed"]), team, mode) if robots == 1 else [1]
    return int(row["config"].get("swap_start", 1)) in want


def trial_grid(families: list[Family], seeds: list[int], robots: list[int],
               strategies: list[str], coordinations: list[str], common: dict,
               maps_dir: Path | None = None, lone: str = "rotate") -> list[tuple[dict, int]]:
    """(config, seed) trials, seed by seed (an interrupted run leaves complete pairs).

    A map family's config names its map relative to the maps folder (``map_yaml``), and
    the folder itself (``maps_dir``) only when it is not the vendored default, so recorded
    rows carry no machine's paths. A lone robot's config says which team start it takes
    (``swap_start``, `lone_starts`) only when that is not the first, so a lone mission from
    the first start is the same row in every mode; with "all" a lone robot runs once from
    each team start."""
    team_world = max(robots)
    grid = []
    for seed in seeds:
        for fam in families:
            base = {**common, **fam.config, "family": fam.name, "scenario_robots": team_world}
            if fam.map_yaml:
                base["map_yaml"] = fam.map_yaml
                if maps_dir is not None:
                    base["maps_dir"] = str(maps_dir)
            for strategy in strategies:
                for n in robots:
                    modes = coordinations if (n > 1 and coordinations) else [None]
                    starts = lone_starts(seed, team_world, lone) if n == 1 else [1]
                    for mode in modes:
                        for start in starts:
                            config = {**base, "robots": n, "strategy": strategy}
                            if start != 1:
                                config["swap_start"] = start
                            if mode is not None:
                                config["coordination"] = mode
                            grid.append((config, seed))
    return grid


def mission_config(config: dict) -> dict:
    """A bench row's config as ``run_core_mission`` / ``core_mission_from_config`` take it
    (``family`` is a label; ``coordination`` and ``explore`` become explorer parameters,
    ``relay`` radio relay parameters; a map family's map is found in its maps folder), so a
    recorded row can be replayed."""
    mission = {k: v for k, v in config.items()
               if k not in ("family", "coordination", "map_yaml", "maps_dir", "explore",
                            "relay")}
    if config.get("map_yaml"):
        from sar_merge.bench import default_maps_dir

        maps_dir = Path(config["maps_dir"]) if config.get("maps_dir") else default_maps_dir()
        mission["from_map"] = str(maps_dir / config["map_yaml"])
    explore = {**(config.get("explore") or {}),
               **({"coordination": config["coordination"]} if "coordination" in config
                  else {})}
    for node, values in (("explore", explore), ("radio_relay", config.get("relay") or {})):
        if values:
            overrides = dict(mission.get("overrides") or {})
            overrides[node] = {**overrides.get(node, {}), **values}
            mission["overrides"] = overrides
    return mission


def run_team_trial(config: dict, seed: int) -> dict:
    """One mission of the bench: ``run_core_mission`` of the row's `mission_config`."""
    from sar_bringup.mission_core import run_core_mission

    mission = mission_config(config)
    commit = _worker_commit()     # before the mission: the code this worker imports
    out = run_core_mission(mission, seed)
    out["commit"] = commit
    return out


_COMMIT: list[str] = []


def _worker_commit() -> str:
    """The commit this worker process imported its code from (read at its first trial)."""
    if not _COMMIT:
        _COMMIT.append(repo_commit())
    return _COMMIT[0]


# ----- statistics ----------------------------------------------------------------------------

def _row_time(row: dict, limit: float) -> tuple[float, bool]:
    """(time to the victim censored at the limit, censored?) of one mission row."""
    from sar_bringup.experiments.paired import censored_times

    r = row["result"]
    ok = bool(r.get("success")) and not r.get("error")
    t = censored_times([float(r.get("time_to_victim", math.nan))], [ok], limit)[0]
    return float(t), not ok


def _found_at_start(row: dict) -> bool:
    """Did the mission find the victim within FOUND_AT_START_S (in sight from its start)?"""
    r = row["result"]
    t = float(r.get("time_to_victim", math.nan))
    return bool(r.get("success")) and not r.get("error") and t <= FOUND_AT_START_S


def _cell_key(config: dict) -> tuple:
    return (config["family"], int(config["robots"]), config["strategy"],
            config.get("coordination") or "")


def _finite(values) -> list[float]:
    return [float(v) for v in values if isinstance(v, int | float) and math.isfinite(float(v))]


def cell_table(rows: list[dict], limit: float) -> list[dict]:
    """Per (family, robots, strategy, coordination): the cell's figures."""
    cells: dict[tuple, list[dict]] = {}
    for row in rows:
        cells.setdefault(_cell_key(row["config"]), []).append(row)
    out = []
    for key in sorted(cells):
        rs = cells[key]
        done = [r for r in rs if not r["result"].get("error")]
        times = [_row_time(r, limit) for r in done]
        reached = [t for t, c in times if not c]
        paths = _finite(r["result"].get("path_length_total") for r in done)
        red = _finite(r["result"].get("redundant_coverage") for r in done)
        # rows recorded before the runner gave the search sweep have none: NaN
        search = _finite(r["result"].get("search_redundant") for r in done)
        seen_not_reached = sum(1 for r in done if not r["result"].get("success")
                               and float(r["result"].get("to_victim_time") or 0.0) > 0.0)
        out.append({
            "family": key[0], "robots": key[1], "strategy": key[2], "coordination": key[3],
            "n": len(rs), "errors": len(rs) - len(done),
            "timeouts_victim_seen": seen_not_reached,
            "found_at_start": sum(1 for r in done if _found_at_start(r)),
            "success_share": (len(reached) / len(done)) if done else math.nan,
            "median_time_censored": float(np.median([t for t, _ in times])) if times
            else math.nan,
            "mean_time_reached": float(np.mean(reached)) if reached else math.nan,
            "median_path_total": float(np.median(paths)) if paths else math.nan,
            "mean_path_total": float(np.mean(paths)) if paths else math.nan,
            "median_redundant_coverage": float(np.median(red)) if red else math.nan,
            "mean_redundant_coverage": float(np.mean(red)) if red else math.nan,
            "median_search_redundant": float(np.median(search)) if search else math.nan,
        })
    return out


POOLED = "all families"


def _by_seed(rows: list[dict], families: list[str], robots: int, strategy: str,
             coordination: str) -> dict[tuple[str, int], list[dict]]:
    """The cell's missions of these families by (family, seed), the pairing key: one
    mission, or a lone robot's from each team start (``--lone-start all``)."""
    out: dict[tuple[str, int], list[dict]] = {}
    for r in rows:
        if r["config"]["family"] in families and not r["result"].get("error") \
                and _cell_key(r["config"])[1:] == (robots, strategy, coordination):
            out.setdefault((r["config"]["family"], int(r["seed"])), []).append(r)
    return out


def _seed_time(rows: list[dict], limit: float) -> tuple[float, bool]:
    """A seed's time to the victim: its mission's, or with a lone robot from each team start
    the mean over the starts (the expected time of a robot entering at one of the team's
    entry points; timeouts counted at the limit, so the mean is censored if one is)."""
    times = [_row_time(r, limit) for r in rows]
    return float(np.mean([t for t, _ in times])), any(c for _, c in times)


def _compare(a_rows: dict[tuple, list[dict]], b_rows: dict[tuple, list[dict]],
             limit: float) -> dict:
    from sar_bringup.experiments.paired import paired_ratio, paired_wilcoxon

    common = sorted(set(a_rows) & set(b_rows))   # (family, seed) keys
    seeds = [s for s in common
             if not (all(map(_found_at_start, a_rows[s]))
                     and all(map(_found_at_start, b_rows[s])))]
    a = [_seed_time(a_rows[s], limit) for s in seeds]
    b = [_seed_time(b_rows[s], limit) for s in seeds]
    args = ([t for t, _ in a], [t for t, _ in b], [c for _, c in a], [c for _, c in b])
    ratio = paired_ratio(*args)
    test = paired_wilcoxon(*args)
    ratio.pop("ratios")
    return {**ratio, "wilcoxon_p": test["p"], "wilcoxon_n": test["n_used"], "seeds": seeds,
            "both_at_start": len(common) - len(seeds)}


def pair_table(rows: list[dict], limit: float, robots: list[int]) -> list[dict]:
    """Paired comparisons per family: the team's speed-up (1 robot vs the largest team, per
    strategy and coordination), the percolator vs nearest frontier (per team size and
    coordination) and every coordination mode vs the baseline (per strategy); with several
    families, each also pooled over all of them (``POOLED``, pairs by family and seed)."""
    cells = {_cell_key(r["config"]) for r in rows}
    families = sorted({c[0] for c in cells})
    lo, hi = min(robots), max(robots)
    out = []
    groups = [(fam, [fam]) for fam in families]
    if len(families) > 1:
        groups.append((POOLED, families))
    for fam, members in groups:
        modes = sorted({c[3] for c in cells if c[0] in members and c[1] == hi})
        for strategy in STRATEGIES:
            for mode in modes:
                solo = _by_seed(rows, members, lo, strategy, "" if lo == 1 else mode)
                team = _by_seed(rows, members, hi, strategy, mode)
                if solo and team:
                    out.append({"family": fam, "comparison": f"{lo} vs {hi} robots",
                                "strategy": strategy, "coordination": mode, "robots": hi,
                                "ratio_meaning": f"time {lo} robot(s) / time {hi} robots",
                                **_compare(solo, team, limit)})
        for n in robots:
            for mode in (modes if n > 1 else [""]):
                nf = _by_seed(rows, members, n, "nearest_frontier", mode)
                perc = _by_seed(rows, members, n, "percolator", mode)
                if nf and perc:
                    out.append({"family": fam, "comparison": "nearest_frontier vs percolator",
                                "strategy": "", "coordination": mode, "robots": n,
                                "ratio_meaning": "time nearest frontier / time percolator",
                                **_compare(nf, perc, limit)})
        base = BASELINE_COORDINATION if BASELINE_COORDINATION in modes else None
        for strategy in STRATEGIES:
            for mode in modes:
                if base is None or mode == base:
                    continue
                b = _by_seed(rows, members, hi, strategy, base)
                m = _by_seed(rows, members, hi, strategy, mode)
                if b and m:
                    out.append({"family": fam, "comparison": f"{base} vs {mode}",
                                "strategy": strategy, "coordination": mode, "robots": hi,
                                "ratio_meaning": f"time {base} / time {mode}",
                                **_compare(b, m, limit)})
    return out


def target_verdicts(cells: list[dict], pairs: list[dict], robots: list[int]) -> list[str]:
    """Issue 17's targets, one line each, as measured (not reached / reached / no data)."""
    hi = max(robots)
    lines = []
    for p in pairs:
        r, pv = p["median_ratio"], p["wilcoxon_p"]
        who = p["strategy"] or f"{p['robots']} robot(s)"
        tag = f"{p['family']}, {who}" + (f", {p['coordination']}" if p["coordination"] else "")
        stats = f"median ratio {_f(r)} (n = {p['n_used']}, p = {_f(pv, 3)})"
        if p["n_used"] == 0:
            lines.append(f"n/a: {p['ratio_meaning']} — {tag}: no informative pair "
                         f"({p['both_at_start']} with the victim in sight from the start in "
                         f"both, {p['both_censored']} timed out in both)")
            continue
        if p["comparison"].endswith(f"vs {hi} robots") and min(robots) == 1:
            ok = math.isfinite(r) and r >= TEAM_SPEEDUP_TARGET
            lines.append(f"{_verdict(ok, r)}: {hi} robots >= "
                         f"{TEAM_SPEEDUP_TARGET}x sooner than 1 — {tag}: {stats}")
        elif p["comparison"] == "nearest_frontier vs percolator":
            density = FAMILIES[p["family"]].density if p["family"] in FAMILIES else None
            strict = density is not None and \
                PERCOLATOR_TARGET_DENSITIES[0] <= density <= PERCOLATOR_TARGET_DENSITIES[1]
            need = PERCOLATOR_TARGET if strict else 1.0
            ok = math.isfinite(r) and r >= need and (not strict or (math.isfinite(pv)
                                                                     and pv < ALPHA))
            lines.append(f"{_verdict(ok, r)}: percolator >= {need}x nearest "
                         f"frontier{f' with p < {ALPHA}' if strict else ''} — {tag}: {stats}")
    for c in cells:
        if c["robots"] == hi and hi > 1 and math.isfinite(c["median_redundant_coverage"]) \
                and c["found_at_start"] < c["n"] - c["errors"]:
            ok = c["median_redundant_coverage"] <= REDUNDANT_TARGET
            lines.append(f"{'met' if ok else 'NOT met'}: redundant coverage <= "
                         f"{REDUNDANT_TARGET:.0%} at {hi} robots — {c['family']}, "
                         f"{c['strategy']}{', ' + c['coordination'] if c['coordination'] else ''}"
                         f": median {c['median_redundant_coverage']:.0%} (n = {c['n']})")
    return lines


def _verdict(ok: bool, value: float) -> str:
    return "no data" if not math.isfinite(value) else ("met" if ok else "NOT met")


def json_safe(value):
    """NaN and infinities as null (strict JSON), recursively."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, np.floating | np.integer):
        return json_safe(value.item())
    return value


def _f(v: float, digits: int = 2) -> str:
    return f"{v:.{digits}g}" if digits == 3 and math.isfinite(v) else \
        (f"{v:.{digits}f}" if math.isfinite(v) else "n/a")


# ----- outputs -------------------------------------------------------------------------------

def repo_commit() -> str:
    """The commit of the code that ran (``git describe``-style: short hash, "+dirty" when the
    work tree has changes to tracked files)."""
    root = Path(__file__).resolve().parent
    try:
        h = subprocess.run(["git", "-C", str(root), "rev-parse", "--short", "HEAD"],
                           capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return (h or "unknown") + ("+dirty" if dirty else "")


def _write_csv(path: Path, rows: list[dict]) -> None:
    keys: list[str] = []
    for r in rows:
        keys += [k for k in r if k not in keys]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: (json.dumps(v) if isinstance(v, list | dict) else v)
                        for k, v in r.items()})


def mission_rows(rows: list[dict]) -> list[dict]:
    """One flat row per mission for missions.csv."""
    out = []
    for r in rows:
        res = r["result"]
        out.append({**{k: r["config"].get(k, "") for k in (
            "family", "robots", "strategy", "coordination", "scenario_robots", "size",
            "time_limit", "particles")}, "seed": r["seed"],
            **{k: json.dumps(r["config"][k], sort_keys=True) if r["config"].get(k) else ""
               for k in ("explore", "radio", "relay")},
            **{k: res.get(k, "") for k in (
                "state", "success", "time_to_victim", "reached_by", "sim_time",
                "path_length_total", "path_length_mean", "redundant_coverage", "coverage",
                "search_redundant", "search_coverage",
                "collisions", "leave_events", "to_victim_time", "density_achieved",
                "wall_seconds",
                "commit", "error")}})
    return out


def write_summary(out: Path, info: dict, cells: list[dict], pairs: list[dict],
                  verdicts: list[str]) -> None:
    lines = ["# `./sar bench team`: does the team search as a team?", "",
             f"Command: `{info['command']}`", "",
             "Missions by the commit that ran them: " + ", ".join(
                 f"`{c}` ({n})" for c, n in sorted(info["mission_commits"].items()))
             + (" (tables made afterwards with --report-only)" if info["report_only"] else "")
             + ".", "",
             f"Commit of this command: `{info['commit']}`; {info['missions']} missions "
             f"({info['errors']} failed to run) in {info['wall_seconds']:.0f} s wall; "
             f"load average {info['load_start']} at the start, {info['load_end']} at the end "
             f"({info['cpus']} CPUs). SLAM: {info['slam']}.", "",
             "Times to the victim that timed out are censored at the time limit "
             f"({info['time_limit']:g} s): medians count them at the limit; a pair in which "
             "both timed out is left out of the ratios and the Wilcoxon test (two-sided, "
             "paired by seed: the same world, start poses and victim), and so is a pair in "
             f"which both found the victim within {FOUND_AT_START_S:g} s (in sight from the "
             "start: nothing to compare). A lone robot starts from "
             + {"rotate": "one of the team's starts in turn (seed s: start ((s - 1) mod "
                          "team) + 1)",
                "all": "each of the team's starts in turn, one mission per start; a seed's "
                       "lone time in the pairs is the mean over its starts (timeouts at the "
                       "limit)",
                }.get(info.get("lone_start", "rotate"), "the team's first start")
             + " (`--lone-start "
             + info.get("lone_start", "rotate") + "`).", "",
             "## Cells", "",
             "| family | robots | strategy | coordination | n | success | median t (s) | "
             "mean t reached (s) | median path (m) | median redundant | median redundant "
             "search | timeouts with the victim in sight | found at the start |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in cells:
        lines.append(f"| {c['family']} | {c['robots']} | {c['strategy']} | "
                     f"{c['coordination'] or '-'} | {c['n']} | {c['success_share']:.0%} | "
                     f"{_f(c['median_time_censored'], 1)} | {_f(c['mean_time_reached'], 1)} | "
                     f"{_f(c['median_path_total'], 1)} | "
                     f"{_f(100 * c['median_redundant_coverage'], 0)} % | "
                     f"{_f(100 * c['median_search_redundant'], 0)} % | "
                     f"{c['timeouts_victim_seen']} | {c['found_at_start']} |")
    lines += ["", "## Paired ratios", "",
              "| family | comparison | strategy | coordination | robots | pairs used | "
              "both timed out | both found at the start | median ratio | ratio of medians | "
              "Wilcoxon p |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for p in pairs:
        lines.append(f"| {p['family']} | {p['ratio_meaning']} | {p['strategy'] or '-'} | "
                     f"{p['coordination'] or '-'} | {p['robots']} | {p['n_used']} | "
                     f"{p['both_censored']} | {p['both_at_start']} | {_f(p['median_ratio'])} | "
                     f"{_f(p['ratio_of_medians'])} | {_f(p['wilcoxon_p'], 3)} |")
    lines += ["", "## Issue 17's targets, as measured", ""] + [f"- {v}" for v in verdicts]
    (out / "summary.md").write_text("\n".join(lines) + "\n")


# ----- command line --------------------------------------------------------------------------

def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--families", default="all",
                        help="comma-separated families or 'all': " + ", ".join(FAMILIES))
    parser.add_argument("--seeds", type=int, default=10,
                        help="seeds per family (1..N; default 10, 20 for the figures)")
    parser.add_argument("--first-seed", type=int, default=1, help="first seed (default 1)")
    parser.add_argument("--robots", default="1,3", help="team sizes (default 1,3)")
    parser.add_argument("--strategies", default=",".join(STRATEGIES),
                        help="explorer strategies (default percolator,nearest_frontier)")
    parser.add_argument("--coordination", default="all",
                        help="coordination modes for teams: 'all' (every one the explorer "
                             "declares) or a comma list")
    parser.add_argument("--time-limit", type=float, default=600.0,
                        help="sim seconds per mission (default 600)")
    parser.add_argument("--size", type=float, default=25.0,
                        help="side of the generated worlds (m, default 25)")
    parser.add_argument("--slam", choices=("on", "off"), default="on",
                        help="'off' = ideal localisation, where the engine offers it")
    parser.add_argument("--particles", type=int, default=None,
                        help="SLAM particles (default: slam.yaml's)")
    parser.add_argument("--comm", choices=("unlimited", "radio"), default="unlimited",
                        help="communication (default unlimited: known starts, joint map)")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes (default 1)")
    parser.add_argument("--out", default="docs/results/bench_team",
                        help="output folder (default docs/results/bench_team)")
    parser.add_argument("--report-only", action="store_true",
                        help="run nothing: tables and targets from the missions already in "
                             "--out's runs.jsonl (e.g. while a run goes on, or after one was "
                             "cut short)")
    parser.add_argument("--explore", action="append", default=[], metavar="NAME=VALUE",
                        help="an explorer parameter for every mission (repeatable), e.g. "
                             "team_search=true; recorded in each row's config")
    parser.add_argument("--radio", action="append", default=[], metavar="NAME=VALUE",
                        help="a radio parameter for every mission (repeatable; with --comm "
                             "radio), e.g. multi_hop=true; recorded in each row's config")
    parser.add_argument("--relay", action="append", default=[], metavar="NAME=VALUE",
                        help="a radio relay parameter for every mission (repeatable; with "
                             "--comm radio), e.g. store_and_forward=true; recorded in each "
                             "row's config")
    parser.add_argument("--maps", default=None,
                        help="folder of the vendored maps (default: tests/data/maps)")
    parser.add_argument("--lone-start", choices=LONE_STARTS, default="rotate",
                        help="the team start a lone robot takes: 'rotate' (default; seed s "
                             "takes start ((s - 1) mod team) + 1), 'first' (always r1's) or "
                             "'all' (one lone mission from each start; pairs use their mean)")


def _parse(args: argparse.Namespace) -> dict:
    """Checked options -> settings; raises BenchInputError with the one-line reason."""
    from sar_bringup.experiments.bench import team_sizes

    names = list(FAMILIES) if args.families == "all" else \
        [f.strip() for f in str(args.families).split(",") if f.strip()]
    bad = [f for f in names if f not in FAMILIES]
    if bad or not names:
        raise BenchInputError(f"--families: unknown {bad or names!r}; known: "
                              f"{', '.join(FAMILIES)}")
    if not 1 <= args.seeds <= 1000:
        raise BenchInputError(f"--seeds must be in 1..1000, got {args.seeds}")
    if args.first_seed < 0:
        raise BenchInputError(f"--first-seed must be >= 0, got {args.first_seed}")
    try:
        robots = sorted(team_sizes(args.robots))
    except ValueError as e:
        raise BenchInputError(str(e)) from None
    strategies = [s.strip() for s in str(args.strategies).split(",") if s.strip()]
    from sar_explore.explorer_config import STRATEGIES as KNOWN

    if not strategies or any(s not in KNOWN for s in strategies):
        raise BenchInputError(f"--strategies must be among {', '.join(KNOWN)}, got "
                              f"{args.strategies!r}")
    declared = coordination_modes()
    if args.coordination == "all":
        coordinations = declared
    else:
        coordinations = [c.strip() for c in str(args.coordination).split(",") if c.strip()]
        if not declared:
            raise BenchInputError("--coordination: this explorer has no 'coordination' "
                                  "parameter")
        if not coordinations or any(c not in declared for c in coordinations):
            raise BenchInputError(f"--coordination must be 'all' or among "
                                  f"{', '.join(declared)}, got {args.coordination!r}")
    if not (math.isfinite(args.time_limit) and args.time_limit > 0):
        raise BenchInputError(f"--time-limit must be > 0, got {args.time_limit}")
    if not (math.isfinite(args.size) and 5.0 <= args.size <= 200.0):
        raise BenchInputError(f"--size must be in 5..200 m, got {args.size}")
    if args.particles is not None and not 1 <= args.particles <= 1000:
        raise BenchInputError(f"--particles must be in 1..1000, got {args.particles}")
    if args.jobs < 1:
        raise BenchInputError(f"--jobs must be >= 1, got {args.jobs}")
    if args.slam == "off" and not ideal_localisation_available():
        raise BenchInputError("--slam off: this mission engine has no ideal-localisation "
                              "mode; run SLAM with fewer particles instead (--particles N)")
    from sar_merge.bench import default_maps_dir

    maps_dir = Path(args.maps).resolve() if args.maps else None
    families = [FAMILIES[n] for n in names]
    look_in = maps_dir or default_maps_dir()
    missing = [str(look_in / f.map_yaml) for f in families
               if f.map_yaml and not (look_in / f.map_yaml).is_file()]
    if missing:
        raise BenchInputError(f"--maps: map file(s) not found: {', '.join(missing)}")
    common = {"size": float(args.size), "time_limit": float(args.time_limit),
              "comm": args.comm}
    explore = explore_overrides(getattr(args, "explore", None) or [])
    if explore:
        common["explore"] = explore
    radio = radio_overrides(getattr(args, "radio", None) or [])
    if radio:
        if args.comm != "radio":
            raise BenchInputError("--radio: radio parameters need --comm radio")
        common["radio"] = radio
    relay = relay_overrides(getattr(args, "relay", None) or [])
    if relay:
        if args.comm != "radio":
            raise BenchInputError("--relay: relay parameters need --comm radio")
        common["relay"] = relay
    if args.particles is not None:
        common["particles"] = int(args.particles)
    if args.slam == "off":
        common["slam"] = False
    return {"families": families, "seeds": list(range(args.first_seed,
                                                      args.first_seed + args.seeds)),
            "robots": robots, "strategies": strategies, "coordinations": coordinations,
            "common": common, "maps_dir": maps_dir,
            "lone_start": getattr(args, "lone_start", "rotate")}


def typed_overrides(items: list[str], defaults: dict, option: str, what: str) -> dict:
    """``NAME=VALUE`` items -> {NAME: value}, NAME one of ``defaults`` and the value typed
    like its default (bool: true / false; int, float, str); raises BenchInputError naming
    ``option`` (e.g. "--explore") and the item."""
    out: dict = {}
    for item in items:
        name, sep, text = str(item).partition("=")
        name, text = name.strip(), text.strip()
        if not sep or name not in defaults:
            raise BenchInputError(f"{option} {item!r}: expected NAME=VALUE with NAME {what}")
        default = defaults[name]
        try:
            if isinstance(default, bool):
                if text.lower() not in ("true", "false"):
                    raise ValueError(text)
                value = text.lower() == "true"
            elif isinstance(default, int | float | str):
                value = type(default)(text)
            else:
                raise ValueError(text)
        except ValueError:
            raise BenchInputError(f"{option} {item!r}: {name} takes a "
                                  f"{type(default).__name__}") from None
        out[name] = value
    return out


def explore_overrides(items: list[str]) -> dict:
    """``NAME=VALUE`` items -> explorer parameters, checked against the node's parameter
    table and typed like each parameter's default; raises BenchInputError."""
    from sar_explore.explore_settings import PARAMETERS

    out = typed_overrides(items, {k: v[0] for k, v in PARAMETERS.items()}, "--explore",
                          "an explorer parameter")
    if "coordination" in out:
        raise BenchInputError("--explore coordination: use --coordination")
    return out


def radio_overrides(items: list[str]) -> dict:
    """``NAME=VALUE`` items -> radio parameters (`sar_sim.radio.RadioParams` fields), typed
    like each field's default and checked by RadioParams; raises BenchInputError."""
    from dataclasses import fields

    from sar_sim.radio import RadioParams

    defaults = {f.name: f.default for f in fields(RadioParams)}
    out = typed_overrides(items, defaults, "--radio", "one of " + ", ".join(sorted(defaults)))
    try:
        RadioParams.from_dict(out)
    except (TypeError, ValueError) as e:
        raise BenchInputError(f"--radio: {e}") from None
    return out


def relay_overrides(items: list[str]) -> dict:
    """``NAME=VALUE`` items -> radio relay parameters (the relay component's, typed like the
    node's defaults and checked by the component); raises BenchInputError."""
    from sar_sim.relay import COMPONENT_DEFAULTS, relay_from_parameters

    defaults = {k: v for k, v in COMPONENT_DEFAULTS.items() if k != "unlimited"}  # --comm
    out = typed_overrides(items, defaults, "--relay", "one of " + ", ".join(sorted(defaults)))
    try:
        relay_from_parameters(["r1"], out)
    except ValueError as e:
        raise BenchInputError(f"--relay: {e}") from None
    return out


def _recorded_rows(out: Path) -> list[dict]:
    """The missions recorded in out/runs.jsonl (a line cut by an interrupted run skipped)."""
    log = out / "runs.jsonl"
    rows = []
    if log.is_file():
        for line in log.read_text().splitlines():
            try:
                row = json.loads(line)
                if isinstance(row.get("config"), dict) and "result" in row and "seed" in row:
                    rows.append(row)
            except ValueError:
                continue
    return rows


def main(args: argparse.Namespace) -> int:
    from sar_bringup.experiments.figures import ExperimentSpec, run_trials
    from sar_common.outputs import OutputPathError, check_output

    try:
        s = _parse(args)
        out = Path(args.out)
        try:
            check_output(out, folder=True, option="--out")
        except OutputPathError as e:
            raise BenchInputError(str(e)) from None
    except BenchInputError as e:
        print(f"sar bench team: {e}", file=sys.stderr)
        return 2
    grid = trial_grid(s["families"], s["seeds"], s["robots"], s["strategies"],
                      s["coordinations"], s["common"], s["maps_dir"], s["lone_start"])
    spec = ExperimentSpec(name="bench_team", title="team bench", xlabel="", ylabel="",
                          runner="sar_bringup.experiments.bench_team:run_team_trial",
                          factors={}, x_factor="robots", series_factor=None,
                          metric="time_to_victim", seeds=len(s["seeds"]), quick_seeds=1)
    command = "./sar bench team " + " ".join(sys.argv[3:]) if sys.argv[1:3] == \
        ["bench", "team"] else "./sar bench team " + " ".join(sys.argv[1:])
    commit = repo_commit()      # the code as it starts (workers import it then)
    load_start = round(os.getloadavg()[0], 2)
    t0 = time.monotonic()
    slam = ("ideal localisation" if s["common"].get("slam") is False else
            f"on, {s['common'].get('particles', 'slam.yaml default')} particles")
    print(f"bench team: {len(grid)} missions ({len(s['families'])} families x "
          f"{len(s['seeds'])} seeds), robots {s['robots']}, strategies {s['strategies']}, "
          f"coordination {s['coordinations'] or 'none declared'}; SLAM {slam}", flush=True)
    if args.report_only:
        # every recorded mission of these families, seeds, team sizes and strategies, also
        # those run by code with other settings (e.g. before the explorer had a coordination
        # parameter: their coordination reads "-")
        rows = [row for row in _recorded_rows(out)
                if row["config"].get("family") in {f.name for f in s["families"]}
                and int(row["seed"]) in s["seeds"]
                and int(row["config"].get("robots", 0)) in s["robots"]
                and row["config"].get("strategy") in s["strategies"]
                and starts_as_grid(row, max(s["robots"]), s["lone_start"])]
    else:
        rows = run_trials(spec, out, False, args.jobs, grid=grid)
    limit = float(s["common"]["time_limit"])
    cells = cell_table(rows, limit)
    pairs = pair_table(rows, limit, s["robots"])
    verdicts = target_verdicts(cells, pairs, s["robots"])
    row_commits: dict[str, int] = {}
    for r in rows:
        c = str(r["result"].get("commit") or "not recorded")
        row_commits[c] = row_commits.get(c, 0) + 1
    info = {"command": command, "commit": commit, "mission_commits": row_commits,
            "report_only": bool(args.report_only), "missions": len(rows),
            "errors": sum(1 for r in rows if r["result"].get("error")),
            "wall_seconds": time.monotonic() - t0, "load_start": load_start,
            "load_end": round(os.getloadavg()[0], 2), "cpus": os.cpu_count(), "slam": slam,
            "time_limit": limit, "families": [f.name for f in s["families"]],
            "seeds": s["seeds"], "robots": s["robots"], "strategies": s["strategies"],
            "coordinations": s["coordinations"], "lone_start": s["lone_start"]}
    _write_csv(out / "missions.csv", mission_rows(rows))
    _write_csv(out / "cells.csv", cells)
    _write_csv(out / "pairs.csv", pairs)
    write_summary(out, info, cells, pairs, verdicts)
    (out / "run.json").write_text(json.dumps(json_safe(info), indent=1) + "\n")
    for v in verdicts:
        print(v, flush=True)
    print(f"summary: {out / 'summary.md'}", flush=True)
    print(json.dumps(json_safe({
        "benchmark": "team", **info, "wall_seconds": round(info["wall_seconds"], 1),
        "cells": cells, "pairs": [{k: v for k, v in p.items() if k != "seeds"}
                                  for p in pairs]})))
    return 0 if rows and info["errors"] < len(rows) else 1
