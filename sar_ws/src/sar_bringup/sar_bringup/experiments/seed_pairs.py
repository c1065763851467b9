"""Paired tables of an experiment whose arms share world, starts and victim seed by seed:
fig. 5.9 (`fig5_9_same_world`, `fig5_9_worlds`, their IR variants: strategies per team size),
figs. 5.24-5.26 (`fig5_26_full`: strategies per density) and fig. 5.21 (`fig5_21_full`: with
and without merging per team size). Rows of one seed are compared seed by seed
(`experiments.paired`: censored times, paired ratios, Wilcoxon).

    python -m sar_bringup.experiments.seed_pairs RESULTS_DIR                    # fig. 5.9
    python -m sar_bringup.experiments.seed_pairs RESULTS_DIR --group density     # fig. 5.26
    python -m sar_bringup.experiments.seed_pairs RESULTS_DIR --arm merge --arms false,true

Reads RESULTS_DIR/runs.jsonl. Prints a Markdown table per group value, the team speed-ups of
each arm when the group is the team size, then one JSON line.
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
# Short names of arm values, in tables ("NF / P") and in JSON keys ("path_nf_over_p_...").
_SHORT = {NF: "NF", P: "P", "false": "no merge", "true": "merge"}
_KEY = {NF: "nf", P: "p", "false": "no_merge", "true": "merge"}


def arm_value(value: object) -> str:
    """A config value as an arm's name: booleans as JSON writes them, the rest as text."""
    return json.dumps(value) if isinstance(value, bool) else str(value)


def load_rows(path: Path, group: str = "robots", arm: str = "strategy"
              ) -> dict[tuple[float, str, int], dict]:
    """(group value, arm value, seed) -> result of the last row for it in runs.jsonl."""
    rows: dict[tuple[float, str, int], dict] = {}
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            row = json.loads(line)
            g = float(row["config"][group])
            key = (int(g) if g.is_integer() else g, arm_value(row["config"][arm]),
                   int(row["seed"]))
            rows[key] = {**row["result"], "time_limit": float(row["config"]["time_limit"])}
        except (ValueError, KeyError, TypeError, AttributeError) as e:
            raise ValueError(f"{path}:{n}: not a mission row with {group!r} and {arm!r} "
                             f"({e})") from e
    return rows


def _times(rows: dict, g: float, arm: str, seeds: list[int]) -> tuple[np.ndarray, np.ndarray]:
    res = [rows[(g, arm, s)] for s in seeds]
    t = censored_times([r.get("time_to_victim", math.nan) for r in res],
                       [bool(r["success"]) for r in res], res[0]["time_limit"])
    return t, ~np.array([bool(r["success"]) for r in res])


def _median(values: list[float]) -> float:
    v = [x for x in values if math.isfinite(x)]
    return float(np.median(v)) if v else math.nan


def summarise(rows: dict, group: str = "robots", arms: tuple[str, str] = (NF, P)) -> dict:
    """Paired figures per group value (arm a over arm b), and with the group "robots" the
    speed-up from the smallest team to each larger one per arm."""
    a, b = arms
    ka, kb = _KEY.get(a, a), _KEY.get(b, b)
    values = sorted({k[0] for k in rows})
    out: dict = {f"per_{group}": {}, "speedup": {}}
    for g in values:
        seeds = sorted(s for (v, x, s) in rows if v == g and x == a and (g, b, s) in rows)
        if not seeds:
            continue
        both = [s for s in seeds if rows[(g, a, s)]["success"] and rows[(g, b, s)]["success"]]
        path_a = [rows[(g, a, s)]["path_length_total"] for s in both]
        path_b = [rows[(g, b, s)]["path_length_total"] for s in both]
        path = paired_ratio(path_a, path_b, [False] * len(both), [False] * len(both))
        path_w = paired_wilcoxon(path_a, path_b, [False] * len(both), [False] * len(both))
        t_a, c_a = _times(rows, g, a, seeds)
        t_b, c_b = _times(rows, g, b, seeds)
        time = paired_ratio(t_a, t_b, c_a, c_b)
        time_w = paired_wilcoxon(t_a, t_b, c_a, c_b)
        out[f"per_{group}"][g] = {
            "seeds": len(seeds), "pairs_both_reached": len(both),
            "success": {a: int((~c_a).sum()), b: int((~c_b).sum())},
            "path_median": {a: _median(path_a), b: _median(path_b)},
            f"path_{ka}_over_{kb}_median_of_pairs": path["median_ratio"], "path_p": path_w["p"],
            "path_ratio_of_means": (float(np.mean(path_a) / np.mean(path_b))
                                    if both else math.nan),
            "time_median": {a: float(np.median(t_a)), b: float(np.median(t_b))},
            f"time_{ka}_over_{kb}_median_of_pairs": time["median_ratio"], "time_p": time_w["p"],
            "time_pairs": time["n_used"],
            "redundant_median": {x: _median([rows[(g, x, s)].get("redundant_coverage",
                                                                 math.nan) for s in seeds])
                                 for x in arms},
        }
    if group != "robots":
        return out
    lone = min(values)
    for x in arms:
        for k in values:
            if k == lone:
                continue
            seeds = sorted(s for (r, y, s) in rows if r == lone and y == x and (k, x, s) in rows)
            if not seeds:
                continue
            t1, c1 = _times(rows, lone, x, seeds)
            tk, ck = _times(rows, k, x, seeds)
            ratio, test = paired_ratio(t1, tk, c1, ck), paired_wilcoxon(t1, tk, c1, ck)
            slower = [s for s, u, v in zip(seeds, t1, tk, strict=True) if v > u]
            out["speedup"][f"{x} {lone}->{k}"] = {
                "pairs": ratio["n_used"], "median_ratio": ratio["median_ratio"],
                "p": test["p"], "team_slower_seeds": slower}
    return out


