"""Per radio graph of a bench file's three-robot percolator `utility_reduction` missions: the
share of graphs in which each robot reaches the ground station, only a team mate, or nobody.

    ./sar exec -- python docs/results/bench_team/radio_25m/store_and_forward/links.py \
        RUNS.jsonl N ['{"relay": {"store_and_forward": true}}']

N: the first N such missions, replayed; the JSON is laid over each row's config.
"""

import json
import sys
import tempfile
from pathlib import Path

from sar_bringup.experiments.bench_team import mission_config
from sar_bringup.mission_core import core_mission_from_config


def shares(path: str, n: int, extra: dict) -> None:
    rows = [json.loads(line) for line in open(path)]
    rows = [r for r in rows if r["config"]["robots"] == 3
            and r["config"]["strategy"] == "percolator"
            and r["config"].get("coordination") == "utility_reduction"][:n]
    for r in rows:
        log = []
        with tempfile.TemporaryDirectory() as tmp:
            m = core_mission_from_config(mission_config({**r["config"], **extra}), r["seed"],
                                         Path(tmp))
            on_graph = m.relay.on_graph

            def logged(stamp, graph, now, _on_graph=on_graph, _log=log):
                _log.append(graph)
                return _on_graph(stamp, graph, now)

            m.relay.on_graph = logged
            res = m.run()
        ids = m.robot_ids
        count = {kind: dict.fromkeys(ids, 0) for kind in ("ground", "mate only", "nobody")}
        for g in log:
            pairs = {frozenset((lk.a, lk.b)) for lk in g.links}
            for k in ids:
                if k in g.reachable_ground:
                    count["ground"][k] += 1
                elif any(frozenset((k, j)) in pairs for j in ids if j != k):
                    count["mate only"][k] += 1
                else:
                    count["nobody"][k] += 1
        print(r["config"]["family"], r["seed"], f"victim {res['time_to_victim']}",
              f"redundant {res['redundant_coverage']:.2f}",
              f"merges {res['merges_accepted']}", f"graphs {len(log)}",
              *(f"{kind} {[round(c[k] / len(log), 2) for k in ids]}"
                for kind, c in count.items()), flush=True)


if __name__ == "__main__":
    shares(sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3]) if len(sys.argv) > 3 else {})
