"""Where a step of `./sar bench sim`'s core loop (3 robots, 360 beams, the bench's world)
goes: process CPU of the whole loop, of the loop with every cast answered from a recording
(the rest of the step), of the 600 recorded casts alone, and the cast's phases (thread CPU
of an instrumented copy of GridRaycaster.cast: setup, then per window the EDT skip and the
exact traversal). Median of ROUNDS rounds. usage: python sim_where.py ROUNDS"""
import importlib.util
import inspect
import os
import sys
import time

import numpy as np

import sar_sim.bench as bench
import sar_sim.raycast as raycast
from sar_sim.world import WorldParams, generate_world

rounds = int(sys.argv[1])
gen = generate_world(WorldParams(density=0.5, n_robots=3), 0)
cast = raycast.GridRaycaster.cast
casts = []


def recording(self, origins, angles, max_range=None):
    out = cast(self, origins, angles, max_range)
    casts.append((np.array(origins), np.array(angles), None if max_range is None
                  else np.array(max_range), out.copy()))
    return out


raycast.GridRaycaster.cast = recording
bench._core(gen.world, gen.starts, 3, 60.0, 0)
raycast.GridRaycaster.cast = cast

# An instrumented copy of the cast: timers at the phase boundaries (thread CPU).
def timer(label: str) -> str:
    return (f"_n = _pc(); PH[{label}] = PH.get({label}, 0) + _n - _t; _t = _n")


src = inspect.getsource(raycast)
edits = (
    ("import numpy as np", "import numpy as np\nfrom time import thread_time as _pc\nPH = {}"),
    ("        origins = np.asarray(origins, dtype=np.float64).reshape(-1, 2)",
     "        _t = _pc(); _w = 0\n"
     "        origins = np.asarray(origins, dtype=np.float64).reshape(-1, 2)"),
    ("        window = self.first_window\n        while ray.shape[1]:\n",
     "        window = self.first_window\n        " + timer("'setup'")
     + "\n        while ray.shape[1]:\n"),
    ("            t_hi = np.minimum(tl + window * stretch, r)",
     "            " + timer("f'window {_w + 1}: EDT skip'")
     + "\n            t_hi = np.minimum(tl + window * stretch, r)"),
    ("            window = min(self.range_cells,",
     "            " + timer("f'window {_w + 1}: traversal'")
     + "; _w += 1\n            window = min(self.range_cells,"),
)
for old, new in edits:
    assert src.count(old) == 1, old
    src = src.replace(old, new, 1)
spec = importlib.util.spec_from_loader("timed_raycast", loader=None)
timed = importlib.util.module_from_spec(spec)
exec(compile(src, "timed_raycast", "exec"), timed.__dict__)
tcaster = timed.GridRaycaster(gen.world.occupied, gen.world.meta, 6.0)
caster = raycast.GridRaycaster(gen.world.occupied, gen.world.meta, 6.0)

res = {"whole step loop": [], "step without the cast (casts replayed)": [], "the casts alone": []}
load0 = os.getloadavg()[0]
for _ in range(rounds):
    res["whole step loop"].append(bench._core(gen.world, gen.starts, 3, 60.0, 0)["cpu_seconds"])
    replay = iter(casts)
    raycast.GridRaycaster.cast = lambda self, o, a, m=None, it=replay: next(it)[3].copy()
    res["step without the cast (casts replayed)"].append(
        bench._core(gen.world, gen.starts, 3, 60.0, 0)["cpu_seconds"])
    raycast.GridRaycaster.cast = cast
    t = time.process_time()
    for o, a, m, _ in casts:
        cast(caster, o, a, m)
    res["the casts alone"].append(time.process_time() - t)
    for o, a, m, ref in casts:
        assert tcaster.cast(o, a, m).tobytes() == ref.tobytes()
print(f"load average {load0:.2f} -> {os.getloadavg()[0]:.2f}; {len(casts)} casts of "
      f"{casts[0][1].size} rays; medians of {rounds} rounds, ms CPU per 0.1 s step:")
for k, v in res.items():
    print(f"  {k:42s} {1e3 * float(np.median(v)) / len(casts):6.3f}")
print("  cast phases (thread CPU, all rounds; timers add ~1 us each):")
tot = sum(timed.PH.values())
for k, v in timed.PH.items():
    print(f"    {k:40s} {1e3 * v / (rounds * len(casts)):6.3f} ms  {100 * v / tot:5.1f} %")
