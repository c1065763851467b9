"""P_find (eq. 4.12) estimators against the swept band's true free share, along closed-loop
missions of `./sar bench team`'s runner (`sar_bringup.mission_core`, 1 robot, SLAM on).

Every 2 s of sim time, at a P_find evaluation of the robot's leave policy, this evaluates on
the robot's decision map and its path of the last window (the percolator's own inputs):

* ``exclude``  -- free share of the observed band cells (the default before this change),
* ``obstacle`` -- unknown band cells counted as obstacle,
* ``prior``    -- 1 - mean occupancy probability over the whole band, unknown = 0.5 (the
  default now),
* ``site_prior`` -- ``prior`` on a lattice of robot-footprint sites (side ``--site`` m, a
  site as occupied as its most occupied cell),

and the truth on the simulator's world grid along the robot's true path of the same window:
``true`` (free share of the band's world cells) and ``true_site`` (share of footprint sites
with no occupied world cell). Prints one JSON line per mission (medians and the share of
evaluations under 0.407254 and 0.592746); ``--rows`` appends every evaluation.

Usage (from the repository root):
    ./sar exec -- python docs/results/bench_team/pfind_fix/pfind_trace.py rubble_0.5 1 \
        [--explore band_unknown=exclude --explore percolation_lattice=site8] [--rows F]
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from sar_bringup import mission_core
from sar_bringup.experiments.bench_team import FAMILIES
from sar_common.grid import trinary
from sar_explore import leave_policy
from sar_explore.percolator import P_C_SITE_4, P_C_SITE_8, decimate_path, swept_band_mask


def _blocks(a: np.ndarray, k: int, fn) -> np.ndarray:
    h, w = a.shape
    return fn(a[:h // k * k, :w // k * k].reshape(h // k, k, w // k, k), axis=(1, 3))


def _band(path: np.ndarray, cfg, meta, shape) -> np.ndarray:
    return swept_band_mask(decimate_path(path, cfg.segment_m),
                           cfg.robot_radius + cfg.sensing_range, meta, shape)


def estimates(occ: np.ndarray, meta, path: np.ndarray, cfg, site_m: float) -> dict | None:
    band = _band(path, cfg, meta, occ.shape)
    if not band.any():
        return None
    tri = trinary(occ, cfg.free_below, cfg.occupied_from)
    b = tri[band]
    cells = occ.astype(float)
    p = np.where(cells < 0, 0.5, np.clip(cells, 0, 100) / 100.0)
    k = max(1, int(round(site_m / meta.resolution)))
    sites = _blocks(band.astype(float), k, np.mean) >= 0.5
    if not sites.any():
        sites = _blocks(band.astype(float), k, np.max) > 0
    return {"exclude": 1 - (b == 100).sum() / max(1, (b >= 0).sum()),
            "obstacle": 1 - ((b == 100) | (b < 0)).mean(),
            "prior": 1 - p[band].mean(),
            "site_prior": 1 - _blocks(p, k, np.max)[sites].mean(),
            "unknown_share": (b < 0).mean()}


def truth(world: np.ndarray, meta, path: np.ndarray, cfg, site_m: float) -> dict | None:
    band = _band(path, cfg, meta, world.shape)
    if not band.any():
        return None
    k = max(1, int(round(site_m / meta.resolution)))
    sites = _blocks(band.astype(float), k, np.mean) >= 0.5
    blocked = _blocks(world.astype(float), k, np.max) > 0
    return {"true": 1 - world[band].mean(),
            "true_site": 1 - blocked[sites].mean() if sites.any() else math.nan}


def trace(config: dict, seed: int, site_m: float, every_s: float = 2.0) -> tuple[dict, list]:
    rows: list[dict] = []
    held: dict = {}
    original_update = leave_policy.LeavePolicy.update
    original_init = mission_core.CoreMission.__init__

    def update(self, t, occ, meta, here):
        due = not (t - self._last_eval_t < self.cfg.percolator_period
                   and t >= self._last_eval_t)
        event = original_update(self, t, occ, meta, here)
        m = held["mission"]
        if due and np.isfinite(self.p_find) and t - held.get("last", -np.inf) >= every_s:
            held["last"] = t
            pcfg = self.percolator.cfg
            est = estimates(occ, meta, self.percolator.path(), pcfg, site_m)
            window = [tp[:2] for ns, _, tp, *_ in m.trace
                      if ns * 1e-9 >= t - pcfg.window_s - 0.05]
            world = np.asarray(m.scenario.world.occupancy(), dtype=bool)
            tru = truth(world, m.scenario.world.meta, np.array(window), pcfg, site_m) \
                if len(window) > 1 else None
            if est and tru:
                rows.append({"t": t, "p_find": self.p_find, "leaving": self.leaving,
                             **est, **tru})
        del m.trace[:-400]
        return event

    def init(self, *a, **kw):
        original_init(self, *a, **kw)
        self.trace = []
        held["mission"] = self

    leave_policy.LeavePolicy.update = update
    mission_core.CoreMission.__init__ = init
    try:
        out = mission_core.run_core_mission(config, seed)
    finally:
        leave_policy.LeavePolicy.update = original_update
        mission_core.CoreMission.__init__ = original_init
    return out, rows


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("family", choices=sorted(FAMILIES))
    ap.add_argument("seed", type=int)
    ap.add_argument("--size", type=float, default=15.0)
    ap.add_argument("--time-limit", type=float, default=300.0)
    ap.add_argument("--particles", type=int, default=5)
    ap.add_argument("--site", type=float, default=0.4, help="footprint site side (m)")
    ap.add_argument("--explore", action="append", default=[], help="explore key=value")
    ap.add_argument("--rows", default="", help="append every evaluation to this JSONL file")
    args = ap.parse_args()
    fam = FAMILIES[args.family]
    config = {"size": args.size, "time_limit": args.time_limit, "comm": "unlimited",
              "particles": args.particles, "robots": 1, "scenario_robots": 3,
              "strategy": "percolator", **fam.config}
    if fam.map_yaml:
        from sar_merge.bench import default_maps_dir

        config["from_map"] = str(default_maps_dir() / fam.map_yaml)
    overrides = {}
    for kv in args.explore:
        key, _, value = kv.partition("=")
        try:
            overrides[key] = float(value)
        except ValueError:
            overrides[key] = value
    if overrides:
        config["overrides"] = {"explore": overrides}
    out, rows = trace(config, args.seed, args.site)
    if args.rows:
        with open(args.rows, "a") as f:
            for r in rows:
                f.write(json.dumps({"family": args.family, "seed": args.seed, **r}) + "\n")
    keys = ("p_find", "true", "true_site", "exclude", "obstacle", "prior", "site_prior",
            "unknown_share")
    summary = {"family": args.family, "seed": args.seed, "explore": overrides,
               "evaluations": len(rows), "time_to_victim": out["time_to_victim"],
               "leave_events": out["leave_events"]}
    for k in keys:
        summary[k] = round(float(np.nanmedian([r[k] for r in rows])), 3) if rows else None
    for name, thr in (("site8", P_C_SITE_8), ("site4", P_C_SITE_4)):
        for k in keys[1:-1]:
            summary[f"{k}_under_{name}"] = \
                round(float(np.mean([r[k] < thr for r in rows])), 2) if rows else None
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
