"""The filter with defer_map against main's before session 10 (bit-identical estimates, maps,
trajectories, memory). Usage: git show 5234e2b:sar_ws/src/sar_slam/sar_slam/particle_filter.py
> /tmp/pf_main.py; ./sar exec -- python cmp_filter_with_main.py /tmp/pf_main.py"""
import importlib.util
import sys

import numpy as np

import sar_slam.synthetic as ts
from sar_slam.particle_filter import ParticleFilterSlam, SlamConfig

spec = importlib.util.spec_from_file_location("pf_main", sys.argv[1])
m = importlib.util.module_from_spec(spec)
sys.modules["pf_main"] = m
spec.loader.exec_module(m)
CONFIGS = [dict(particles=30), dict(particles=8, resample_threshold=0.95),
           dict(particles=6, recovery=True, collapse_fraction=0.99, resample_threshold=0.95,
                recovery_updates=2)]
for seed, dens in [(4, 0.4), (6, 0.3), (9, 0.5)]:
    sim = ts.simulate(seed=seed, density=dens, duration=25.0)
    for kw in CONFIGS:
        a = m.ParticleFilterSlam(m.SlamConfig(**kw), np.random.default_rng(3))
        b = ParticleFilterSlam(SlamConfig(**kw), np.random.default_rng(3))
        ok = True
        for k in range(len(sim.stamps)):
            args = (float(sim.stamps[k]), sim.odom[k], sim.clean(k))
            ea = a.process(*args)
            eb = b.process(*args, defer_map=(k % 2 == 0))
            ok &= np.array_equal(ea.pose, eb.pose)
            ok &= np.array_equal(ea.covariance, eb.covariance)
            if k % 5 == 0:
                ok &= np.array_equal(a.map()[0], b.map()[0])
        ok &= np.array_equal(a.trajectory()[1], b.trajectory()[1])
        ok &= a.memory_bytes() == b.memory_bytes()
        print(seed, kw, ok, b.n_updates)
