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


def test_any_map_server_map_can_be_benchmarked(capsys, shared_maps, tmp_path):
    # --map: windows of a given map (here the vendored Willow Garage window) at each overlap,
    # instead of the grid; the map is cropped to its known cells first
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    willow = shared_maps / "willow_garage" / "willow_window.yaml"
    code = bench.main(parser.parse_args(["--trials", "2", "--methods", "hybrid",
                                         "--map", f"willow={willow}:120"]))
    assert code == 0
    lines = capsys.readouterr().out.strip().splitlines()
    summary = json.loads(lines[-1])
    rows = [ln for ln in lines[:-1] if ln.startswith("willow ov=")]
    assert len(rows) == len(bench.REAL_OVERLAPS)
    h = summary["methods"]["hybrid"]
    assert h["false_accept_rate"] == 0.0 and h["success_real_maps"] >= 0.5
    assert h["success_overlap_ge_35"] is None      # no generated pair ran


def test_bad_map_option_exits_2_with_one_line(capsys, tmp_path):
    parser = argparse.ArgumentParser()
    bench.add_arguments(parser)
    (tmp_path / "m.yaml").write_text("image: nope.pgm\n")
    for arg in ("nameonly", "=x.yaml", f"a={tmp_path / 'none.yaml'}", f"a={tmp_path / 'm.yaml'}",
                f"a={tmp_path / 'm.yaml'}:5"):
        assert bench.main(parser.parse_args(["--map", arg])) == 2, arg
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("sar bench merge: --map"), (arg, err)
