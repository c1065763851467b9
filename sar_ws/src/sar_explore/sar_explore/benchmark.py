"""Closed-loop benchmark of the explorer on generated rubble worlds (true pose, no SLAM).

Runs, on `sar_sim.world.generate_world` worlds for a list of seeds, either `ideal_loop`
(one robot, ideal sensor, this package's own kinematics) or `sim_loop` (the project's
simulator core sar_sim.simulator: noisy laser, acceleration limits, exact collisions; one or
more robots sharing goals) and writes one JSON document: per seed success, time, path length,
collisions; and the summary (success count, mean/std path length). A `sar` subcommand
module: `add_arguments(parser)` and `main(args) -> int` (0 every run reached the victim,
1 some run did not, 2 bad input).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

from sar_explore.explorer import STRATEGIES, ExplorerConfig
from sar_explore.ideal_loop import IdealLoop


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seeds", type=int, nargs="+", default=list(range(10)),
                        help="world seeds (default 0..9)")
    parser.add_argument("--density", type=float, default=0.3, help="obstacle density 0..1")
    parser.add_argument("--strategy", choices=STRATEGIES, default="percolator")
    parser.add_argument("--cost-model", choices=("wavefront", "manhattan"), default="wavefront")
    parser.add_argument("--cluster", action="store_true",
                        help="use the percolation-cluster estimate on U_I")
    parser.add_argument("--max-time", type=float, default=900.0, help="sim seconds per run")
    parser.add_argument("--size", type=float, default=25.0, help="world side (m)")
    parser.add_argument("--loop", choices=("sim", "ideal"), default="sim",
                        help="sar_sim simulator core (default) or the ideal-sensor loop")
    parser.add_argument("--robots", type=int, default=1, help="team size (sim loop only)")
    parser.add_argument("--no-share", action="store_true",
                        help="robots do not announce goals to each other")
    parser.add_argument("--out", default="", help="write the JSON here (default stdout)")


def run_seed(seed: int, density: float, cfg: ExplorerConfig, max_time: float,
             size: float = 25.0) -> dict:
    """One mission on world `seed`; returns the per-run record."""
    from sar_sim.world import WorldParams, generate_world

    gen = generate_world(WorldParams(size_x=size, size_y=size, density=density, n_robots=1,
                                     n_victims=1), seed)
    loop = IdealLoop(gen.world.occupied, gen.world.meta, gen.starts[0], gen.victims[0], cfg)
    t0 = time.perf_counter()
    res = loop.run(max_time, stop_when_explored=True)
    wall = time.perf_counter() - t0
    return {"seed": seed, "density_achieved": round(gen.density_achieved, 4),
            "success": res.success, "time_s": round(res.time, 2),
            "path_length_m": round(res.path_length, 3), "collisions": res.collisions,
            "final_state": res.final_state, "victim_detected": res.victim_detected,
            "wall_s": round(wall, 2), "ms_per_step": round(1000 * wall / max(res.steps, 1), 2)}


def run_seed_sim(seed: int, density: float, cfg: ExplorerConfig, max_time: float,
                 size: float = 25.0, robots: int = 1, share: bool = True) -> dict:
    """One team mission on world `seed` with the sar_sim simulator core."""
    from sar_explore.sim_loop import SimLoop
    from sar_sim.scenario import RobotSpec, VictimSpec
    from sar_sim.simulator import MultiRobotSimulator
    from sar_sim.world import WorldParams, generate_world

    gen = generate_world(WorldParams(size_x=size, size_y=size, density=density,
                                     n_robots=robots, n_victims=1), seed)
    specs = [RobotSpec(f"r{i + 1}", float(p[0]), float(p[1]), float(p[2]))
             for i, p in enumerate(gen.starts)]
    vics = [VictimSpec(f"v{i + 1}", float(v[0]), float(v[1])) for i, v in enumerate(gen.victims)]
    sim = MultiRobotSimulator(gen.world, seed=seed, robots=specs, victims=vics)
    loop = SimLoop(sim, cfg, share_goals=share)
    t0 = time.perf_counter()
    res = loop.run(max_time)
    wall = time.perf_counter() - t0
    return {"seed": seed, "density_achieved": round(gen.density_achieved, 4),
            "success": res.success, "reached_by": res.reached_by, "time_s": round(res.time, 2),
            "path_length_m": round(res.total_path_length, 3),
            "path_lengths_m": {k: round(v, 3) for k, v in res.path_lengths.items()},
            "collisions": res.collisions, "wall_s": round(wall, 2),
            "ms_per_step": round(1000 * wall / max(res.steps, 1), 2),
            "explorer_stats": {rid: _rounded(e.stats) for rid, e in loop.explorers.items()}}


def _rounded(stats: dict) -> dict:
    """Explorer diagnostics with times (s) and distances (m) rounded to 0.1."""
    return {k: ({s: round(v, 1) for s, v in val.items()} if isinstance(val, dict) else val)
            for k, val in stats.items()}


def main(args: argparse.Namespace) -> int:
    if not 0.0 <= args.density <= 1.0:
        print(f"density must be in [0, 1], got {args.density}", file=sys.stderr)
        return 2
    if not args.max_time > 0:
        print(f"max-time must be > 0, got {args.max_time}", file=sys.stderr)
        return 2
    cfg = ExplorerConfig(strategy=args.strategy, cost_model=args.cost_model,
                         use_cluster_estimate=bool(args.cluster))
    if args.robots < 1 or (args.loop == "ideal" and args.robots != 1):
        print("robots must be >= 1 (and 1 with --loop ideal)", file=sys.stderr)
        return 2
    if args.loop == "ideal":
        runs = [run_seed(s, args.density, cfg, args.max_time, args.size) for s in args.seeds]
    else:
        runs = [run_seed_sim(s, args.density, cfg, args.max_time, args.size, args.robots,
                             not args.no_share) for s in args.seeds]
    lengths = np.array([r["path_length_m"] for r in runs if r["success"]])
    doc = {"benchmark": f"sar_explore closed loop ({args.loop}), true pose, no SLAM",
           "robots": args.robots, "share_goals": not args.no_share,
           "density": args.density, "strategy": args.strategy, "cost_model": args.cost_model,
           "cluster_estimate": bool(args.cluster), "max_time_s": args.max_time,
           "successes": int(sum(r["success"] for r in runs)), "runs": len(runs),
           "collisions": int(sum(r["collisions"] for r in runs)),
           "path_length_mean_m": round(float(lengths.mean()), 2) if lengths.size else None,
           "path_length_std_m": round(float(lengths.std()), 2) if lengths.size else None,
           "per_seed": runs}
    text = json.dumps(doc, indent=2)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    else:
        print(text)
    return 0 if doc["successes"] == doc["runs"] else 1


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_arguments(p)
    sys.exit(main(p.parse_args()))
