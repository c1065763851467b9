"""System tests: short missions end to end through the real ROS graph (lockstep, separate
processes), judged by the mission monitor's report."""

from __future__ import annotations

from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from sar_bringup.graph import MissionConfig  # noqa: E402
from sar_bringup.run_mission import generate_world_files, run  # noqa: E402
from sar_sim.scenario import load_scenario  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.system]


def small_mission(tmp_path: Path, seed: int, robots: int = 2, size: float = 14.0,
                  density: float = 0.25, radio_range: float = 30.0, **kw) -> MissionConfig:
    scenario_path = generate_world_files(tmp_path / "world", density=density, seed=seed,
                                         n_robots=robots, size=size, radio_range=radio_range)
    sc = load_scenario(scenario_path)
    return MissionConfig(scenario=str(scenario_path), robot_ids=[r.id for r in sc.robots],
                         out_dir=str(tmp_path / "run"),
                         victims_xy=[c for v in sc.victims for c in (v.x, v.y)], seed=seed, **kw)


def read_bag_with_rosbags(path: Path) -> dict[str, int]:
    """Decode every message of the bag with the independent rosbags library."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    counts: dict[str, int] = {}
    with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        for conn, _t, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
    return counts


def test_two_robots_find_victim_merge_and_record(tmp_path, ros_domain):
    cfg = small_mission(tmp_path, seed=3, time_limit=240.0)
    report = run(cfg, quiet=True, wall_limit=400)
    assert report["state"] == "success", report
    assert report["collisions"] == 0
    assert report["merges_accepted"] >= 1, report
    errors = report["merge_errors"]
    other = [r for r in cfg.robot_ids if r != "r1"]
    assert other and all(r in errors for r in other), errors
    for rid in other:
        assert errors[rid]["translation_error_m"] < 0.2, errors
        assert errors[rid]["rotation_error_deg"] < 3.0, errors
    for rid in cfg.robot_ids:
        assert report["robots"][rid]["ate_rmse_m"] < 0.2, report["robots"][rid]
    assert 0.0 < report["coverage"] <= 1.0
    out = Path(cfg.out_dir)
    assert (out / "report.png").is_file() and (out / "report.json").is_file()
    counts = read_bag_with_rosbags(out / "run.mcap")
    for topic in ("/clock", "/r1/scan", "/r1/odom", "/r1/map", "/r2/scan", "/ground/merged_map",
                  "/mission/status"):
        assert counts.get(topic, 0) > 0, (topic, counts)


def test_mission_survives_killed_slam_and_ground_station(tmp_path, ros_domain):
    """SIGKILL r1's SLAM and the merge node mid-mission: the launcher restarts both (a
    restarted SLAM starts a new map at the robot's odometry pose, so its frame stays the
    robot's start frame) and the mission still ends in success."""
    cfg = small_mission(tmp_path, seed=3, time_limit=300.0)
    killed: dict[str, float] = {}

    def faults(launcher, status):
        if status is None:
            return
        for label, at in (("r1/slam", 15.0), ("merge", 25.0)):
            if label not in killed and status.elapsed >= at and launcher.alive(label):
                launcher.kill(label)
                killed[label] = status.elapsed

    report = run(cfg, quiet=True, wall_limit=500, faults=faults)
    assert set(killed) == {"r1/slam", "merge"}, killed
    restarted = {label for label, _n in report["restarts"]}
    assert {"r1/slam", "merge"} <= restarted, report["restarts"]
    assert report["state"] == "success", report


def test_single_process_mission(tmp_path, ros_domain):
    """All nodes in one process on a MultiThreadedExecutor reach the victim too."""
    cfg = small_mission(tmp_path, seed=1, robots=1, size=10.0, density=0.1, time_limit=60.0,
                        record=False)
    report = run(cfg, single_process=True, quiet=True, wall_limit=180)
    assert report["state"] == "success", report
    assert report["robots"]["r1"]["path_length_m"] > 1.0
