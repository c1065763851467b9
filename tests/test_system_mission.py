"""System tests: short missions end to end through the real ROS graph (lockstep, separate
processes), judged by the mission monitor's report."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")

from sar_bringup.mission.graph import MissionConfig  # noqa: E402
from sar_bringup.mission.run_mission import generate_world_files, run  # noqa: E402
from sar_sim.scenario import load_scenario  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.system]


def move_victim_far(scenario_path: Path) -> None:
    """Put the victim on the reachable free cell farthest from every start (clearance kept),
    so the team explores (and overlaps) before anyone can reach it."""
    from dataclasses import replace

    from sar_sim.scenario import save_scenario
    from sar_sim.world import reachable_mask

    sc = load_scenario(scenario_path)
    world = sc.world
    first = sc.robots[0]
    ok = reachable_mask(world, first.radius, first.x, first.y) & (world.clearance() > 0.6)
    rows, cols = np.nonzero(ok)
    x, y = world.meta.cell_to_world(rows, cols)
    d = np.min([np.hypot(x - r.x, y - r.y) for r in sc.robots], axis=0)
    i = int(np.argmax(d))
    victim = replace(sc.victims[0], x=float(x[i]), y=float(y[i]))
    save_scenario(scenario_path, replace(sc, victims=(victim,)))


def small_mission(tmp_path: Path, seed: int, robots: int = 2, size: float = 14.0,
                  density: float = 0.25, radio_range: float = 30.0, far_victim: bool = False,
                  **kw) -> MissionConfig:
    scenario_path = generate_world_files(tmp_path / "world", density=density, seed=seed,
                                         n_robots=robots, size=size, radio_range=radio_range)
    if far_victim:
        move_victim_far(scenario_path)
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


def test_two_robots_find_victim_and_record(tmp_path, ros_domain):
    cfg = small_mission(tmp_path, seed=3, time_limit=240.0)
    report = run(cfg, quiet=True, wall_limit=400)
    assert report["state"] == "success", report
    assert report["collisions"] == 0
    for rid in cfg.robot_ids:
        assert report["robots"][rid]["ate_rmse_m"] < 0.2, report["robots"][rid]
        assert report["robots"][rid]["path_length_m"] > 0.5
    assert 0.0 < report["coverage"] <= 1.0
    out = Path(cfg.out_dir)
    assert (out / "report.png").is_file() and (out / "report.json").is_file()
    counts = read_bag_with_rosbags(out / "run.mcap")
    for topic in ("/clock", "/r1/scan", "/r1/odom", "/r1/map", "/r2/scan", "/ground/r1/map",
                  "/mission/status", "/r1/explore/frontiers"):
        assert counts.get(topic, 0) > 0, (topic, counts)
    assert_replay_reproduces_map(out / "run.mcap", "r1", cfg.seed * 100, tmp_path / "replay")


def test_ground_station_merges_two_robots_maps(tmp_path, ros_domain):
    """No victim: the two robots explore a small field for a minute; the ground station must
    accept a merge whose transform is within 0.2 m and 3 degrees of the true start poses."""
    from dataclasses import replace

    from sar_sim.scenario import save_scenario

    cfg = small_mission(tmp_path, seed=5, size=10.0, time_limit=60.0, record=False)
    save_scenario(cfg.scenario, replace(load_scenario(cfg.scenario), victims=()))
    cfg.victims_xy = []
    report = run(cfg, quiet=True, wall_limit=300)
    assert report["state"] == "timeout", report
    assert report["merges_accepted"] >= 1, report
    errors = report["merge_errors"]
    assert "r2" in errors, errors
    assert errors["r2"]["translation_error_m"] < 0.2, errors
    assert errors["r2"]["rotation_error_deg"] < 3.0, errors


def assert_replay_reproduces_map(bag: Path, rid: str, seed: int, work: Path) -> None:
    """Run the recorded scans and odometry (up to the last published map) through the SLAM
    core offline with the node's parameter file and seed: the map must come out the same."""
    from nav_msgs.msg import OccupancyGrid, Odometry
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import LaserScan

    from sar_bringup.mission.graph import package_config
    from sar_common.bag import BagReader, BagWriter
    from sar_common.map_io import load_map
    from sar_common.messages import msg_to_grid, time_to_sec
    from sar_slam import offline

    last_map = None
    for m in BagReader(bag).messages([f"/{rid}/map"]):
        last_map = deserialize_message(m.data, OccupancyGrid)
    assert last_map is not None
    t_map = time_to_sec(last_map.header.stamp)
    work.mkdir(parents=True)
    trimmed = work / "trimmed.mcap"
    writer = BagWriter(trimmed)
    types = {f"/{rid}/scan": "sensor_msgs/msg/LaserScan", f"/{rid}/odom": "nav_msgs/msg/Odometry"}
    for topic, type_name in types.items():
        writer.add_topic(topic, type_name)
    stamps: dict[str, list[float]] = {topic: [] for topic in types}
    for m in BagReader(bag).messages(list(types)):
        kind = LaserScan if m.topic.endswith("scan") else Odometry
        stamp = time_to_sec(deserialize_message(m.data, kind).header.stamp)
        stamps[m.topic].append(stamp)
        if stamp <= t_map + 1e-9:
            writer.write(m.topic, m.data, m.log_time, m.log_time)
    writer.close()
    for topic, ts in stamps.items():   # a scan the recorder missed is a bag defect, not SLAM's
        steps = np.diff(ts)
        missing = int((steps > 1.5 * np.median(steps)).sum())
        assert missing == 0, f"{topic}: the bag misses messages after {missing} stamps"
        # and from the first step on (the simulator waits for the recorder: ready_consumers)
        assert ts[0] <= 1.5 * np.median(steps), f"{topic}: the bag starts at {ts[0]} s"
    parser = argparse.ArgumentParser()
    offline.add_arguments(parser)
    args = parser.parse_args([str(trimmed), "--out", str(work / "out"), "--scan-topic",
                              f"/{rid}/scan", "--odom-topic", f"/{rid}/odom", "--quiet",
                              "--params-file", package_config("sar_slam", "slam.yaml"),
                              "--seed", str(seed)])
    assert offline.main(args) == 0
    replayed, meta = load_map(work / "out" / "map.yaml")
    recorded, rmeta = msg_to_grid(last_map)
    # map files are trinary: compare the classes map_saver writes
    classes = np.full(recorded.shape, -1, np.int8)
    classes[(recorded >= 0) & (recorded <= 25)] = 0
    classes[recorded >= 65] = 100
    assert replayed.shape == classes.shape
    assert (meta.origin_x, meta.origin_y) == pytest.approx((rmeta.origin_x, rmeta.origin_y))
    same = float((replayed == classes).mean())
    assert same == 1.0, f"replayed map agrees on {same:.4%} of cells"