def _f(x: float, digits: int = 2) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.{digits}f}"


def _p(p: float, digits: int = 3) -> str:
    """A p-value: fixed decimals, or two significant digits when they would show 0."""
    return f"{p:.1e}" if math.isfinite(p) and 0 < p < 10 ** -digits else _f(p, digits)


def markdown(summary: dict, group: str = "robots", arms: tuple[str, str] = (NF, P)) -> str:
    a, b = arms
    ka, kb = _KEY.get(a, a), _KEY.get(b, b)
    ab = f"{_SHORT.get(a, a)} / {_SHORT.get(b, b)}"
    lines = [f"| {group} | seeds | reached {ab} | path {ab} (m, median) | {ab} path, median "
             f"of pairs (Wilcoxon p) | {ab} path, ratio of means | time {ab} (s, median) | "
             f"{ab} time, median of pairs (p) | redundant coverage {ab} (median) |",
             "|---|---|---|---|---|---|---|---|---|"]
    for g, s in summary[f"per_{group}"].items():
        lines.append(
            f"| {g} | {s['seeds']} | {s['success'][a]} / {s['success'][b]} | "
            f"{_f(s['path_median'][a], 1)} / {_f(s['path_median'][b], 1)} | "
            f"{_f(s[f'path_{ka}_over_{kb}_median_of_pairs'])} ({_p(s['path_p'])}, "
            f"{s['pairs_both_reached']} pairs) | {_f(s['path_ratio_of_means'])} | "
            f"{_f(s['time_median'][a], 0)} / {_f(s['time_median'][b], 0)} | "
            f"{_f(s[f'time_{ka}_over_{kb}_median_of_pairs'])} ({_p(s['time_p'])}) | "
            f"{_f(100 * s['redundant_median'][a], 0)} % / "
            f"{_f(100 * s['redundant_median'][b], 0)} % |")
    if not summary["speedup"]:
        return "\n".join(lines)
    lines += ["", "| speed-up in time to the victim (same world, starts, victim) | pairs | "
              "median ratio | Wilcoxon p | seeds where the team was slower |",
              "|---|---|---|---|---|"]
    for name, s in summary["speedup"].items():
        lines.append(f"| {name} | {s['pairs']} | {_f(s['median_ratio'])} | {_p(s['p'], 4)} | "
                     f"{', '.join(map(str, s['team_slower_seeds'])) or 'none'} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results_dir", type=Path)
    ap.add_argument("--group", default="robots",
                    help="config key of the table's rows (default robots)")
    ap.add_argument("--arm", default="strategy",
                    help="config key whose two values are compared (default strategy)")
    ap.add_argument("--arms", default=f"{NF},{P}",
                    help="the two values a,b compared as a / b (default nearest_frontier,"
                         "percolator)")
    args = ap.parse_args(argv)
    arms = tuple(x.strip() for x in args.arms.split(","))
    if len(arms) != 2 or not all(arms):
        print(f"seed_pairs: --arms needs two values a,b, got {args.arms!r}", file=sys.stderr)
        return 2
    try:
        rows = load_rows(args.results_dir / "runs.jsonl", args.group, args.arm)
    except (OSError, ValueError) as e:
        print(f"seed_pairs: {e}", file=sys.stderr)
        return 2
    if not any(k[1] in arms for k in rows):
        print(f"seed_pairs: no row has {args.arm} in {arms}", file=sys.stderr)
        return 2
    summary = summarise(rows, args.group, arms)
    print(markdown(summary, args.group, arms))
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
