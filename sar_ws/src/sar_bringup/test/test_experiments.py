"""Every chapter-5 experiment in --quick form writes results.csv, its PNG and summary.md with
sane values; the shape checks decide correctly on hand-made series."""

from __future__ import annotations

import argparse
import csv
import io
import json
import math

import cv2
import pytest

pytest.importorskip("rclpy")  # the mission runner serializes messages

from sar_bringup.experiments import figures as experiments  # noqa: E402
from sar_bringup.experiments.specs import (  # noqa: E402
    EXPERIMENTS,
    check_fig5_9,
    check_fig5_19,
    check_fig5_22,
    run_merge_trial,
)


def _floats(row: dict, key: str) -> float:
    v = row.get(key, "")
    return float(v) if v not in ("", None) else math.nan


@pytest.mark.parametrize("name", sorted(EXPERIMENTS))
def test_quick_experiment_writes_csv_plot_and_summary(name, tmp_path, capsys):
    spec = EXPERIMENTS[name]
    out = tmp_path / name
    rc = experiments.main(argparse.Namespace(name=name, quick=True, jobs=2, out=str(out)))
    info = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rc == 0, info
    grid = experiments.trial_grid(spec, quick=True)
    assert info["trials"] == len(grid) and info["failed"] == 0, info
    with open(out / "results.csv") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(grid)
    assert all(not r["error"] for r in rows), [r["error"] for r in rows]
    png = cv2.imread(str(out / f"{name}.png"))
    assert png is not None and png.shape[0] > 100 and png.shape[1] > 100
    assert png.std() > 5, "the plot is blank"
    summary = (out / "summary.md").read_text()
    assert spec.reported in summary and "Shape holds: **" in summary
    values = [_floats(r, spec.metric) for r in rows]
    if spec.runner.endswith("run_core_mission"):
        for r in rows:
            tl = float(r["time_limit"])
            # Robots moved, never faster than v_max (0.5 m/s), and saw part of the world.
            assert 0.0 < float(r["path_length_total"]) < 0.5 * tl * int(r["robots"]) + 1e-6
            assert 0.0 < float(r["coverage"]) <= 1.0
            assert int(r["steps"]) > 0 and int(r["collisions"]) >= 0
            if r["success"] == "True":
                assert r["state"] == "success" and 0.0 < float(r["time_to_victim"]) < tl
                assert float(r["path_to_victim_total"]) == float(r["path_length_total"])
            else:
                # A timed-out mission runs to the limit and is left out of the means.
                assert r["state"] == "timeout" and abs(float(r["sim_time"]) - tl) < 0.15
                assert math.isnan(_floats(r, "path_to_victim_total"))
    else:
        assert all(0.0 <= v <= 100.0 for v in values) if spec.metric == "error_pct" else \
            all(v in (0.0, 1.0) for v in values)
        for r in rows:
            if r["accepted"] == "True":
                assert float(r["translation_error"]) >= 0.0


def test_resumed_run_keeps_finished_trials(tmp_path):
    spec = EXPERIMENTS["fig5_23"]
    rows = experiments.run_trials(spec, tmp_path, quick=True, jobs=1, progress=io.StringIO())
    before = (tmp_path / "runs.jsonl").read_text()
    log = io.StringIO()
    again = experiments.run_trials(spec, tmp_path, quick=True, jobs=1, progress=log)
    assert "0 to run" in log.getvalue()
    assert (tmp_path / "runs.jsonl").read_text() == before
    assert json.dumps([r["result"] for r in again]) == json.dumps([r["result"] for r in rows])


def test_merge_trial_is_deterministic_and_refuses_unknown_keys():
    cfg = {"density": 0.6, "overlap": 0.6, "world_cells": 140, "window_cells": 80}
    a, b = run_merge_trial(cfg, 3), run_merge_trial(cfg, 3)
    a.pop("merge_seconds"), b.pop("merge_seconds")
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert 0.0 <= a["error_pct"] <= 100.0
    with pytest.raises(ValueError, match="unknown"):
        run_merge_trial({"densty": 0.5}, 1)


def test_shape_checks_decide_both_ways():
    xs = [1, 2, 3]
    good = {"percolator": ([30.0, 20.0, 10.0], [], []),
            "nearest_frontier": ([35.0, 30.0, 21.0], [], [])}
    bad = {"percolator": ([30.0, 31.0, 32.0], [], []),
           "nearest_frontier": ([35.0, 30.0, 21.0], [], [])}
    assert check_fig5_9(xs, good)[0] and "2.10" in check_fig5_9(xs, good)[1]
    assert not check_fig5_9(xs, bad)[0]
    dens = [0.1, 0.5, 0.7, 0.9]
    assert check_fig5_19(dens, {"all": ([0.1, 0.8, 0.85, 0.2], [], [])})[0]
    assert not check_fig5_19(dens, {"all": ([1.0, 1.0, 1.0, 1.0], [], [])})[0]
    ov = [0.0, 0.3, 1.0]
    assert check_fig5_22(ov, {"all": ([100.0, 4.0, 0.5], [], [])})[0]
    assert not check_fig5_22(ov, {"all": ([100.0, 30.0, 0.5], [], [])})[0]
