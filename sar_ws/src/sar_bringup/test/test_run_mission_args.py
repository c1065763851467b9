"""`./sar run` argument checks that need no ROS graph: --param parsing and bad input."""

from __future__ import annotations

import argparse

import pytest

from sar_bringup.mission import run_mission
from sar_bringup.mission.run_mission import MissionInputError, parse_param_overrides


def test_param_overrides_parse_yaml_values_per_node():
    got = parse_param_overrides(["explore:input_lag=1.0", "merge:input_lag=1", "slam:particles=15",
                                 "explore:strategy=nearest_frontier", "sim:lockstep=true",
                                 "merge:robot_noise=[0.01, 0.02]"])
    assert got == {"explore": {"input_lag": 1.0, "strategy": "nearest_frontier"},
                   "merge": {"input_lag": 1, "robot_noise": [0.01, 0.02]},
                   "slam": {"particles": 15}, "sim": {"lockstep": True}}


@pytest.mark.parametrize("item, text", [("explore:input_lag", "NODE:NAME=VALUE"),
                                        ("input_lag=1", "NODE:NAME=VALUE"),
                                        ("planner:x=1", "unknown node"),
                                        ("explore:x=", "NODE:NAME=VALUE"),
                                        ("explore:x={a: 1}", "not a parameter value"),
                                        ("explore:x=[1, 2", "not a YAML value")])
def test_bad_param_overrides_are_refused(item, text):
    with pytest.raises(MissionInputError, match=text):
        parse_param_overrides([item])


def test_main_exits_2_with_one_line_on_a_bad_param(tmp_path, capsys):
    parser = argparse.ArgumentParser()
    run_mission.add_arguments(parser)
    args = parser.parse_args(["--param", "nobody:x=1", "--out", str(tmp_path / "run")])
    assert run_mission.main(args) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown node" in err[0]
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("item, text", [
    ("slam:particles=abc", "particles is an integer, got a string"),
    ("slam:particles=1.5", "particles is an integer, got a double"),
    ("sim:lockstep=1", "lockstep is a bool, got an integer"),
    ("explore:input_lag=true", "input_lag is a double, got a bool"),
    ("slam:laser_pose=[0, x, 0]", "laser_pose is a double array"),
    ("slam:no_such_param=1", "slam declares no parameter 'no_such_param'"),
    ("radio_relay:latency=fast", "latency is a double, got a string"),
    ("sim:lockstep_consumers=abc", "lockstep_consumers is a list"),
])
def test_param_overrides_are_checked_against_the_declared_parameters(item, text):
    """Issue 16, finding 4: name and type checked before anything starts (an int for a double
    is fine, as rclpy widens it; a bool is neither)."""
    with pytest.raises(MissionInputError, match=text.replace("[", r"\[")):
        parse_param_overrides([item])


def test_declared_types_accept_what_rclpy_accepts():
    got = parse_param_overrides(["explore:input_lag=1", "slam:laser_pose=[0, 0.1, 0]",
                                 "sim:lockstep_consumers=[/r1/slam]", "radio_relay:seed=3"])
    assert got["explore"] == {"input_lag": 1} and got["radio_relay"] == {"seed": 3}


def test_recorder_waits_for_the_relays_outputs_before_step_1():
    """The bag holds from step 1 on what a replay needs and what the relay hands the robots,
    and every one of those topics has a publisher from its node's start (the relay creates
    its destination publishers with its routes)."""
    from sar_bringup.mission.graph import MissionConfig, recorder_ready_topics
    from sar_sim.relay import RadioRelay

    cfg = MissionConfig(scenario="s.yaml", robot_ids=["r1", "r2"], out_dir="runs/x")
    ready = recorder_ready_topics(cfg)
    relay_outputs = {d for route in RadioRelay(["r1", "r2"]).routes.values() for d in route.dests}
    assert relay_outputs <= set(ready)
    assert {"/r1/global_map", "/r2/alignments", "/r1/team_goals", "/ground/r2/map"} <= set(ready)
    assert {"/r1/scan", "/r1/odom", "/r2/scan", "/r2/odom"} <= set(ready)
    assert len(ready) == len(set(ready))
