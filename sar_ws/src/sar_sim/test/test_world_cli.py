"""`./sar world` and `./sar bench sim` entry points: files, exit codes, one-line errors."""

from __future__ import annotations

import json
import os

import cv2
import numpy as np
import pytest

from sar_common.cli_errors import OneLineParser
from sar_sim import bench, world_cli
from sar_sim.scenario import load_scenario


def _run(module, argv: list[str]) -> int:
    parser = OneLineParser(prog="sar x")
    module.add_arguments(parser)
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # argparse-level errors (still one line, exit 2)
        return int(e.code)
    return module.main(args)


def test_world_writes_map_scenario_and_preview(tmp_path, capsys) -> None:
    out = tmp_path / "worlds" / "d03"
    assert _run(world_cli, ["-o", str(out), "--density", "0.3", "--seed", "3", "--size", "10",
                            "--robots", "2", "--noise-pct", "10,15", "--buildings"]) == 0
    for name in ("d03.pgm", "d03.yaml", "scenario.yaml", "preview.png"):
        assert (out / name).is_file(), name
    sc = load_scenario(out / "scenario.yaml")
    assert [r.laser.noise_uniform_pct for r in sc.robots] == [10.0, 15.0]
    assert sc.world_info["density_achieved"] == pytest.approx(0.3, abs=0.01)
    assert "density_achieved" in (out / "d03.yaml").read_text()
    assert cv2.imread(str(out / "preview.png")).shape[:2] == (300, 300)
    assert "density 0.30" in capsys.readouterr().out


def test_world_from_a_map_server_map(tmp_path, shared_maps) -> None:
    out = tmp_path / "depot"
    assert _run(world_cli, ["-o", str(out), "--from-map",
                            str(shared_maps / "nav2_depot" / "depot.yaml"), "--robots", "2"]) == 0
    assert len(load_scenario(out / "scenario.yaml").robots) == 2


@pytest.mark.parametrize("argv, code", [
    (["--density", "1.5"], 2), (["--robots", "0"], 2), (["--noise-pct", "5,x"], 2),
    (["--resolution", "-0.1"], 2), (["--density", "abc"], 2),
    (["--from-map", "/nonexistent/map.yaml"], 2),
])
def test_world_bad_input_one_line(tmp_path, capsys, argv, code) -> None:
    assert _run(world_cli, ["-o", str(tmp_path / "x"), *argv]) == code
    err = capsys.readouterr().err.strip()
    assert err and "\n" not in err


def test_map_that_cannot_be_populated_is_bad_input(tmp_path, capsys) -> None:
    """A given map without room for the team is the user's input at fault: exit 2."""
    from sar_common.grid import GridMeta
    from sar_common.map_io import save_map

    solid = save_map(tmp_path / "solid.yaml", np.full((20, 20), 100, np.int8), GridMeta(0.1))
    assert _run(world_cli, ["-o", str(tmp_path / "x"), "--from-map", str(solid)]) == 2
    err = capsys.readouterr().err.strip()
    assert "footprint" in err and "\n" not in err


def test_bench_prints_json_last_line(capsys) -> None:
    assert _run(bench, ["--sim-seconds", "0.5", "--robots", "1,3", "--no-ros",
                        "--density", "0.2"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    doc = json.loads(last)
    assert set(doc["real_time_factor"]) == {"1", "3"}
    assert all(v > 0 for v in doc["real_time_factor"].values())



@pytest.mark.ros
def test_bench_ros_mode_claims_a_free_domain_with_the_run_isolation(
        tmp_path, monkeypatch, capsys, ros_domain) -> None:
    """The ROS part claims a domain of SAR_DOMAIN_RANGE as `./sar run` does, runs on the
    run's isolation environment (set before rclpy starts) and restores the caller's after."""
    import rclpy

    from sar_common import domain

    monkeypatch.setenv("SAR_DOMAIN_LOCK_DIR", str(tmp_path))
    monkeypatch.setenv("SAR_DOMAIN_RANGE", f"{ros_domain}-{ros_domain}")
    expected = domain.isolation_env(
        ros_domain, os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") or "LOCALHOST")
    before = {k: os.environ.get(k) for k in expected}
    seen = {}
    real_init = rclpy.init

    def spy_init(*args, **kwargs):
        seen["domain"] = kwargs.get("domain_id")
        seen["env"] = {k: os.environ.get(k) for k in expected}
        return real_init(*args, **kwargs)

    monkeypatch.setattr(rclpy, "init", spy_init)
    assert _run(bench, ["--sim-seconds", "0.2", "--robots", "1", "--density", "0.2",
                        "--ros-wall-seconds", "0.5"]) == 0
    doc = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert doc["ros_node"]["steps"] > 0
    assert seen["domain"] == ros_domain
    assert seen["env"] == expected
    assert {k: os.environ.get(k) for k in expected} == before   # the caller's again
    assert domain.claim_domain(ros_domain).domain_id == ros_domain   # released


def test_bench_ros_mode_with_every_domain_held_exits_2_with_one_line(
        tmp_path, monkeypatch, capsys) -> None:
    from sar_common import domain

    monkeypatch.setenv("SAR_DOMAIN_LOCK_DIR", str(tmp_path))
    monkeypatch.setenv("SAR_DOMAIN_RANGE", "57-57")
    held = domain.claim_domain()
    try:
        assert _run(bench, ["--sim-seconds", "0.2", "--robots", "1", "--density", "0.2",
                            "--ros-wall-seconds", "0.2"]) == 2
    finally:
        held.release()
    err = capsys.readouterr().err.strip()
    assert "every ROS domain in 57-57" in err and "\n" not in err
