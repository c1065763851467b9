"""runs.jsonl rows in the experiment runner's format (config, seed, result), for the results
scripts of this folder: running missions resumably, finding a row, replaying it with explorer
parameters, a row's censored time and figures.

Scripts one folder down import it after ``sys.path.insert(0, <this folder>)``."""

import json
import math
from collections.abc import Callable, Iterable
from pathlib import Path

from sar_bringup.experiments.paired import censored_times, paired_ratio, paired_wilcoxon
from sar_bringup.mission_core import run_core_mission


def _key(config: dict, seed: int) -> tuple[str, int]:
    return json.dumps(config, sort_keys=True), seed


def read_rows(path: Path) -> list[dict]:
    """The rows of a runs.jsonl file; none when it does not exist."""
    if not path.is_file():
        return []
    return [json.loads(line) for line in path.read_text().splitlines()]


def run_missions(log: Path, trials: Iterable[tuple[dict, int]],
                 report: Callable[[dict, int, dict], None],
                 run: Callable[[dict, int], dict] = run_core_mission) -> None:
    """Run each (config, seed) of ``trials`` not yet in the runs.jsonl file ``log`` with ``run``
    (default `run_core_mission`), in order, appending its row as it ends (so an interrupted run
    resumes); ``report`` is called with each new row's config, seed and result."""
    log.parent.mkdir(parents=True, exist_ok=True)
    done = {_key(row["config"], row["seed"]) for row in read_rows(log)}
    for config, seed in trials:
        if _key(config, seed) in done:
            continue
        result = run(config, seed)
        with log.open("a") as f:
            f.write(json.dumps({"config": config, "seed": seed, "result": result},
                               default=float) + "\n")
        report(config, seed, result)


def team_rows(path: Path | str) -> dict[tuple[str, str, int], dict]:
    """The results of a bench runs.jsonl's three-robot `utility_reduction` missions by
    (family, strategy, seed)."""
    out = {}
    for row in read_rows(Path(path)):
        c = row["config"]
        if c["robots"] == 3 and c.get("coordination") == "utility_reduction":
            out[(c["family"], c["strategy"], row["seed"])] = row["result"]
    return out


def family_groups(keys: Iterable[tuple], pooled: str = "pooled") -> list[tuple[str, list]]:
    """(family, its keys) for each family of ``keys`` ((family, ...) tuples) in name order,
    then (``pooled``, all keys): the rows of a per-family table."""
    keys = list(keys)
    return [(fam, [k for k in keys if k[0] == fam]) for fam in sorted({k[0] for k in keys})] \
        + [(pooled, keys)]


def find_row(runs: Path, seed: int, robots: int, strategy: str) -> dict:
    """The first row of ``runs`` with this seed, team size and strategy and no explorer
    overrides (a mission of the experiment as committed).

    Raises:
        StopIteration: no such row.
    """
    return next(d for d in read_rows(runs)
                if d["seed"] == seed and d["config"]["robots"] == robots
                and d["config"]["strategy"] == strategy
                and not d["config"].get("overrides", {}).get("explore"))


def censored_time(config: dict, result: dict) -> float:
    """A row's time to the victim, censored at its time limit (`experiments.paired`)."""
    t = result["time_to_victim"]
    (t,) = censored_times([math.nan if t is None else t], [bool(result["success"])],
                          float(config["time_limit"]))
    return float(t)


def replay_args(argv: list[str]) -> tuple[int, int, str, Path, dict, dict, dict]:
    """The arguments ``RUNS.jsonl SEED ROBOTS STRATEGY OUT ['{"explorer_param": value}']`` of a
    script that replays a committed row: (seed, robots, strategy, OUT, the explorer
    parameters, the row, the row's config with those parameters laid over its own)."""
    runs, seed, robots, strategy, out = (Path(argv[0]), int(argv[1]), int(argv[2]), argv[3],
                                         Path(argv[4]))
    explore = json.loads(argv[5]) if len(argv) > 5 else {}
    row = find_row(runs, seed, robots, strategy)
    config = dict(row["config"])
    if explore:
        over = config.get("overrides", {})
        config["overrides"] = {**over, "explore": {**over.get("explore", {}), **explore}}
    return seed, robots, strategy, out, explore, row, config


def mission_figures(row: dict) -> tuple[float, bool, float, float]:
    """(censored time, timed out, redundant coverage, summed path) of a mission row."""
    c, res = row["config"], row["result"]
    return (censored_time(c, res), not res["success"], float(res["redundant_coverage"]),
            float(res["path_length_total"]))


def paired_cell(ka: list, kb: list, sa: dict, sb: dict) -> str:
    """"median of pairs (pairs, Wilcoxon p)" of the censored times sa[ka_i] / sb[kb_i], over
    the pairs both dicts hold (values as `mission_figures` gives them); "-" when none."""
    both = [(x, y) for x, y in zip(ka, kb, strict=True) if x in sa and y in sb]
    if not both:
        return "-"
    ka, kb = [x for x, _ in both], [y for _, y in both]
    args = ([sa[k][0] for k in ka], [sb[k][0] for k in kb], [sa[k][1] for k in ka],
            [sb[k][1] for k in kb])
    r, w = paired_ratio(*args), paired_wilcoxon(*args)
    return f"{r['median_ratio']:.2f} ({len(ka)}, p {w['p']:.3f})"
