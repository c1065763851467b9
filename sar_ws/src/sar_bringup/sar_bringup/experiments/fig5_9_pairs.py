"""Paired tables of a fig. 5.9 run (`fig5_9_same_world`, `fig5_9_worlds`, their IR variants):
every strategy and team size of one seed shares world, starts and victim, so they are compared
seed by seed (`experiments.paired`: censored times, paired ratios, Wilcoxon).

    python -m sar_bringup.experiments.fig5_9_pairs RESULTS_DIR   # reads RESULTS_DIR/runs.jsonl

Prints a Markdown table per team size and the team speed-ups, then one JSON line.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from sar_bringup.experiments.paired import censored_times, paired_ratio, paired_wilcoxon

NF, P = "nearest_frontier", "percolator"


def load_rows(path: Path) -> dict[tuple[int, str, int], dict]:
    """(robots, strategy, seed) -> result of the last row for it in runs.jsonl."""
    rows: dict[tuple[int, str, int], dict] = {}
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
            key = (int(row["config"]["robots"]), str(row["config"]["strategy"]), int(row["seed"]))
            rows[key] = {**row["result"], "time_limit": float(row["config"]["time_limit"])}
        except (ValueError, KeyError, TypeError) as e:
            raise ValueError(f"{path}:{n}: not a mission row ({e})") from e
    return rows


def _times(rows: dict, robots: int, strategy: str, seeds: list[int]) -> tuple[np.ndarray,
                                                                             np.ndarray]:
    res = [rows[(robots, strategy, s)] for s in seeds]
    t = censored_times([r.get("time_to_victim", math.nan) for r in res],
                       [bool(r["success"]) for r in res], res[0]["time_limit"])
    return t, ~np.array([bool(r["success"]) for r in res])


def _median(values: list[float]) -> float:
    v = [x for x in values if math.isfinite(x)]
    return float(np.median(v)) if v else math.nan


def summarise(rows: dict) -> dict:
    """Paired figures per team size, and 1 -> k robots per strategy."""
    team_sizes = sorted({k[0] for k in rows})
    out: dict = {"per_robots": {}, "speedup": {}}
    for k in team_sizes:
        seeds = sorted(s for (r, st, s) in rows if r == k and st == NF and (k, P, s) in rows)
        if not seeds:
            continue
        both = [s for s in seeds if rows[(k, NF, s)]["success"] and rows[(k, P, s)]["success"]]
        path_nf = [rows[(k, NF, s)]["path_length_total"] for s in both]
        path_p = [rows[(k, P, s)]["path_length_total"] for s in both]
        path = paired_ratio(path_nf, path_p, [False] * len(both), [False] * len(both))
        path_w = paired_wilcoxon(path_nf, path_p, [False] * len(both), [False] * len(both))
        t_nf, c_nf = _times(rows, k, NF, seeds)
        t_p, c_p = _times(rows, k, P, seeds)
        time = paired_ratio(t_nf, t_p, c_nf, c_p)
        time_w = paired_wilcoxon(t_nf, t_p, c_nf, c_p)
        out["per_robots"][k] = {
            "seeds": len(seeds), "pairs_both_reached": len(both),
            "success": {NF: int((~c_nf).sum()), P: int((~c_p).sum())},
            "path_median": {NF: _median(path_nf), P: _median(path_p)},
            "path_nf_over_p_median_of_pairs": path["median_ratio"], "path_p": path_w["p"],
            "path_ratio_of_means": (float(np.mean(path_nf) / np.mean(path_p))
                                    if both else math.nan),
            "time_median": {NF: float(np.median(t_nf)), P: float(np.median(t_p))},
            "time_nf_over_p_median_of_pairs": time["median_ratio"], "time_p": time_w["p"],
            "time_pairs": time["n_used"],
            "redundant_median": {st: _median([rows[(k, st, s)].get("redundant_coverage",
                                                                   math.nan) for s in seeds])
                                 for st in (NF, P)},
        }
    lone = min(team_sizes)
    for st in (NF, P):
        for k in team_sizes:
            if k == lone:
                continue
            seeds = sorted(s for (r, x, s) in rows if r == lone and x == st and (k, st, s) in rows)
            if not seeds:
                continue
            t1, c1 = _times(rows, lone, st, seeds)
            tk, ck = _times(rows, k, st, seeds)
            ratio, test = paired_ratio(t1, tk, c1, ck), paired_wilcoxon(t1, tk, c1, ck)
            slower = [s for s, a, b in zip(seeds, t1, tk, strict=True) if b > a]
            out["speedup"][f"{st} {lone}->{k}"] = {
                "pairs": ratio["n_used"], "median_ratio": ratio["median_ratio"],
                "p": test["p"], "team_slower_seeds": slower}
    return out


def _f(x: float, digits: int = 2) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.{digits}f}"


def markdown(summary: dict) -> str:
    lines = ["| robots | seeds | reached NF / P | path NF / P (m, median) | NF / P path, median "
             "of pairs (Wilcoxon p) | NF / P path, ratio of means | time NF / P (s, median) | "
             "NF / P time, median of pairs (p) | redundant coverage NF / P (median) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for k, s in summary["per_robots"].items():
        lines.append(
            f"| {k} | {s['seeds']} | {s['success'][NF]} / {s['success'][P]} | "
            f"{_f(s['path_median'][NF], 1)} / {_f(s['path_median'][P], 1)} | "
            f"{_f(s['path_nf_over_p_median_of_pairs'])} ({_f(s['path_p'], 3)}, "
            f"{s['pairs_both_reached']} pairs) | {_f(s['path_ratio_of_means'])} | "
            f"{_f(s['time_median'][NF], 0)} / {_f(s['time_median'][P], 0)} | "
            f"{_f(s['time_nf_over_p_median_of_pairs'])} ({_f(s['time_p'], 3)}) | "
            f"{_f(100 * s['redundant_median'][NF], 0)} % / "
            f"{_f(100 * s['redundant_median'][P], 0)} % |")
    lines += ["", "| speed-up in time to the victim (same world, starts, victim) | pairs | "
              "median ratio | Wilcoxon p | seeds where the team was slower |",
              "|---|---|---|---|---|"]
    for name, s in summary["speedup"].items():
        lines.append(f"| {name} | {s['pairs']} | {_f(s['median_ratio'])} | {_f(s['p'], 4)} | "
                     f"{', '.join(map(str, s['team_slower_seeds'])) or 'none'} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results_dir", type=Path)
    args = ap.parse_args(argv)
    path = args.results_dir / "runs.jsonl"
    try:
        rows = load_rows(path)
    except (OSError, ValueError) as e:
        print(f"fig5_9_pairs: {e}", file=sys.stderr)
        return 2
    summary = summarise(rows)
    print(markdown(summary))
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
