"""How fast could the in-process runner go if robots ran in worker processes?

`CoreMission.step` is a barrier: the simulator's step k+1 needs every robot's command of
step k, and a robot's explorer needs its SLAM pose of the same scan. So with robots spread
over processes a step lasts as long as its slowest lane, and the mission's wall time is at
best the sum over steps of the busiest lane's work (no messaging cost counted). This times
each robot's SLAM + explorer calls and the rest of every step (simulator, relay, ground
station, monitor) in a serial run of `./sar bench core`'s mission, then sums that bound for
a few ways of spreading the work.

    ./sar exec -- python docs/results/bench_mission/session15_tools/robot_parallel_bound.py [seed]
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

from sar_bringup.experiments.bench_core import _Timed, _world
from sar_bringup.mission_core import CoreMission

SIM_SECONDS = 60.0


def main() -> None:
    seed = int(sys.argv[1]) if len(sys.argv) > 1 else 1
    world = _world(Path(tempfile.mkdtemp()) / "w", 3, seed, 25.0, 0.5)
    m = CoreMission(world, strategy="percolator", comm="radio", seed=seed,
                    time_limit=SIM_SECONDS, particles=30)
    busy: dict[str, float] = {}

    def timed(owner, name: str, lane: str) -> None:   # wall time: lanes wait in wall time
        setattr(owner, name, _Timed(getattr(owner, name), busy, lane, time.perf_counter))

    for rid in m.robot_ids:
        for name in ("on_odom", "on_scan", "outputs"):
            timed(m.slam[rid], name, rid)
        for name in ("on_scan", "on_victim", "on_pose", "on_map", "outputs", "on_global_map",
                     "on_alignments", "on_team_goal"):
            timed(m.explore[rid], name, rid)
    timed(m.station, "tick", "station")
    steps = []
    t0 = time.perf_counter()
    state = "running"
    while state == "running":
        busy.clear()
        s0 = time.perf_counter()
        state = m.step()
        steps.append((time.perf_counter() - s0, dict(busy)))
    wall = time.perf_counter() - t0
    robots = m.robot_ids
    totals = {k: sum(d.get(k, 0.0) for _, d in steps) for k in robots + ["station"]}
    print(f"serial: {wall:.3f} s wall for {m.t:.1f} sim s ({m.t / wall:.1f}x), {len(steps)} "
          "steps; busy s: " + ", ".join(f"{k} {v:.3f}" for k, v in totals.items()))

    def bound(lanes, station_apart: bool = False) -> float:
        """Sum over steps of the busiest lane; lane 0 also does the step's non-robot work.
        With `station_apart` the ground station's merge leaves lane 0 and bounds no step
        (the merge node hands its result out merge_latency later, so it could run beside
        the steps), but its CPU still counts towards the two cores."""
        total = 0.0
        for s, d in steps:
            rest = s - sum(d.get(r, 0.0) for r in robots)
            if station_apart:
                rest -= d.get("station", 0.0)
            total += max([rest + sum(d.get(k, 0.0) for k in lanes[0])]
                         + [sum(d.get(k, 0.0) for k in lane) for lane in lanes[1:]])
        return total

    two_cores = sum(s for s, _ in steps) / 2.0
    print(f"two cores at best: {two_cores:.3f} s wall ({m.t / two_cores:.1f}x), the serial "
          "work halved")
    for label, lanes, apart in (
            ("main r1 | worker r2 r3", (["r1"], ["r2", "r3"]), False),
            ("main - | worker r1 r2 r3", ([], ["r1", "r2", "r3"]), False),
            ("main r1 | worker r2 | worker r3 (3 lanes: needs 3 cores)",
             (["r1"], ["r2"], ["r3"]), False),
            ("main r1 | worker r2 r3, ground station beside the steps",
             (["r1"], ["r2", "r3"]), True)):
        b = max(bound(lanes, apart), two_cores)
        print(f"{label:58s} bound {b:.3f} s wall, {m.t / b:.1f}x")


if __name__ == "__main__":
    main()
