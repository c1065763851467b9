"""Whose start is nearest the victim? The geometry behind the 1 -> 3 robot speed-up.

The lone mission is one team robot alone: r1 with `--lone-start first`, robot
((seed - 1) mod 3) + 1 with `rotate`. When the victim is nearer the lone robot's start than
any team mate's, the team can gain little over that robot alone whatever it does. For every
world of a bench family this builds the scenario the bench builds (no mission is run) and
measures the travel distance from each start to the victim on the true map (Dijkstra over the
cells a robot's footprint fits, `sar_explore.path_cost`), then prints per family the share of
seeds whose victim is nearest the lone robot's start and the median ratio "the lone start's
distance / the nearest start's".

    ./sar exec -- python docs/results/bench_team/size25_all/victim_geometry.py \
        docs/results/bench_team/size25_all/runs.jsonl [first|rotate]
"""

import statistics
import sys
import tempfile
from pathlib import Path

import numpy as np

from sar_bringup.experiments.bench_team import lone_start, mission_config
from sar_bringup.mission_core import core_mission_from_config
from sar_explore.path_cost import CostConfig, build_cost_grid, wavefront

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from runs_log import read_rows  # noqa: E402


def start_distances(config: dict, seed: int) -> list[float]:
    """Travel distance (m) from each start of the row's 3-robot scenario to its victim."""
    with tempfile.TemporaryDirectory() as folder:
        m = core_mission_from_config(mission_config({**config, "robots": 3}), seed,
                                     Path(folder))
        world = m.scenario.world
        victim = m.scenario.victims[0]
        occ = np.where(world.occupied, 100, 0).astype(np.int8)
        # the bare footprint (no margin, no narrow band): where a robot can be at all
        grid = build_cost_grid(occ, world.meta.resolution,
                               CostConfig(inflation_margin=0.0, clearance_weight=0.0))
        vr, vc = (int(v) for v in world.meta.world_to_cell(victim.x, victim.y))
        field = wavefront(grid, (vr, vc), escape_radius_m=1.0)
        out = []
        for r in m.robot_ids:
            s = m.scenario.robot(r)
            sr, sc = (int(v) for v in world.meta.world_to_cell(s.x, s.y))
            out.append(float(field.cost[sr, sc]))
        return out


def main(path: str, mode: str = "first") -> None:
    rows = read_rows(Path(path))
    seen: dict[tuple[str, int], dict] = {}
    for r in rows:
        c = r["config"]
        if c["robots"] == 3 and c["strategy"] == "percolator":
            seen.setdefault((c["family"], r["seed"]), c)
    print(f"| family | seeds | victim nearest the lone start ({mode}) | its distance / the "
          "nearest start's (median) |")
    print("|---|---|---|---|")
    for family in sorted({f for f, _ in seen}):
        nearest_r1, ratios = 0, []
        seeds = sorted(s for f, s in seen if f == family)
        for seed in seeds:
            d = start_distances(seen[(family, seed)], seed)
            best, mine = min(d), d[lone_start(seed, 3, mode) - 1]
            nearest_r1 += int(mine <= best)
            ratios.append(mine / best if best > 0 else float("inf"))
        print(f"| {family} | {len(seeds)} | {nearest_r1} of {len(seeds)} | "
              f"{statistics.median(ratios):.2f} |", flush=True)


if __name__ == "__main__":
    main(sys.argv[1], *sys.argv[2:3])
