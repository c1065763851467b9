"""The simulator step of a file against the installed one, alternated in one process: CPU-time
real-time factor of 600 steps of 3 robots (360 beams, 10 Hz) on a density-0.5 world, as
`./sar bench sim` steps it.

    git show REV:sar_ws/src/sar_sim/sar_sim/simulator.py > /tmp/sim_old.py
    ./sar exec -- python docs/results/bench_mission/session12_tools/ab_sim_step.py /tmp/sim_old.py
"""

import importlib.util
import os
import sys
import time

import numpy as np

from sar_sim import bench
from sar_sim import simulator as new
from sar_sim.scenario import LaserSpec, RobotSpec
from sar_sim.world import WorldParams, generate_world


def load(path: str):
    spec = importlib.util.spec_from_file_location("sim_old", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules["sim_old"] = module
    spec.loader.exec_module(module)
    return module


def rtf(module, gen) -> float:
    specs = [RobotSpec(f"r{i + 1}", *gen.starts[i], laser=LaserSpec(beams=360, rate_hz=10.0))
             for i in range(3)]
    sim = module.MultiRobotSimulator(gen.world, seed=0, robots=specs)
    rng, turn, res, cpu = np.random.default_rng(0), {}, None, 0.0
    for _ in range(600):
        cmds = bench._wander(res, sim.robot_ids, rng, turn)
        c0 = time.process_time()
        res = sim.step(0.1, cmds)
        cpu += time.process_time() - c0
    return 60.0 / cpu


def main(old_path: str) -> None:
    old = load(old_path)
    gen = generate_world(WorldParams(density=0.5, n_robots=3), 0)
    a, b = [], []
    for _ in range(9):
        a.append(rtf(old, gen))
        b.append(rtf(new, gen))
    print("old", [round(x, 1) for x in a], "median", round(float(np.median(a)), 1))
    print("new", [round(x, 1) for x in b], "median", round(float(np.median(b)), 1),
          "ratio", round(float(np.median(b) / np.median(a)), 3), "load", os.getloadavg()[0])


if __name__ == "__main__":
    main(sys.argv[1])
