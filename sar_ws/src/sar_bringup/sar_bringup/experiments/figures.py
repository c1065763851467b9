"""`./sar experiment NAME [--quick] [--jobs N] [--out DIR]`: the dissertation's chapter 5
protocols, seeds x configurations in parallel worker processes.

Resumable: every finished trial is appended to ``runs.jsonl`` and skipped on the next start.
Writes ``results.csv``, a PNG in the style of the original figure (means with standard
deviation bars) and ``summary.md`` stating each result next to what the dissertation reports,
with a significance test (Welch's t-test and Mann-Whitney U) where two strategies are compared.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import itertools
import json
import math
import multiprocessing as mp
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np


@dataclass
class ExperimentSpec:
    """One figure's protocol.

    Attributes:
        name: e.g. "fig5_9".
        title, xlabel, ylabel: of the plot.
        runner: "module:function" called as function(config: dict, seed: int) -> dict.
        factors: factor name -> levels; the trial grid is their product.
        x_factor: factor on the x axis (groups of bars or line points).
        series_factor: factor drawn as separate series (or None).
        metric: the result key plotted.
        seeds: seeds per configuration (full run); quick_seeds / quick_factors for --quick.
        fixed: settings common to every trial.
        reported: what the dissertation reports for this figure.
        kind: "bar" or "line".
        shape_check: callable(xs, series) -> (holds: bool, explanation: str).
        extra_metrics: further result keys tabulated in summary.md (same x and series).
    """

    name: str
    title: str
    xlabel: str
    ylabel: str
    runner: str
    factors: dict
    x_factor: str
    series_factor: str | None
    metric: str
    seeds: int
    quick_seeds: int
    quick_factors: dict = field(default_factory=dict)
    fixed: dict = field(default_factory=dict)
    quick_fixed: dict = field(default_factory=dict)
    reported: str = ""
    kind: str = "bar"
    shape_check: Callable | None = None
    extra_metrics: tuple = ()


def _key(config: dict, seed: int) -> str:
    return json.dumps({"config": config, "seed": seed}, sort_keys=True)


def trial_grid(spec: ExperimentSpec, quick: bool) -> list[tuple[dict, int]]:
    factors = {**spec.factors, **(spec.quick_factors if quick else {})}
    fixed = {**spec.fixed, **(spec.quick_fixed if quick else {})}
    names = list(factors)
    n_seeds = spec.quick_seeds if quick else spec.seeds
    grid = []
    for levels in itertools.product(*(factors[n] for n in names)):
        config = {**fixed, **dict(zip(names, levels, strict=True))}
        grid += [(config, seed) for seed in range(1, n_seeds + 1)]
    return grid


def _run_trial(job: tuple[str, dict, int]) -> tuple[dict, int, dict]:
    runner, config, seed = job
    module, func = runner.split(":")
    t0 = time.monotonic()
    try:
        result = dict(getattr(importlib.import_module(module), func)(dict(config), seed))
        result.setdefault("error", "")
    except Exception as e:  # noqa: BLE001 - a failed trial is recorded, not fatal
        result = {"error": f"{type(e).__name__}: {e}"}
    result["trial_seconds"] = time.monotonic() - t0
    return config, seed, result


def run_trials(spec: ExperimentSpec, out: Path, quick: bool, jobs: int,
               progress=sys.stderr, grid: list[tuple[dict, int]] | None = None) -> list[dict]:
    """Run every trial not yet in runs.jsonl; return all rows (config + seed + results).

    ``grid`` (default: the spec's `trial_grid`) gives the (config, seed) trials in the order
    they are to run, e.g. seed by seed so that an interrupted run leaves complete pairs."""
    out.mkdir(parents=True, exist_ok=True)
    log = out / "runs.jsonl"
    done: dict[str, dict] = {}
    if log.is_file():
        for line in log.read_text().splitlines():
            try:
                row = json.loads(line)
                done[_key(row["config"], row["seed"])] = row
            except (ValueError, KeyError):
                continue  # a line cut by an interrupted run
    grid = trial_grid(spec, quick) if grid is None else grid
    todo = [(spec.runner, c, s) for c, s in grid if _key(c, s) not in done]
    print(f"[{spec.name}] {len(grid)} trials, {len(grid) - len(todo)} already done, "
          f"{len(todo)} to run on {jobs} worker(s)", file=progress, flush=True)
    if todo:
        ctx = mp.get_context("spawn")  # fresh interpreters: no inherited ROS or RNG state
        with open(log, "a") as f, ctx.Pool(processes=max(1, jobs)) as pool:
            for i, (config, seed, result) in enumerate(pool.imap_unordered(_run_trial, todo), 1):
                row = {"config": config, "seed": seed, "result": result}
                f.write(json.dumps(row) + "\n")
                f.flush()
                done[_key(config, seed)] = row
                status = result.get("error") or f"{spec.metric}={result.get(spec.metric)}"
                print(f"[{spec.name}] {i}/{len(todo)} {config} seed {seed}: {status}",
                      file=progress, flush=True)
    return [done[_key(c, s)] for c, s in grid if _key(c, s) in done]


def write_csv(rows: list[dict], path: Path) -> None:
    config_keys = sorted({k for r in rows for k in r["config"]})
    result_keys = sorted({k for r in rows for k, v in r["result"].items()
                          if not isinstance(v, dict | list)})
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(config_keys + ["seed"] + result_keys)
        for r in rows:
            w.writerow([r["config"].get(k, "") for k in config_keys] + [r["seed"]]
                       + [r["result"].get(k, "") for k in result_keys])


def aggregate(rows: list[dict], spec: ExperimentSpec) -> tuple[list, dict]:
    """x levels and {series: (means, stds, samples)} of the metric over successful trials."""
    xs = sorted({r["config"][spec.x_factor] for r in rows}, key=lambda v: (str(type(v)), v))
    series_levels = sorted({r["config"][spec.series_factor] for r in rows}) \
        if spec.series_factor else ["all"]
    out = {}
    for s in series_levels:
        means, stds, samples = [], [], []
        for x in xs:
            vals = [float(r["result"][spec.metric]) for r in rows
                    if r["config"][spec.x_factor] == x
                    and (spec.series_factor is None or r["config"][spec.series_factor] == s)
                    and not r["result"].get("error")
                    and isinstance(r["result"].get(spec.metric), int | float)
                    and math.isfinite(float(r["result"][spec.metric]))]
            samples.append(vals)
            means.append(float(np.mean(vals)) if vals else math.nan)
            stds.append(float(np.std(vals, ddof=1)) if len(vals) > 1 else math.nan)
        out[str(s)] = (means, stds, samples)
    return xs, out


def compare(a: list[float], b: list[float]) -> dict:
    """Welch's t-test and Mann-Whitney U of two samples (two-sided)."""
    from scipy import stats

    if len(a) < 2 or len(b) < 2:
        return {"n": (len(a), len(b)), "welch_p": math.nan, "mannwhitney_p": math.nan}
    return {"n": (len(a), len(b)),
            "welch_p": float(stats.ttest_ind(a, b, equal_var=False).pvalue),
            "mannwhitney_p": float(stats.mannwhitneyu(a, b, alternative="two-sided").pvalue)}


def write_outputs(spec: ExperimentSpec, rows: list[dict], out: Path, quick: bool,
                  command: str) -> dict:
    from sar_bringup.experiments.plotting import bar_chart, line_chart

    write_csv(rows, out / "results.csv")
    xs, series = aggregate(rows, spec)
    plot_series = {k: (m, s) for k, (m, s, _) in series.items()}
    labels = [f"{x:g}" if isinstance(x, float) else str(x) for x in xs]
    png = out / f"{spec.name}.png"
    if spec.kind == "line":
        line_chart(png, [float(x) for x in xs], plot_series, spec.title, spec.xlabel, spec.ylabel)
    else:
        bar_chart(png, labels, plot_series, spec.title, spec.xlabel, spec.ylabel)
    lines = [f"# {spec.name}: {spec.title}", "",
             f"Command: `{command}`" + (" (quick mode: fewer seeds and levels)" if quick else ""),
             "", f"![{spec.name}]({png.name})", "",
             f"Metric: `{spec.metric}` ({spec.ylabel}), mean ± standard deviation over "
             f"successful trials; failed trials are counted separately.", ""]
    header = [spec.xlabel] + [f"{k} (mean ± sd, n)" for k in series]
    lines += ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for i, label in enumerate(labels):
        cells = [label]
        for m, s, samp in series.values():
            cells.append(f"{m[i]:.2f} ± {s[i]:.2f} ({len(samp[i])})" if math.isfinite(m[i])
                         else f"- ({len(samp[i])})")
        lines.append("| " + " | ".join(cells) + " |")
    for extra in spec.extra_metrics:
        _, ex_series = aggregate(rows, replace(spec, metric=extra))
        lines += ["", f"`{extra}`:", "", "| " + " | ".join([spec.xlabel] + list(ex_series))
                  + " |", "|" + "---|" * (len(ex_series) + 1)]
        for i, label in enumerate(labels):
            lines.append("| " + " | ".join([label] + [
                f"{m[i]:.2f} ± {s[i]:.2f} ({len(samp[i])})" if math.isfinite(m[i])
                else f"- ({len(samp[i])})" for m, s, samp in ex_series.values()]) + " |")
    failed = sum(1 for r in rows if r["result"].get("error"))
    lines += ["", f"Trials: {len(rows)}, failed: {failed}."]
    tests = {}
    if spec.series_factor and len(series) == 2:
        (na, (_, _, sa)), (nb, (_, _, sb)) = list(series.items())
        lines += ["", f"Significance ({na} vs {nb}, two-sided):", ""]
        for i, label in enumerate(labels):
            t = compare(sa[i], sb[i])
            tests[label] = t
            lines.append(f"- {spec.xlabel} {label}: Welch p = {t['welch_p']:.3g}, "
                         f"Mann-Whitney p = {t['mannwhitney_p']:.3g} (n = {t['n']})")
    verdict = spec.shape_check(xs, series) if spec.shape_check else None
    lines += ["", "## Against the dissertation", "", f"Reported: {spec.reported}", ""]
    if verdict is not None:
        ok, text = verdict
        lines.append(f"Shape holds: **{'yes' if ok else 'no'}** — {text}")
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    return {"png": str(png), "csv": str(out / "results.csv"), "summary": str(out / "summary.md"),
            "tests": tests, "shape_holds": verdict[0] if verdict else None}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from sar_bringup.experiments.specs import EXPERIMENTS

    parser.add_argument("name", choices=sorted(EXPERIMENTS), help="which figure")
    parser.add_argument("--quick", action="store_true", help="few seeds and levels (CI-sized)")
    parser.add_argument("--jobs", type=int, default=max(1, (mp.cpu_count() or 2)),
                        help="parallel worker processes")
    parser.add_argument("--out", default=None, help="output folder (default results/NAME)")
    parser.add_argument("--seeds", type=int, default=None,
                        help="seeds per configuration (default: the protocol's; fewer for a "
                             "partial run, which a later run with more seeds resumes)")


def main(args: argparse.Namespace) -> int:
    from sar_bringup.experiments.specs import EXPERIMENTS

    if args.jobs < 1:
        print(f"sar experiment: --jobs must be >= 1, got {args.jobs}", file=sys.stderr)
        return 2
    from sar_common.outputs import OutputPathError, check_output

    spec = EXPERIMENTS[args.name]
    seeds = getattr(args, "seeds", None)
    if seeds is not None:
        if not 1 <= seeds <= 1000:
            print(f"sar experiment: --seeds must be in 1..1000, got {seeds}", file=sys.stderr)
            return 2
        spec = replace(spec, seeds=seeds, quick_seeds=min(seeds, spec.quick_seeds))
    out = Path(args.out or f"results/{spec.name}{'_quick' if args.quick else ''}")
    try:
        check_output(out, folder=True, option="--out")
    except OutputPathError as e:
        print(f"sar experiment: {e}", file=sys.stderr)
        return 2
    t0 = time.monotonic()
    # seed by seed: an interrupted run leaves every configuration with the same seeds done
    grid = sorted(trial_grid(spec, args.quick), key=lambda trial: trial[1])
    rows = run_trials(spec, out, args.quick, args.jobs, grid=grid)
    command = "./sar experiment " + " ".join(sys.argv[2:]) if len(sys.argv) > 2 \
        else f"./sar experiment {args.name}"
    info = write_outputs(spec, rows, out, args.quick, command)
    info.update({"experiment": spec.name, "trials": len(rows),
                 "failed": sum(1 for r in rows if r["result"].get("error")),
                 "wall_seconds": round(time.monotonic() - t0, 1)})
    print(json.dumps(info))
    return 0 if rows and info["failed"] < len(rows) else 1
