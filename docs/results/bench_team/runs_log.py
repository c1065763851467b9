"""runs.jsonl rows in the experiment runner's format (config, seed, result), for the results
scripts of this folder: running missions resumably, finding a row, a row's censored time.

Scripts one folder down import it after ``sys.path.insert(0, <this folder>)``."""

import json
import math
from collections.abc import Callable, Iterable
from pathlib import Path

from sar_bringup.experiments.paired import censored_times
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
