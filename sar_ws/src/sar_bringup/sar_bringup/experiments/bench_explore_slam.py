"""`./sar bench explore-slam`: the explorer's acceptance with the simulator and SLAM in lockstep.

Issue 5's targets, measured on the whole mission through the cores the nodes run
(`sar_bringup.mission_core`: simulator, SLAM particle filter, explorer, radio, merge):

(a) one robot in a 25 m x 25 m world of density 0.3 reaches the victim in >= 9 of 10 seeds
    with no collision;
(b) with three robots the team's summed path length is shorter than one robot's on the same
    seeds.

For every team size in ``--robots`` and every seed it runs one mission and prints one line;
the last line is one JSON document: per team size the successes, runs, collisions, per-seed
path lengths (summed over the team, m, ground truth) and their mean, and -- with more than
one team size -- the comparison of each larger team's summed path against the smallest
team's per seed and on the mean.

Worlds. ``./sar world`` draws the start poses before the obstacles, so a 1-robot and a
3-robot world of the same seed differ. ``--same-world`` generates every seed's world once
for the largest team and runs the smaller teams as the first robots of that scenario (same
obstacles, same victim, r1 at the same start), which makes (b) a paired comparison -- but
not a neutral one: the generator keeps the victim `victim_min_distance` (0.35 of the side,
8.75 m at 25 m) from every start of the world, so in a 3-robot world a lone r1 searches for a
victim that is also known to be away from two starts it never uses. Measured on seeds 0-9
(25 m, density 0.3): 58 % of the free area lies within 8.75 m of some start of the 3-robot
worlds, against 21 % within 8.75 m of r1 alone; so with ``--same-world`` the single robot's
victim is confined to 42 % of the free area instead of 79 % in its own world, while the team
starts in the 58 % that holds no victim by construction. Issue 5 (b) is judged on the default
(each team size in the world `./sar world --robots N --seed S` generates for it); use
``--same-world`` for variance-reduced comparisons of explorer settings at one team size.

A `sar` subcommand module: `add_arguments(parser)` and `main(args) -> int` (0 every run
reached the victim without collision, 1 otherwise, 2 bad input).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

STRATEGIES = ("percolator", "nearest_frontier", "utility")


def _parse_value(text: str):
    """A parameter value from the command line: JSON if it parses (numbers, booleans,
    lists), else the string itself."""
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(10)),
                        help="world seeds (default 0..9)")
    parser.add_argument("--robots", default="1",
                        help="team sizes, comma separated (e.g. 1,3 for the comparison)")
    parser.add_argument("--density", type=float, default=0.3, help="obstacle density 0..1")
    parser.add_argument("--size", type=float, default=25.0, help="world side (m)")
    parser.add_argument("--strategy", choices=STRATEGIES, default="percolator")
    parser.add_argument("--particles", type=int, default=None,
                        help="SLAM particles (default: sar_slam's slam.yaml)")
    parser.add_argument("--comm", choices=("unlimited", "radio"), default="unlimited",
                        help="'unlimited' (fig. 5.9: known starts, joint map) or 'radio'")
    parser.add_argument("--time-limit", type=float, default=900.0, help="sim seconds per run")
    parser.add_argument("--wall-limit", type=float, default=None,
                        help="abort one mission after this many wall seconds")
    parser.add_argument("--same-world", action="store_true",
                        help="smaller teams run as the first robots of the largest team's "
                             "world (paired, but the victim is then also kept away from the "
                             "absent robots' starts: see the module docstring)")
    parser.add_argument("--world-robots", type=int, default=None,
                        help="with --same-world: the team size the worlds are generated for "
                             "(default the largest in --robots), so one team size can be run "
                             "alone on the worlds of a comparison")
    parser.add_argument("--explore", action="append", default=[], metavar="NAME=VALUE",
                        help="explorer parameter override (repeatable), e.g. "
                             "--explore unknown_is_obstacle=false")
    parser.add_argument("--baseline", default="",
                        help="JSON document of an earlier run of this bench: its teams are "
                             "reused instead of re-run (same seeds, density, size, strategy, "
                             "comm, particles, time limit and overrides required)")
    parser.add_argument("--out", default="", help="also write the JSON document here")


def _mission(config: dict, seed: int, world_robots: int | None) -> dict:
    """One mission. With `world_robots` larger than the team, the world is generated for
    `world_robots` robots and the team is its first robots; otherwise `run_core_mission`."""
    from sar_bringup.mission_core import CoreMission, CoreMissionError, run_core_mission

    n = int(config["robots"])
    if world_robots is None or world_robots == n:
        return run_core_mission(config, seed)
    from sar_bringup.mission.run_mission import MissionInputError, generate_world_files

    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="sar_bench_explore_") as tmp:
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                path = generate_world_files(Path(tmp) / "world", density=config["density"],
                                            seed=int(seed), n_robots=int(world_robots),
                                            size=config["size"], radio_range=10.0,
                                            extra=["--noise-pct", "0"])
        except MissionInputError as e:
            raise CoreMissionError(str(e)) from None
        mission = CoreMission(path, robot_ids=[f"r{i + 1}" for i in range(n)],
                              strategy=config["strategy"], comm=config["comm"], seed=int(seed),
                              time_limit=config["time_limit"], particles=config["particles"],
                              overrides=config.get("overrides") or {})
        out = mission.run(wall_limit=config.get("wall_limit"))
    out["wall_seconds"] = time.monotonic() - t0
    return out


def _summary(runs: list[dict]) -> dict:
    lengths = np.array([r["path_length_total_m"] for r in runs], dtype=float)
    ok = np.array([r["success"] for r in runs], dtype=bool)
    return {
        "successes": int(ok.sum()), "runs": len(runs),
        "collisions": int(sum(r["collisions"] for r in runs)),
        "path_length_total_m": {str(r["seed"]): r["path_length_total_m"] for r in runs},
        "path_length_total_mean_m": round(float(lengths.mean()), 2) if runs else None,
        "path_length_total_std_m": round(float(lengths.std()), 2) if runs else None,
        "path_length_success_mean_m": round(float(lengths[ok].mean()), 2) if ok.any()
        else None,
        "time_to_victim_s": {str(r["seed"]): r["time_to_victim_s"] for r in runs},
    }


def _comparison(base: dict, other: dict, seeds: list[int]) -> dict:
    """Other team's summed path vs the base team's per seed (shorter = True) and on means."""
    per = {}
    for s in seeds:
        a, b = base["path_length_total_m"][str(s)], other["path_length_total_m"][str(s)]
        per[str(s)] = {"base_m": a, "team_m": b, "team_shorter": bool(b < a)}
    return {"per_seed": per,
            "team_shorter_count": int(sum(v["team_shorter"] for v in per.values())),
            "base_mean_m": base["path_length_total_mean_m"],
            "team_mean_m": other["path_length_total_mean_m"],
            "team_mean_shorter": bool(other["path_length_total_mean_m"]
                                      < base["path_length_total_mean_m"])}


def main(args: argparse.Namespace) -> int:
    from sar_bringup.experiments.bench import team_sizes
    from sar_bringup.mission_core import CoreMissionError

    try:
        teams = team_sizes(args.robots)
    except ValueError as e:
        print(f"bench explore-slam: {e}", file=sys.stderr)
        return 2
    if not (0.0 <= args.density <= 1.0 and args.time_limit > 0 and args.size > 0):
        print("bench explore-slam: need 0 <= density <= 1, time-limit > 0, size > 0",
              file=sys.stderr)
        return 2
    if args.particles is not None and args.particles < 1:
        print("bench explore-slam: particles must be >= 1", file=sys.stderr)
        return 2
    overrides: dict = {}
    for item in args.explore:
        name, sep, value = item.partition("=")
        if not sep or not name:
            print(f"bench explore-slam: --explore wants NAME=VALUE, got {item!r}",
                  file=sys.stderr)
            return 2
        overrides[name.strip()] = _parse_value(value.strip())
    if args.world_robots is not None and (not args.same_world
                                          or args.world_robots < max(teams)):
        print("bench explore-slam: --world-robots needs --same-world and at least the "
              "largest team size", file=sys.stderr)
        return 2
    world_robots = (args.world_robots or max(teams)) if args.same_world else None
    results: dict[str, dict] = {}
    if args.baseline:
        try:
            with open(args.baseline, encoding="utf-8") as fh:
                prev = json.loads(fh.read().strip().splitlines()[-1])
        except (OSError, json.JSONDecodeError, IndexError) as e:
            print(f"bench explore-slam: cannot read --baseline {args.baseline}: {e}",
                  file=sys.stderr)
            return 2
        want = {"density": args.density, "size": args.size, "strategy": args.strategy,
                "comm": args.comm, "particles": args.particles,
                "time_limit_s": args.time_limit, "seeds": list(args.seeds),
                "same_world": bool(args.same_world), "explore_overrides": overrides}
        bad = [k for k, v in want.items() if prev.get(k) != v]
        if bad:
            print(f"bench explore-slam: --baseline differs in {bad}", file=sys.stderr)
            return 2
        results.update({k: v for k, v in prev.get("teams", {}).items()
                        if int(k) in teams})
    for n in teams:
        if str(n) in results:
            print(f"robots {n}: reused from {args.baseline}", flush=True)
            continue
        config = {"robots": n, "density": float(args.density), "size": float(args.size),
                  "strategy": args.strategy, "comm": args.comm,
                  "time_limit": float(args.time_limit), "particles": args.particles,
                  "overrides": {"explore": dict(overrides)} if overrides else {},
                  "wall_limit": args.wall_limit}
        runs = []
        for seed in args.seeds:
            try:
                out = _mission(config, seed, world_robots)
            except CoreMissionError as e:
                print(f"bench explore-slam: {e}", file=sys.stderr)
                return 2
            rec = {"seed": seed, "robots": n, "success": bool(out["success"]),
                   "state": out["state"],
                   "time_to_victim_s": None if not math.isfinite(out["time_to_victim"])
                   else round(float(out["time_to_victim"]), 2),
                   "path_length_total_m": round(float(out["path_length_total"]), 2),
                   "path_length_per_robot_m": [round(float(v), 2)
                                               for v in out["path_length_per_robot"]],
                   "collisions": int(out["collisions"]),
                   "coverage": round(float(out["coverage"]), 3),
                   "wall_s": round(float(out["wall_seconds"]), 1)}
            runs.append(rec)
            print(f"robots {n} seed {seed}: {rec['state']}"
                  f" t={rec['time_to_victim_s'] if rec['success'] else out['sim_time']:.1f} s"
                  f" path {rec['path_length_total_m']:.1f} m {rec['path_length_per_robot_m']}"
                  f" collisions {rec['collisions']} coverage {rec['coverage']:.2f}"
                  f" wall {rec['wall_s']:.0f} s", flush=True)
        results[str(n)] = {**_summary(runs), "per_seed": runs}
    doc = {"benchmark": "explore-slam", "density": args.density, "size": args.size,
           "strategy": args.strategy, "comm": args.comm, "particles": args.particles,
           "time_limit_s": args.time_limit, "seeds": list(args.seeds),
           "same_world": bool(args.same_world), "world_robots": world_robots,
           "explore_overrides": overrides, "baseline": args.baseline or None,
           "teams": {str(n): results[str(n)] for n in teams}}
    base = str(min(teams))
    if len(teams) > 1:
        doc["comparison"] = {str(n): _comparison(results[base], results[str(n)], args.seeds)
                             for n in teams if str(n) != base}
    text = json.dumps(doc)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    print(text)
    ok = all(r["success"] and r["collisions"] == 0
             for t in results.values() for r in t["per_seed"])
    return 0 if ok else 1


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(p)
    sys.exit(main(p.parse_args()))
