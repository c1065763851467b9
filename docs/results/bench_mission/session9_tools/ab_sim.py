"""A/B of `./sar bench sim`'s core loop (sar_sim.bench._core: 3 robots, 360 beams, 10 Hz,
60 sim s, the bench's world: density 0.5, seed 0) between two trees in one process.

usage: python ab_sim.py BEFORE_DIR AFTER_DIR ROUNDS
Each DIR holds raycast.py, simulator.py and motion.py (sar_sim's and sar_common's). Before
timing, both trees run 600 steps with 1, 3 and 10 robots and every step's true pose,
odometry, twists, victims and scan bytes must be equal. Rounds alternate the order
(A B, B A, ...); the figure is process CPU time of the step calls, as the bench reports it.
"""
import importlib.util
import os
import sys

import numpy as np

import sar_sim.bench as bench
from sar_sim.world import WorldParams, generate_world


def load(folder: str, tag: str):
    def module(name: str):
        spec = importlib.util.spec_from_file_location(f"{tag}_{name}", f"{folder}/{name}.py")
        m = importlib.util.module_from_spec(spec)
        sys.modules[f"{tag}_{name}"] = m
        return spec, m
    saved = {k: sys.modules.get(k) for k in ("sar_sim.raycast", "sar_common.motion")}
    for name, alias in (("motion", "sar_common.motion"), ("raycast", "sar_sim.raycast")):
        spec, m = module(name)
        spec.loader.exec_module(m)
        sys.modules[alias] = m
    spec, sim = module("simulator")
    spec.loader.exec_module(sim)
    for k, v in saved.items():
        sys.modules[k] = v
    return sim


def run(sim, gen, n: int, record: bool = False):
    bench.MultiRobotSimulator = sim.MultiRobotSimulator
    if not record:
        return bench._core(gen.world, gen.starts, n, 60.0, 0)["cpu_seconds"]
    steps = []
    step = sim.MultiRobotSimulator.step

    def recorded(self, dt, commands=None):
        steps.append(step(self, dt, commands))
        return steps[-1]
    sim.MultiRobotSimulator.step = recorded
    try:
        bench._core(gen.world, gen.starts, n, 60.0, 0)
    finally:
        sim.MultiRobotSimulator.step = step
    return steps


def main() -> None:
    a, b = load(sys.argv[1], "before"), load(sys.argv[2], "after")
    rounds = int(sys.argv[3])
    for n in (1, 3, 10):
        gen = generate_world(WorldParams(density=0.5, n_robots=n), 0)
        sa, sb = run(a, gen, n, True), run(b, gen, n, True)
        for x, y in zip(sa, sb, strict=True):
            for p, q in zip(x.robots, y.robots, strict=True):
                assert p.true_pose.tobytes() == q.true_pose.tobytes()
                assert p.odom_pose.tobytes() == q.odom_pose.tobytes()
                assert p.true_twist == q.true_twist and p.odom_twist == q.odom_twist
                assert p.victims == q.victims and p.collisions == q.collisions
                assert (p.scan is None) == (q.scan is None)
                assert p.scan is None or p.scan.tobytes() == q.scan.tobytes()
        print(f"{n} robots: {len(sa)} steps identical (poses, odometry, scans)")
    gen = generate_world(WorldParams(density=0.5, n_robots=3), 0)
    cpu = {"before": [], "after": []}
    load0 = os.getloadavg()[0]
    for r in range(rounds):
        order = (("before", a), ("after", b)) if r % 2 == 0 else (("after", b), ("before", a))
        for name, sim in order:
            cpu[name].append(run(sim, gen, 3))
    print(f"load average {load0:.2f} -> {os.getloadavg()[0]:.2f}")
    for name, v in cpu.items():
        med = float(np.median(v))
        print(f"{name}: CPU s per 60 sim s {[round(x, 4) for x in v]}, median {med:.4f}, "
              f"CPU-time real-time factor {60.0 / med:.1f} "
              f"(runs {[round(60.0 / x, 1) for x in v]})")
    ratio = np.median(cpu["before"]) / np.median(cpu["after"])
    print(f"after / before (CPU-time RTF): {ratio:.3f}")


if __name__ == "__main__":
    main()
