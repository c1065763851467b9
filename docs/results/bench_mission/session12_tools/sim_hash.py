"""A hash of everything the simulator core puts out (true and odometry poses, twists, scans,
victim detections, contacts, warnings) over 400 steps on three generated worlds (3, 10 and
1 robots, a non-finite command every 50 steps): equal before and after a change = the same
simulation bit for bit.

    ./sar exec -- python docs/results/bench_mission/session12_tools/sim_hash.py
"""

import hashlib

import numpy as np

from sar_sim import bench
from sar_sim.scenario import LaserSpec, RobotSpec, VictimSpec
from sar_sim.simulator import MultiRobotSimulator
from sar_sim.world import WorldParams, generate_world


def main() -> None:
    h = hashlib.sha256()
    for n, density in [(3, 0.5), (10, 0.3), (1, 0.7)]:
        gen = generate_world(WorldParams(density=density, n_robots=n), 1)
        specs = [RobotSpec(f"r{i + 1}", *gen.starts[i],
                           laser=LaserSpec(beams=360, rate_hz=10.0)) for i in range(n)]
        victims = [VictimSpec(f"v{j + 1}", *v) for j, v in enumerate(gen.victims)]
        sim = MultiRobotSimulator(gen.world, seed=3, robots=specs, victims=victims)
        rng, turn, res = np.random.default_rng(5), {}, None
        for k in range(400):
            cmds = bench._wander(res, sim.robot_ids, rng, turn)
            if k % 50 == 7:
                cmds[sim.robot_ids[0]] = (float("nan"), 0.0)
            res = sim.step(0.1, cmds)
            for o in res.robots:
                h.update(o.true_pose.tobytes())
                h.update(o.odom_pose.tobytes())
                h.update(repr((o.true_twist, o.odom_twist, o.victims, o.blocked, o.collisions,
                               o.blocked_steps)).encode())
                if o.scan is not None:
                    h.update(o.scan.tobytes())
            h.update(repr(res.warnings).encode())
    print(h.hexdigest())


if __name__ == "__main__":
    main()
