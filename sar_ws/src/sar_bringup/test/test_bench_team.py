"""`./sar bench team` and its paired statistics (censored times, paired ratios, Wilcoxon)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from sar_bringup.experiments import bench_team
from sar_bringup.experiments.paired import censored_times, paired_ratio, paired_wilcoxon


def test_censored_times_put_timeouts_at_the_limit():
    t = censored_times([12.0, math.nan, 700.0, 30.0], [True, False, True, False], 600.0)
    np.testing.assert_allclose(t, [12.0, 600.0, 600.0, 600.0])
    with pytest.raises(ValueError):
        censored_times([1.0], [True, False], 600.0)
    with pytest.raises(ValueError):
        censored_times([1.0], [True], 0.0)


def test_paired_ratio_is_the_median_of_per_pair_ratios():
    solo = [300.0, 200.0, 600.0, 600.0, 90.0]
    team = [100.0, 100.0, 150.0, 600.0, 90.0]
    r = paired_ratio(solo, team, [False, False, True, True, False],
                     [False, False, False, True, False])
    # the pair where both timed out is left out; the censored solo time gives a bound (4.0)
    assert r["n"] == 5 and r["n_used"] == 4 and r["both_censored"] == 1
    assert r["one_censored"] == 1
    assert r["ratios"] == pytest.approx([3.0, 2.0, 4.0, 1.0])
    assert r["median_ratio"] == pytest.approx(2.5)
    assert r["ratio_of_medians"] == pytest.approx(np.median([300, 200, 600, 90])
                                                  / np.median([100, 100, 150, 90]))


def test_paired_ratio_without_usable_pairs_is_nan():
    r = paired_ratio([600.0], [600.0], [True], [True])
    assert r["n_used"] == 0 and math.isnan(r["median_ratio"]) and math.isnan(
        r["ratio_of_medians"])
    with pytest.raises(ValueError):
        paired_ratio([1.0, 2.0], [1.0], [False, False], [False])


def test_wilcoxon_finds_a_consistent_difference_and_none_in_noise():
    rng = np.random.default_rng(3)
    base = rng.uniform(50, 300, 20)
    slower = base * 2.0 + rng.uniform(0, 5, 20)
    no = [False] * 20
    strong = paired_wilcoxon(slower, base, no, no)
    assert strong["n_used"] == 20 and strong["p"] < 1e-4
    # the exact two-sided p of 20 positive differences is 2 / 2**20
    assert strong["p"] == pytest.approx(2.0 / 2 ** 20)
    noise = paired_wilcoxon(base + rng.normal(0, 1, 20), base, no, no)
    assert noise["p"] > 0.01
    # both censored: left out; equal: zero differences dropped; none left: NaN
    empty = paired_wilcoxon([600.0, 40.0], [600.0, 40.0], [True, False], [True, False])
    assert empty["n_used"] == 0 and math.isnan(empty["p"])


def test_wilcoxon_counts_one_sided_censoring_at_the_limit():
    # 6 pairs, the team always faster; two lone robots timed out (times at the limit)
    solo = [600.0, 400.0, 600.0, 350.0, 500.0, 450.0]
    team = [100.0, 120.0, 90.0, 150.0, 110.0, 95.0]
    res = paired_wilcoxon(solo, team, [True, False, True, False, False, False], [False] * 6)
    assert res["n_used"] == 6 and res["p"] == pytest.approx(2.0 / 2 ** 6)


def test_grid_pairs_team_sizes_on_one_scenario(tmp_path):
    fams = [bench_team.FAMILIES["rubble_0.5"], bench_team.FAMILIES["willow_garage"]]
    grid = bench_team.trial_grid(fams, [1, 2], [1, 3], ["percolator", "nearest_frontier"],
                                 [], {"time_limit": 60.0}, tmp_path)
    assert len(grid) == 2 * 2 * 2 * 2
    assert all(c["scenario_robots"] == 3 for c, _ in grid)
    assert [s for _, s in grid[:8]] == [1] * 8          # seed by seed
    maps = [c for c, _ in grid if c["family"] == "willow_garage"]
    assert all(c["map_yaml"] == "willow_garage/willow_window.yaml"
               and c["maps_dir"] == str(tmp_path) for c in maps)
    # the vendored maps: no folder recorded (rows carry no machine's paths)
    grid = bench_team.trial_grid(fams, [1], [1, 3], ["percolator"], [], {})
    assert all("maps_dir" not in c and "from_map" not in c for c, _ in grid)


def test_lone_robot_takes_the_team_starts_in_turn():
    """--lone-start rotate: seed s's lone robot starts from team start ((s - 1) mod 3) + 1,
    recorded as swap_start only when that is not the first (so such a row is the same in
    both modes); teams always keep their own starts; 'first' never swaps."""
    fam = [bench_team.FAMILIES["rubble_0.5"]]
    grid = bench_team.trial_grid(fam, [1, 2, 3, 4], [1, 3], ["percolator"], [], {})
    lone = {s: c.get("swap_start", 1) for c, s in grid if c["robots"] == 1}
    assert lone == {1: 1, 2: 2, 3: 3, 4: 1}
    assert all("swap_start" not in c for c, _ in grid if c["robots"] == 3)
    first = bench_team.trial_grid(fam, [1, 2, 3], [1, 3], ["percolator"], [], {},
                                  lone="first")
    assert all("swap_start" not in c for c, _ in first)
    assert [c for c, s in first if s == 1] == [c for c, s in grid if s == 1]
    # --report-only takes a recorded row only if its robots started so
    row = {"config": {"robots": 1}, "seed": 2}
    assert not bench_team.starts_as_grid(row, 3, "rotate")
    assert bench_team.starts_as_grid(row, 3, "first")
    row["config"]["swap_start"] = 2
    assert bench_team.starts_as_grid(row, 3, "rotate")
    assert not bench_team.starts_as_grid(row, 3, "first")
    assert bench_team.starts_as_grid({"config": {"robots": 3}, "seed": 2}, 3, "rotate")



def test_lone_start_all_runs_every_start_and_pairs_their_mean():
    """--lone-start all: a lone mission from each team start per seed (the first start's row
    the same as in the other modes); the seed's lone time in the pairs is the mean over its
    starts, censored when one of them timed out (counted at the limit)."""
    fam = [bench_team.FAMILIES["rubble_0.5"]]
    grid = bench_team.trial_grid(fam, [1, 2], [1, 3], ["percolator"], [], {}, lone="all")
    lone = sorted((s, c.get("swap_start", 1)) for c, s in grid if c["robots"] == 1)
    assert lone == [(1, 1), (1, 2), (1, 3), (2, 1), (2, 2), (2, 3)]
    assert sum(c["robots"] == 3 for c, _ in grid) == 2
    rotate = bench_team.trial_grid(fam, [1, 2], [1, 3], ["percolator"], [], {})
    assert all(item in grid for item in rotate)
    assert all(bench_team.starts_as_grid({"config": {"robots": 1, "swap_start": k},
                                          "seed": 2}, 3, "all") for k in (1, 2, 3))
    rows = []
    for k, t in ((1, 100.0), (2, 200.0), (3, 600.0)):      # seed 1: mean 300 s
        rows.append(_row("rubble_0.5", 1, "percolator", 1, t))
        rows[-1]["config"]["swap_start"] = k
    for k, (t, ok) in ((1, (90.0, True)), (2, (math.nan, False)), (3, (510.0, True))):
        rows.append(_row("rubble_0.5", 1, "percolator", 2, t, ok=ok))  # (90 + 600 + 510) / 3
        rows[-1]["config"]["swap_start"] = k
    rows += [_row("rubble_0.5", 3, "percolator", 1, 100.0),
             _row("rubble_0.5", 3, "percolator", 2, 100.0)]
    pairs = bench_team.pair_table(rows, 600.0, [1, 3])
    team = next(p for p in pairs if p["comparison"] == "1 vs 3 robots")
    assert team["n_used"] == 2 and team["one_censored"] == 1
    assert team["median_ratio"] == pytest.approx((3.0 + 4.0) / 2)
    cell = next(c for c in bench_team.cell_table(rows, 600.0) if c["robots"] == 1)
    assert cell["n"] == 6

def test_swap_start_puts_the_first_robot_on_another_start(tmp_path):
    """A lone mission with swap_start k starts robot r1 where the scenario's r<k> starts;
    nothing else of the world changes; a bad k is one clear error."""
    from sar_bringup.mission_core import CoreMissionError, core_mission_from_config

    base = {"robots": 1, "scenario_robots": 3, "size": 10.0, "density": 0.3,
            "time_limit": 5.0, "particles": 2}
    plain = core_mission_from_config(base, 4, tmp_path / "a")
    swapped = core_mission_from_config({**base, "swap_start": 3}, 4, tmp_path / "b")
    a, b = plain.scenario, swapped.scenario
    assert (b.robot("r1").x, b.robot("r1").y, b.robot("r1").yaw) == (
        a.robot("r3").x, a.robot("r3").y, a.robot("r3").yaw)
    assert (b.robot("r3").x, b.robot("r3").y) == (a.robot("r1").x, a.robot("r1").y)
    assert b.robot("r2") == a.robot("r2") and b.victims == a.victims
    assert np.array_equal(b.world.occupied, a.world.occupied)
    for bad in (4, 0, "2", 1.5):
        with pytest.raises(CoreMissionError, match="swap_start"):
            core_mission_from_config({**base, "swap_start": bad}, 4, tmp_path / "c")


def test_radio_config_lays_radio_parameters_over_the_scenario(tmp_path):
    """A mission config's ``radio`` reaches the mission's link model (multi-hop relaying);
    an unknown or bad radio parameter is one clear error."""
    from sar_bringup.mission_core import CoreMissionError, core_mission_from_config

    base = {"robots": 3, "size": 10.0, "density": 0.3, "time_limit": 5.0, "particles": 2,
            "comm": "radio"}
    plain = core_mission_from_config(base, 4, tmp_path / "a")
    relayed = core_mission_from_config({**base, "radio": {"multi_hop": True}}, 4, tmp_path / "b")
    assert not plain.scenario.radio.get("multi_hop")
    assert relayed.scenario.radio["multi_hop"] is True
    assert relayed.scenario.radio["range_m"] == plain.scenario.radio["range_m"]
    assert relayed.radio_params.multi_hop and not plain.radio_params.multi_hop
    for bad in ({"hops": 2}, {"range_m": -1.0}, "multi_hop"):
        with pytest.raises(CoreMissionError, match="radio"):
            core_mission_from_config({**base, "radio": bad}, 4, tmp_path / "c")


def test_grid_takes_the_coordination_modes_the_explorer_declares(monkeypatch, tmp_path):
    from sar_explore import explorer_config

    monkeypatch.setattr(explorer_config, "COORDINATION_MODES", ("utility_reduction", "auction"))
    modes = bench_team.coordination_modes()
    assert modes == ["utility_reduction", "auction"]
    grid = bench_team.trial_grid([bench_team.FAMILIES["rubble_0.3"]], [1], [1, 3],
                                 ["percolator"], modes, {}, tmp_path)
    # a lone robot runs once, the team once per mode
    assert [(c["robots"], c.get("coordination")) for c, _ in grid] == [
        (1, None), (3, "utility_reduction"), (3, "auction")]


def test_explore_overrides_are_typed_checked_and_reach_the_mission(monkeypatch):
    assert bench_team.explore_overrides(["team_search=true", "cost_weight=20",
                                         "max_recoveries=3"]) == {
        "team_search": True, "cost_weight": 20.0, "max_recoveries": 3}
    for bad in ("team_search", "no_such=1", "team_search=maybe", "cost_weight=x",
                "coordination=assignment"):
        with pytest.raises(bench_team.BenchInputError):
            bench_team.explore_overrides([bad])
    seen = {}

    def fake(mission, seed):
        seen.update(mission)
        return {}

    import sar_bringup.mission_core as core

    monkeypatch.setattr(core, "run_core_mission", fake)
    bench_team.run_team_trial({"family": "rubble_0.5", "robots": 3, "coordination":
                               "assignment", "explore": {"team_search": True}}, 1)
    assert seen["overrides"]["explore"] == {"team_search": True, "coordination": "assignment"}
    assert "explore" not in seen and "family" not in seen


def test_radio_overrides_are_typed_checked_and_need_the_radio(tmp_path):
    assert bench_team.radio_overrides(["multi_hop=true", "range_m=12"]) == {
        "multi_hop": True, "range_m": 12.0}
    for bad in ("multi_hop", "hops=2", "multi_hop=maybe", "range_m=x", "range_m=-3"):
        with pytest.raises(bench_team.BenchInputError, match="--radio"):
            bench_team.radio_overrides([bad])
    from sar_bringup.cli import main as sar

    # with unlimited communication there is no radio to set: one line, nothing written
    rc = sar(["bench", "team", "--families", "rubble_0.3", "--seeds", "1", "--radio",
              "multi_hop=true", "--out", str(tmp_path / "b")])
    assert rc == 2 and not (tmp_path / "b").exists()


def test_relay_overrides_reach_the_relay_node_and_are_checked(tmp_path, monkeypatch):
    assert bench_team.relay_overrides(["store_and_forward=true"]) == {"store_and_forward": True}
    for bad in ("unlimited=true", "store_and_forward=yes", "latency=-1",
                "store_and_forward=true"):
        items = [bad] + (["latency=0.5"] if bad == "store_and_forward=true" else [])
        with pytest.raises(bench_team.BenchInputError, match="--relay"):
            bench_team.relay_overrides(items)
    seen = {}
    import sar_bringup.mission_core as core

    monkeypatch.setattr(core, "run_core_mission", lambda m, s: seen.update(m) or {})
    bench_team.run_team_trial({"family": "rubble_0.5", "robots": 3, "comm": "radio",
                               "relay": {"store_and_forward": True}}, 1)
    assert seen["overrides"]["radio_relay"] == {"store_and_forward": True}
    assert "relay" not in seen
    from sar_bringup.cli import main as sar

    rc = sar(["bench", "team", "--families", "rubble_0.3", "--seeds", "1", "--relay",
              "store_and_forward=true", "--out", str(tmp_path / "b")])
    assert rc == 2 and not (tmp_path / "b").exists()


def test_vendored_maps_of_every_map_family_exist():
    from sar_merge.bench import default_maps_dir

    root = default_maps_dir()
    for fam in bench_team.FAMILIES.values():
        if fam.map_yaml:
            assert (root / fam.map_yaml).is_file(), fam.name


def test_bench_team_end_to_end_one_family_one_seed(tmp_path, capsys):
    """The whole command on one small family, one seed, a short limit: 1 and 3 robots x 2
    strategies on one world, every output file, last line JSON."""
    from sar_bringup.cli import main as sar

    out = tmp_path / "bench"
    # one coordination mode (the baseline), so the team runs once per strategy
    rc = sar(["bench", "team", "--families", "rubble_0.3", "--seeds", "1", "--size", "10",
              "--time-limit", "8", "--particles", "3", "--coordination", "utility_reduction",
              "--out", str(out)])
    printed = capsys.readouterr().out.strip().splitlines()
    assert rc == 0
    info = json.loads(printed[-1])
    assert info["benchmark"] == "team" and info["missions"] == 4 and info["errors"] == 0
    assert "3 particles" in info["slam"]
    for name in ("runs.jsonl", "missions.csv", "cells.csv", "pairs.csv", "summary.md",
                 "run.json"):
        assert (out / name).is_file(), name
    missions = list(csv.DictReader(open(out / "missions.csv")))
    assert sorted((m["robots"], m["strategy"]) for m in missions) == [
        ("1", "nearest_frontier"), ("1", "percolator"), ("3", "nearest_frontier"),
        ("3", "percolator")]
    # one world for all four: same achieved density; a lone robot has no redundancy
    assert len({m["density_achieved"] for m in missions}) == 1
    assert all(float(m["redundant_coverage"]) == 0.0 for m in missions if m["robots"] == "1")
    assert all(float(m["to_victim_time"]) >= 0.0 and m["commit"] for m in missions)
    assert all(0 <= c["timeouts_victim_seen"] <= c["n"] for c in info["cells"])
    assert {(c["robots"], c["strategy"]) for c in info["cells"]} == {
        (1, "nearest_frontier"), (1, "percolator"), (3, "nearest_frontier"), (3, "percolator")}
    assert {p["comparison"] for p in info["pairs"]} == {
        "1 vs 3 robots", "nearest_frontier vs percolator"}
    summary = (out / "summary.md").read_text()
    assert "Missions by the commit" in summary and "./sar bench team" in summary
    assert sum(info["mission_commits"].values()) == 4
    # resumable: a second start runs nothing new
    # one coordination mode (the baseline), so the team runs once per strategy
    rc = sar(["bench", "team", "--families", "rubble_0.3", "--seeds", "1", "--size", "10",
              "--time-limit", "8", "--particles", "3", "--coordination", "utility_reduction",
              "--out", str(out)])
    assert rc == 0
    assert len(Path(out / "runs.jsonl").read_text().splitlines()) == 4
    # --report-only on a wider grid runs nothing and tables what is there
    rc = sar(["bench", "team", "--families", "rubble_0.3,rubble_0.5", "--seeds", "2",
              "--size", "10", "--time-limit", "8", "--particles", "3", "--out", str(out),
              "--report-only"])
    info = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rc == 0 and info["missions"] == 4 and info["report_only"]
    assert len(Path(out / "runs.jsonl").read_text().splitlines()) == 4


def _row(family, robots, strategy, seed, t, ok=True, red=0.0):
    return {"config": {"family": family, "robots": robots, "strategy": strategy},
            "seed": seed, "result": {"success": ok, "time_to_victim": t if ok else math.nan,
                                     "path_length_total": 1.0, "redundant_coverage": red}}


def test_pairs_per_family_and_pooled_over_families():
    rows = []
    for fam, k in (("rubble_0.5", 2.0), ("willow_garage", 4.0)):
        for seed in (1, 2, 3):
            for strategy, slow in (("percolator", 1.0), ("nearest_frontier", 1.5)):
                rows.append(_row(fam, 1, strategy, seed, 100.0 * seed * slow))
                rows.append(_row(fam, 3, strategy, seed, 100.0 * seed * slow / k, red=0.3))
    rows.append(_row("willow_garage", 1, "percolator", 4, math.nan, ok=False))   # unpaired
    pairs = bench_team.pair_table(rows, 600.0, [1, 3])
    team = {(p["family"], p["strategy"]): p for p in pairs if p["comparison"] == "1 vs 3 robots"}
    assert team[("rubble_0.5", "percolator")]["median_ratio"] == pytest.approx(2.0)
    assert team[("willow_garage", "percolator")]["median_ratio"] == pytest.approx(4.0)
    pooled = team[(bench_team.POOLED, "percolator")]
    assert pooled["n_used"] == 6 and pooled["median_ratio"] == pytest.approx(3.0)
    assert pooled["wilcoxon_p"] < 0.05        # six pairs, all one way (a tie: normal approx.)
    strat = [p for p in pairs if p["comparison"] == "nearest_frontier vs percolator"
             and p["family"] == bench_team.POOLED]
    assert {p["robots"] for p in strat} == {1, 3}
    assert all(p["median_ratio"] == pytest.approx(1.5) for p in strat)
    cells = bench_team.cell_table(rows, 600.0)
    verdicts = bench_team.target_verdicts(cells, pairs, [1, 3])
    assert any(v.startswith("met: 3 robots") and "willow_garage, percolator" in v
               for v in verdicts)
    assert any(v.startswith("NOT met: redundant coverage") for v in verdicts)


def test_pairs_with_the_victim_in_sight_from_the_start_are_left_out():
    """A map too small to put the victim out of sight of every start (the TurtleBot3
    sandbox) finds it at the first step whatever the team or strategy: such pairs are not
    counted, a family of only such pairs gives no verdict, and its redundancy is not judged."""
    rows = []
    for seed in (1, 2, 3):
        for strategy in ("percolator", "nearest_frontier"):
            rows.append(_row("nav2_tb3_sandbox", 1, strategy, seed, 0.1))
            rows.append(_row("nav2_tb3_sandbox", 3, strategy, seed, 0.1))
            rows.append(_row("rubble_0.5", 1, strategy, seed, 300.0 * seed))
            rows.append(_row("rubble_0.5", 3, strategy, seed,
                             0.1 if seed == 1 else 100.0 * seed, red=0.3))
    pairs = bench_team.pair_table(rows, 600.0, [1, 3])
    team = {(p["family"], p["strategy"]): p for p in pairs if p["comparison"] == "1 vs 3 robots"}
    tb3 = team[("nav2_tb3_sandbox", "percolator")]
    assert tb3["n_used"] == 0 and tb3["both_at_start"] == 3
    # one side at the start is a real result: seed 1's team found it at once, r1 alone not
    rubble = team[("rubble_0.5", "percolator")]
    assert rubble["n_used"] == 3 and rubble["both_at_start"] == 0
    pooled = team[(bench_team.POOLED, "percolator")]
    assert pooled["n_used"] == 3 and pooled["both_at_start"] == 3
    cells = bench_team.cell_table(rows, 600.0)
    assert {c["found_at_start"] for c in cells if c["family"] == "nav2_tb3_sandbox"} == {3}
    verdicts = bench_team.target_verdicts(cells, pairs, [1, 3])
    tb3_lines = [v for v in verdicts if "nav2_tb3_sandbox" in v]
    assert tb3_lines and all(v.startswith("n/a:") for v in tb3_lines)
    assert not any("redundant" in v for v in tb3_lines)