def test_mission_survives_killed_slam_station_relay_and_recorder(tmp_path, ros_domain):
    """SIGKILL r1's SLAM, the merge node, the radio relay and the recorder mid-mission: the
    launcher restarts the three nodes (a restarted SLAM starts a new map at the robot's
    odometry pose, so its frame stays the robot's start frame), the mission still ends in
    success, the report lists each restart once, and the bag the killed recorder left is
    repaired into one that the mcap library's seeking reader and rosbags both open."""
    from mcap.reader import make_reader

    cfg = small_mission(tmp_path, seed=3, time_limit=300.0)
    killed: dict[str, float] = {}
    plan = (("r1/slam", 15.0), ("merge", 25.0), ("radio_relay", 30.0), ("recorder", 35.0))

    def faults(launcher, status):
        if status is None:
            return
        for label, at in plan:
            if label not in killed and status.elapsed >= at and launcher.alive(label):
                launcher.kill(label)
                killed[label] = status.elapsed

    report = run(cfg, quiet=True, wall_limit=500, faults=faults)
    assert set(killed) == {label for label, _ in plan}, killed
    assert dict(report["restarts"]) == {"r1/slam": 1, "merge": 1, "radio_relay": 1}, \
        report["restarts"]
    assert report["state"] == "success", report
    check = report["bag_check"]
    assert check["state"] == "repaired" and check["messages"] > 0, check
    bag = Path(report["bag"])
    with open(bag, "rb") as f:
        reader = make_reader(f)
        assert reader.get_summary() is not None
        n = sum(1 for _ in reader.iter_messages())
    assert n == check["messages"]
    counts = read_bag_with_rosbags(bag)
    assert counts.get("/r1/scan", 0) > 0 and sum(counts.values()) == n
    assert Path(check["original"]).is_file()


def test_single_process_mission(tmp_path, ros_domain):
    """All nodes in one process on a MultiThreadedExecutor reach the victim too."""
    cfg = small_mission(tmp_path, seed=1, robots=1, size=10.0, density=0.1, time_limit=60.0,
                        record=False)
    report = run(cfg, single_process=True, quiet=True, wall_limit=180)
    assert report["state"] == "success", report
    assert report["robots"]["r1"]["path_length_m"] > 1.0
