"""`./sar bench explore-slam`: bad arguments exit 2 with one line, before any mission runs;
the per-seed comparison of a larger team against the smallest."""

from __future__ import annotations

import argparse

import pytest

from sar_bringup.experiments.bench_explore_slam import _comparison, add_arguments, main


def parse(*argv: str) -> argparse.Namespace:
    p = argparse.ArgumentParser()
    add_arguments(p)
    return p.parse_args(list(argv))


@pytest.mark.parametrize("argv, needle", [
    (("--robots", "0"), "robots"),
    (("--density", "1.5"), "density"),
    (("--particles", "0"), "particles"),
    (("--explore", "cost_weight"), "NAME=VALUE"),
    (("--robots", "1,3", "--world-robots", "3"), "--same-world"),
    (("--robots", "1,3", "--same-world", "--world-robots", "2"), "largest"),
    (("--baseline", "/nonexistent/bench.json"), "cannot read"),
])
def test_bad_arguments_exit_2_with_one_line(argv, needle, capsys):
    assert main(parse(*argv)) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and len(err.splitlines()) == 1


def test_comparison_per_seed_and_on_the_mean():
    base = {"path_length_total_m": {"0": 10.0, "1": 50.0}, "path_length_total_mean_m": 30.0}
    team = {"path_length_total_m": {"0": 20.0, "1": 30.0}, "path_length_total_mean_m": 25.0}
    out = _comparison(base, team, [0, 1])
    assert out["team_shorter_count"] == 1 and out["team_mean_shorter"]
    assert out["per_seed"]["0"] == {"base_m": 10.0, "team_m": 20.0, "team_shorter": False}
