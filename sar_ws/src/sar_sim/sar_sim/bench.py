"""`./sar bench sim`: how much faster than real time the simulator runs.

Free-running, no consumers: 360-beam lasers at 10 Hz (one scan per 0.1 s step), robots
driven by a cheap reactive wander rule so they move, turn and touch obstacles. For 1, 3 and
10 robots it times the core step loop (MultiRobotSimulator.step only, wall clock and process
CPU time); optionally also the ROS node (SimNode, real_time_factor 0, publishing everything),
labelled separately. The last printed line is JSON with ``real_time_factor`` per robot count.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from sar_common.domain import DomainError, claim_domain
from sar_sim.scenario import LaserSpec, RobotSpec, Scenario, VictimSpec, save_scenario
from sar_sim.simulator import MultiRobotSimulator, StepResult
from sar_sim.world import WorldParams, generate_world, save_world


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robots", default="1,3,10", help="robot counts, comma separated")
    parser.add_argument("--sim-seconds", type=float, default=60.0,
                        help="simulated seconds per robot count (default 60)")
    parser.add_argument("--density", type=float, default=0.5, help="world obstacle density")
    parser.add_argument("--seed", type=int, default=0, help="world and noise seed")
    parser.add_argument("--ros", action=argparse.BooleanOptionalAction, default=True,
                        help="also time the ROS node publishing (3 robots)")
    parser.add_argument("--ros-wall-seconds", type=float, default=5.0,
                        help="wall seconds for the ROS node measurement")


def _wander(result: StepResult | None, ids: tuple[str, ...], rng: np.random.Generator,
            turn: dict[str, float]) -> dict[str, tuple[float, float]]:
    """Drive forward; turn away (keeping the direction for a while) when the front is close."""
    cmds = {}
    for rid in ids:
        scan = None if result is None else result.robot(rid).scan
        if scan is not None:
            n = scan.size
            front = scan[n // 2 - n // 12: n // 2 + n // 12]  # beams within +-30 deg ahead
            if np.min(front) < 0.7:
                if turn.get(rid, 0.0) == 0.0:
                    turn[rid] = float(rng.choice([-1.2, 1.2]))
                cmds[rid] = (0.0, turn[rid])
                continue
        turn[rid] = 0.0
        cmds[rid] = (0.5, float(rng.uniform(-0.3, 0.3)))
    return cmds


def _core(world, starts: np.ndarray, n: int, sim_seconds: float, seed: int) -> dict:
    specs = [RobotSpec(f"r{i + 1}", *starts[i], laser=LaserSpec(beams=360, rate_hz=10.0))
             for i in range(n)]
    sim = MultiRobotSimulator(world, seed=seed, robots=specs)
    rng = np.random.default_rng(seed)
    steps = int(round(sim_seconds / 0.1))
    turn: dict[str, float] = {}
    result = None
    wall = cpu = 0.0
    for _ in range(steps):
        cmds = _wander(result, sim.robot_ids, rng, turn)
        w0, c0 = time.perf_counter(), time.process_time()
        result = sim.step(0.1, cmds)
        wall += time.perf_counter() - w0
        cpu += time.process_time() - c0
    return {"robots": n, "steps": steps, "sim_seconds": steps * 0.1,
            "wall_seconds": round(wall, 4), "cpu_seconds": round(cpu, 4),
            "ms_per_step": round(1e3 * wall / steps, 3),
            "real_time_factor": round(steps * 0.1 / wall, 2),
            "cpu_real_time_factor": round(steps * 0.1 / max(cpu, 1e-9), 2),
            "collisions": int(sum(sim.collisions().values()))}


def _ros(world, starts, victims, n: int, wall_seconds: float, seed: int) -> dict:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from sar_sim.sim_node import SimNode

    with tempfile.TemporaryDirectory() as tmp:
        world_yaml = save_world(Path(tmp) / "bench.yaml", world)
        sc = Scenario(world_yaml, tuple(RobotSpec(f"r{i + 1}", *starts[i]) for i in range(n)),
                      tuple(VictimSpec(f"v{j + 1}", *v) for j, v in enumerate(victims)),
                      {"range_m": 8.0}, seed, "bench", {}, world)
        path = save_scenario(Path(tmp) / "scenario.yaml", sc)
        # A free domain of its own and the run's isolation environment (loopback UDP, no
        # shared memory), as `./sar run` has, set before rclpy creates the participant.
        claim = claim_domain()
        env = claim.env()
        saved = {k: os.environ.get(k) for k in env}
        os.environ.update(env)
        ctx = rclpy.Context()
        rclpy.init(context=ctx, domain_id=claim.domain_id)
        try:
            node = SimNode(context=ctx, parameter_overrides=[
                Parameter("scenario", value=str(path)), Parameter("lockstep", value=False),
                Parameter("real_time_factor", value=0.0)])
            ex = SingleThreadedExecutor(context=ctx)
            ex.add_node(node)
            ex.spin_once(timeout_sec=0.1)
            s0, t0 = node.sim.step_index, time.perf_counter()
            while time.perf_counter() - t0 < wall_seconds:
                ex.spin_once(timeout_sec=0.05)
            steps = node.sim.step_index - s0
            el = time.perf_counter() - t0
            ex.shutdown()
            node.destroy_node()
        finally:
            ctx.try_shutdown()
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
            claim.release()
    return {"robots": n, "steps": steps, "wall_seconds": round(el, 3),
            "real_time_factor": round(steps * 0.1 / el, 2),
            "note": "SimNode free-running at real_time_factor 0, publishing clock, scans, "
                    "odometry, ground truth, victims, radio; no subscribers"}


def main(args: argparse.Namespace) -> int:
    try:
        counts = [int(v) for v in str(args.robots).split(",")]
        if not counts or not all(1 <= c <= 40 for c in counts):
            raise ValueError
    except ValueError:
        print(f"sar bench sim: --robots must be counts in 1..40, got {args.robots!r}",
              file=sys.stderr)
        return 2
    if not (math.isfinite(args.sim_seconds) and args.sim_seconds > 0):
        print(f"sar bench sim: --sim-seconds must be > 0, got {args.sim_seconds}",
              file=sys.stderr)
        return 2
    if not 0.0 <= args.density <= 1.0:
        print(f"sar bench sim: --density must be in [0, 1], got {args.density}",
              file=sys.stderr)
        return 2
    gen = generate_world(WorldParams(density=args.density, n_robots=max(counts)), args.seed)
    print(f"world: 250 x 250 cells, density {gen.density_achieved:.3f}, seed {args.seed}")
    core = {}
    for n in counts:
        r = _core(gen.world, gen.starts, n, args.sim_seconds, args.seed)
        core[str(n)] = r
        print(f"core {n:>2} robots: {r['ms_per_step']:.2f} ms/step, real-time factor "
              f"{r['real_time_factor']:.1f} (CPU-time based {r['cpu_real_time_factor']:.1f}), "
              f"{r['collisions']} collisions")
    out = {"benchmark": "sim", "beams": 360, "scan_hz": 10.0, "step_dt": 0.1,
           # Wall-clock factors depend on what else runs; the load average says how much did.
           "load_average_1min": round(os.getloadavg()[0], 2), "cpus": os.cpu_count(),
           "mode": "free-running, no consumers", "world_density": round(gen.density_achieved, 3),
           "real_time_factor": {k: v["real_time_factor"] for k, v in core.items()},
           "cpu_real_time_factor": {k: v["cpu_real_time_factor"] for k, v in core.items()},
           "core": core}
    if args.ros:
        try:
            r = _ros(gen.world, gen.starts, gen.victims, min(3, max(counts)),
                     args.ros_wall_seconds, args.seed)
            out["ros_node"] = r
            print(f"ROS node {r['robots']} robots: real-time factor {r['real_time_factor']:.1f}")
        except ImportError as e:
            out["ros_node"] = {"error": f"rclpy or the workspace is not available ({e})"}
        except DomainError as e:
            print(f"sar bench sim: {e}", file=sys.stderr)
            return 2
    print(json.dumps(out))
    return 0
