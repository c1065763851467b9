"""Regression on real laser logs: the first few hundred scans of each log of
../shared/datasets/slam (Kümmerle et al. 2009 benchmark) through `./sar slam` with its defaults,
scored by the benchmark's relation metric. Skipped, with the reason, when the logs are absent
(they are not part of the repository)."""

from __future__ import annotations

import argparse

import numpy as np
import pytest

from sar_slam import bench_real, offline
from sar_slam.relations import load_relations, load_tum, relation_errors

DATASETS = bench_real.default_datasets_dir()

# name, scans of the excerpt, bound on the mean translational (m) and rotational (deg) error.
# Measured 2026-12-18: intel 0.021 m / 0.30 deg (filter alone, --backend none: 0.041 m /
# 1.32 deg), mit-csail 0.028 m / 0.78 deg (filter alone 0.038 m / 3.57 deg); the bounds are
# ~1.3-2x the former, below the latter.
EXCERPTS = [("intel", 1500, 0.032, 0.6), ("mit-csail", 400, 0.036, 1.2)]


def _run(name: str, scans: int, out, backend: str = offline.DEFAULT_BACKEND) -> dict:
    if DATASETS is None or not (DATASETS / f"{name}.mcap").is_file():
        pytest.skip(f"{name}.mcap not found (looked for ../shared/datasets/slam beside the "
                    "project root)")
    p = argparse.ArgumentParser()
    offline.add_arguments(p)
    args = p.parse_args([str(DATASETS / f"{name}.mcap"), "--out", str(out), "--quiet",
                         "--max-scans", str(scans), "--backend", backend])
    summary = offline.run(args)
    assert summary["ok"] and summary["scans"] == scans
    t, poses = load_tum(out / "trajectory.txt")
    err = relation_errors(t, poses, load_relations(DATASETS / f"{name}.relations"))
    assert err.trans.size >= 50, "the excerpt should hold many relations"
    return err.summary()


@pytest.mark.parametrize(("name", "scans", "max_trans", "max_rot"), EXCERPTS)
def test_excerpt_error_is_bounded(tmp_path, name, scans, max_trans, max_rot):
    m = _run(name, scans, tmp_path)
    assert m["trans_mean_m"] <= max_trans, m
    assert m["rot_mean_deg"] <= max_rot, m
    assert m["trans_max_m"] < 1.0, m   # never diverges


def test_metric_of_a_perfect_and_a_bent_trajectory():
    rel = np.array([[0.0, 1.0, 1.0, 0.0, 0.1], [1.0, 2.0, 1.0, 0.0, 0.0]])
    t = np.array([0.0, 1.0, 2.0])
    th1 = 0.1
    truth = np.array([[0, 0, 0], [1, 0, th1], [1 + np.cos(th1), np.sin(th1), th1]])
    ok = relation_errors(t, truth, rel)
    assert ok.trans.max() < 1e-9 and ok.rot_deg.max() < 1e-9
    bent = truth.copy()
    bent[2, 2] += np.radians(2.0)
    e = relation_errors(t, bent, rel)
    assert e.rot_deg[1] == pytest.approx(2.0) and e.trans[1] < 1e-9
    with pytest.raises(ValueError):
        relation_errors(t + 100.0, truth, rel)


def test_bench_skips_with_a_reason_without_logs(tmp_path, capsys):
    import json

    p = argparse.ArgumentParser()
    bench_real.add_arguments(p)
    assert bench_real.main(p.parse_args(["--datasets", str(tmp_path)])) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert "skipped" in lines[0] and json.loads(lines[-1])["skipped"]
