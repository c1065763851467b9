"""seed_pairs: paired tables of an experiment's runs.jsonl (censored times, ratios by seed)."""

from __future__ import annotations

import json

import pytest

from sar_bringup.experiments import seed_pairs


def _row(robots: int, strategy: str, seed: int, time: float, path: float, success: bool = True,
         redundant: float = 0.0) -> dict:
    return {"config": {"robots": robots, "strategy": strategy, "time_limit": 900.0},
            "seed": seed,
            "result": {"success": success, "time_to_victim": time if success else None,
                       "path_length_total": path, "redundant_coverage": redundant}}


def _write(tmp_path, rows: list[dict]):
    (tmp_path / "runs.jsonl").write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    return seed_pairs.load_rows(tmp_path / "runs.jsonl")


def test_ratios_are_paired_by_seed_and_timeouts_count_at_the_limit(tmp_path):
    rows = _write(tmp_path, [
        # seed 1: NF twice as slow as P alone and in the team; the team 3x faster than r1
        _row(1, "nearest_frontier", 1, 600.0, 60.0), _row(1, "percolator", 1, 300.0, 40.0),
        _row(3, "nearest_frontier", 1, 200.0, 90.0, redundant=0.3),
        _row(3, "percolator", 1, 100.0, 45.0, redundant=0.1),
        # seed 2: the lone percolator times out (900 s), its team needs 450 s (ratio 2)
        _row(1, "nearest_frontier", 2, 800.0, 80.0),
        _row(1, "percolator", 2, 0.0, 99.0, success=False),
        _row(3, "nearest_frontier", 2, 400.0, 120.0, redundant=0.5),
        _row(3, "percolator", 2, 450.0, 100.0, redundant=0.3),
    ])
    s = seed_pairs.summarise(rows)
    three = s["per_robots"][3]
    assert three["pairs_both_reached"] == 2
    assert three["path_nf_over_p_median_of_pairs"] == pytest.approx((2.0 + 1.2) / 2)
    assert three["time_nf_over_p_median_of_pairs"] == pytest.approx((2.0 + 400 / 450) / 2)
    assert three["redundant_median"]["percolator"] == pytest.approx(0.2)
    one = s["per_robots"][1]
    assert one["success"] == {"nearest_frontier": 2, "percolator": 1}
    assert one["pairs_both_reached"] == 1   # the timed-out path is no path to the victim
    assert one["time_median"]["percolator"] == pytest.approx((300.0 + 900.0) / 2)
    speed = s["speedup"]["percolator 1->3"]
    assert speed["pairs"] == 2 and speed["median_ratio"] == pytest.approx((3.0 + 2.0) / 2)
    assert speed["team_slower_seeds"] == []
    assert s["speedup"]["nearest_frontier 1->3"]["team_slower_seeds"] == []
    assert "| 3 | 2 | 2 / 2 |" in seed_pairs.markdown(s)


def test_a_team_slower_than_its_first_robot_is_named(tmp_path):
    rows = _write(tmp_path, [_row(1, "percolator", 4, 100.0, 30.0),
                             _row(3, "percolator", 4, 700.0, 600.0),
                             _row(1, "nearest_frontier", 4, 200.0, 30.0),
                             _row(3, "nearest_frontier", 4, 150.0, 90.0)])
    s = seed_pairs.summarise(rows)
    assert s["speedup"]["percolator 1->3"]["team_slower_seeds"] == [4]
    assert s["speedup"]["percolator 1->3"]["median_ratio"] == pytest.approx(100 / 700)


def test_a_broken_file_exits_non_zero_with_one_line(tmp_path, capsys):
    (tmp_path / "runs.jsonl").write_text('{"config": {"robots": 1}}\n')
    assert seed_pairs.main([str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "runs.jsonl:1" in err
    assert seed_pairs.main([str(tmp_path / "missing")]) == 2


def test_groups_by_density_and_compares_merge_flags(tmp_path):
    """Fig. 5.26 pairs strategies per density; fig. 5.21 merging on/off (booleans) per team."""
    def row(density, merge, seed, time, path):
        return {"config": {"robots": 2, "density": density, "merge": merge,
                           "strategy": "percolator", "time_limit": 900.0}, "seed": seed,
                "result": {"success": True, "time_to_victim": time, "path_length_total": path}}
    (tmp_path / "runs.jsonl").write_text("\n".join(json.dumps(r) for r in [
        row(0.5, False, 1, 300.0, 90.0), row(0.5, True, 1, 100.0, 45.0),
        row(0.25, False, 1, 200.0, 40.0), row(0.25, True, 1, 200.0, 80.0)]) + "\n")
    rows = seed_pairs.load_rows(tmp_path / "runs.jsonl", "density", "merge")
    s = seed_pairs.summarise(rows, "density", ("false", "true"))
    assert s["speedup"] == {}     # no team speed-up unless the rows are team sizes
    assert s["per_density"][0.5]["time_no_merge_over_merge_median_of_pairs"] == pytest.approx(3)
    assert s["per_density"][0.25]["path_no_merge_over_merge_median_of_pairs"] == \
        pytest.approx(0.5)
    md = seed_pairs.markdown(s, "density", ("false", "true"))
    assert md.startswith("| density |") and "| 0.5 | 1 | 1 / 1 |" in md
    assert seed_pairs.main([str(tmp_path), "--group", "density", "--arm", "merge",
                            "--arms", "false,true"]) == 0


def test_unknown_keys_and_arms_exit_non_zero_with_one_line(tmp_path, capsys):
    _write(tmp_path, [_row(1, "percolator", 1, 100.0, 30.0)])
    assert seed_pairs.main([str(tmp_path), "--group", "density"]) == 2
    assert "density" in capsys.readouterr().err
    assert seed_pairs.main([str(tmp_path), "--arms", "percolator"]) == 2
    assert seed_pairs.main([str(tmp_path), "--arms", "a,b"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("seed_pairs: ") for line in err)
