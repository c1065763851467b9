"""``./sar bench merge --quick``: runs every method on the same pairs, last line JSON."""

from __future__ import annotations

import argparse
import json

from sar_merge import bench


def test_quick_bench_prints_table_and_json(capsys, shared_maps):
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    code = bench.main(parser.parse_args(["--quick", "--maps", str(shared_maps)]))
    assert code == 0
    lines = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(lines[-1])
    assert set(summary["methods"]) == set(bench.METHODS)
    h = summary["methods"]["hybrid"]
    # the quick set is easy: the hybrid method must merge the overlapping pairs and never
    # accept the pair without overlap
    assert h["success_overlap_ge_35"] == 1.0
    assert h["false_accept_rate"] == 0.0 and h["false_accept_no_overlap"] == 0.0
    assert h["success_real_maps"] == 1.0
    assert any("depot" in ln for ln in lines[:-1])
    assert "targets" in summary


def test_bad_arguments_exit_2(capsys):
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    assert bench.main(parser.parse_args(["--methods", "nope"])) == 2
    assert bench.main(parser.parse_args(["--trials", "0"])) == 2
    assert "sar bench merge" in capsys.readouterr().err
