"""Why 3 robots are not always 2.5x faster than 1: who reached the victim in the team mission.

The lone mission is one team robot alone (from its own start, the same world and victim):
r1 with `--lone-start first`, robot ((seed - 1) mod 3) + 1 with `rotate`. When that robot
also reaches the victim in the team mission, its team mates could only have helped by getting
there first; the ratio of such a pair is bounded by how much sooner the team let it arrive (no
coordination makes it drive faster). This prints, per family and strategy, the 1 -> 3
speed-up (median of pairs, censored at the time limit) of the pairs in which the lone robot's
team counterpart / a team mate reached the victim, and the share of team missions each
accounts for.

    ./sar exec -- python docs/results/bench_team/size25_all/who_found.py \
        docs/results/bench_team/size25_all/runs.jsonl [first|rotate]
"""

import statistics
import sys
from pathlib import Path

from sar_bringup.experiments.bench_team import FOUND_AT_START_S, starts_as_grid

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from runs_log import censored_time, read_rows  # noqa: E402


def main(path: str, mode: str = "first") -> None:
    rows = [r for r in read_rows(Path(path))
            if (r["config"].get("coordination", "utility_reduction") == "utility_reduction"
                or r["config"]["robots"] == 1) and starts_as_grid(r, 3, mode)]
    by_key = {(r["config"]["family"], r["config"]["robots"], r["config"]["strategy"],
               r["seed"]): r for r in rows}
    families = sorted({k[0] for k in by_key})
    print("| family | strategy | pairs | the lone robot's counterpart reached in the team: "
          "share, speed-up | a team mate reached: share, speed-up | all |")
    print("|---|---|---|---|---|---|")
    for family in families:
        for strategy in ("percolator", "nearest_frontier"):
            groups: dict[str, list[float]] = {"r1": [], "mate": []}
            for (f, n, s, seed), team in by_key.items():
                alone = by_key.get((f, 1, s, seed))
                if (f, n, s) != (family, 3, strategy) or alone is None:
                    continue
                ta = censored_time(alone["config"], alone["result"])
                tb = censored_time(team["config"], team["result"])
                if ta <= FOUND_AT_START_S and tb <= FOUND_AT_START_S:
                    continue            # the victim in sight from the start (bench rule)
                if not alone["result"]["success"] and not team["result"]["success"]:
                    continue            # both timed out: no ratio
                lone = f"r{alone['config'].get('swap_start', 1)}"
                who = "r1" if team["result"].get("reached_by") == lone else "mate"
                groups[who].append(ta / max(tb, 0.1))
            total = len(groups["r1"]) + len(groups["mate"])
            if not total:
                continue

            def cell(v: list[float], total: int = total) -> str:
                if not v:
                    return "0 %, -"
                return f"{100 * len(v) / total:.0f} %, {statistics.median(v):.2f}"

            every = groups["r1"] + groups["mate"]
            print(f"| {family} | {strategy} | {total} | {cell(groups['r1'])} | "
                  f"{cell(groups['mate'])} | {statistics.median(every):.2f} |")


if __name__ == "__main__":
    main(sys.argv[1], *sys.argv[2:3])
