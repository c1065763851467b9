"""The mission's node graph as launcher NodeSpecs: one place that knows which node runs where,
with which parameter file and overrides. Used by `./sar run`, the system tests and the
experiments, in multi-process and single-process mode alike."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from sar_bringup.mission.launcher import NodeSpec

if TYPE_CHECKING:
    from sar_sim.scenario import Scenario


def package_config(package: str, name: str) -> str | None:
    """Path of `share/<package>/config/<name>` in the install space, if it exists."""
    try:
        from ament_index_python.packages import get_package_share_directory

        path = Path(get_package_share_directory(package)) / "config" / name
    except (ImportError, LookupError, ValueError):
        return None
    return str(path) if path.is_file() else None


@dataclass
class MissionConfig:
    """Everything that decides which nodes run with which settings.

    Attributes:
        scenario: scenario YAML (world map, robots, victims, radio).
        robot_ids: the team, e.g. ["r1", "r2", "r3"].
        out_dir: where the report, node logs and the bag go.
        lockstep: simulator advances only when every consumer acknowledged the step.
        real_time_factor: pace in free-running mode (0 = as fast as possible).
        strategy: explorer strategy ("percolator", "nearest_frontier", "utility").
        merge: run the ground-station merge node.
        comm: "radio" (limited range, keypoint merging) or "unlimited" (dissertation 5.2,
            fig. 5.9: every message arrives, the maps are fused with the known start poses).
        record: record the run to out_dir/run.mcap.
        time_limit: mission time limit (s of sim time).
        seed: base seed; each node derives its own from it.
        particles: SLAM particles per robot (None: the package default).
        victims_xy: true victim positions for the report (flattened x, y).
        overrides: extra per-node parameters {"slam": {...}, "explore": {...}, ...}.
        restart: restart policy for every node except the simulator.
        foxglove_port: serve a Foxglove WebSocket on 127.0.0.1 at this port (None: off).
    """

    scenario: str
    robot_ids: list[str]
    out_dir: str
    lockstep: bool = True
    real_time_factor: float = 0.0
    strategy: str = "percolator"
    merge: bool = True
    comm: str = "radio"
    record: bool = True
    time_limit: float = 600.0
    seed: int = 0
    particles: int | None = None
    victims_xy: list[float] = field(default_factory=list)
    overrides: dict = field(default_factory=dict)
    restart: str = "on-failure"
    foxglove_port: int | None = None


def known_starts(cfg: MissionConfig, sc: Scenario) -> dict:
    """Unlimited comm: the merge node's ``known_starts`` (x, y, yaw of every robot's start in
    the scenario's world frame), else nothing."""
    if cfg.comm != "unlimited":
        return {}
    return {"known_starts": [float(v) for rid in cfg.robot_ids
                             for v in (sc.robot(rid).x, sc.robot(rid).y, sc.robot(rid).yaw)]}


def search_range(cfg: MissionConfig, sc: Scenario) -> float:
    """The monitor's ``search_range``: the longest victim sensor range of the team."""
    return float(max(sc.robot(rid).victim_range for rid in cfg.robot_ids))


# A mission is a dozen processes on a few cores: thread pools in OpenBLAS, OpenMP and OpenCV
# only add contention (their workers spin while they wait), so each node gets one thread
# unless the user's environment says otherwise.
THREAD_LIMITS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                 "OPENCV_FOR_THREADS_NUM")


def single_threaded_libraries() -> dict[str, str]:
    """Environment limiting the numeric libraries to one thread, where the user set none."""
    return {k: "1" for k in THREAD_LIMITS if k not in os.environ}


def recorder_ready_topics(cfg: MissionConfig) -> list[str]:
    """What the recorder must be recording before the lockstep simulator takes step 1 (its
    ``ready_consumers``): every robot's scan and odometry, which a replay needs from the
    first step on (`sar_slam.offline`), and every topic the radio relay publishes (robots'
    maps to the ground, merged maps, alignments, team goals; the relay creates those
    publishers with its routes), so the bag holds what each robot was handed from step 1:
    team goals are not latched, and one published before the recorder's poll found the topic
    would be missing from the bag."""
    from sar_sim.relay import relay_routes

    relayed = sorted({d for route in relay_routes(list(cfg.robot_ids)) for d in route.dests})
    return [f"/{rid}/{topic}" for rid in cfg.robot_ids for topic in ("scan", "odom")] + relayed


def lockstep_consumers(cfg: MissionConfig) -> list[str]:
    names = []
    for rid in cfg.robot_ids:
        names += [f"/{rid}/slam", f"/{rid}/explore"]
    if cfg.merge:
        names.append("/merge")
    return names


def mission_specs(cfg: MissionConfig) -> list[NodeSpec]:
    """NodeSpecs of the whole mission graph, simulator first."""
    from sar_sim.scenario import load_scenario

    scenario = load_scenario(cfg.scenario)
    # Nodes that read the ROS clock run on sim time (a /clock subscription each); SLAM and the
    # explorer read no clock (every output is stamped with its input's stamp) and the monitor
    # has its own /clock subscription, so none of them pays for a copy of every tick.
    sim_time = {"use_sim_time": True}
    logs = {"PYTHONUNBUFFERED": "1", **single_threaded_libraries()}

    def files(package: str, name: str) -> list[str]:
        f = package_config(package, name)
        return [f] if f else []

    def extra(node: str) -> dict:
        return dict(cfg.overrides.get(node, {}))

    specs = [NodeSpec(
        "sim", "sar_sim.sim_node", parameter_files=files("sar_sim", "sim.yaml"),
        parameters={"scenario": cfg.scenario, "lockstep": cfg.lockstep,
                    "real_time_factor": float(cfg.real_time_factor),
                    "lockstep_consumers": lockstep_consumers(cfg) if cfg.lockstep else [""],
                    "lockstep_radio_consumers": ["/radio_relay"] if cfg.lockstep else [""],
                    "require_ready": cfg.lockstep,
                    # the bag holds the mission from step 1 (the recorder's ready_topics)
                    "ready_consumers": ["/recorder"] if cfg.lockstep and cfg.record else [""],
                    "seed": cfg.seed, **extra("sim")},
        restart="never", env=logs)]
    specs.append(NodeSpec(
        "radio_relay", "sar_sim.radio_relay_node", parameter_files=files("sar_sim", "radio.yaml"),
        parameters={**sim_time, "robot_ids": cfg.robot_ids, "seed": cfg.seed,
                    "lockstep": cfg.lockstep, "unlimited": cfg.comm == "unlimited",
                    **extra("radio_relay")}, restart=cfg.restart,
        env=logs))
    for i, rid in enumerate(cfg.robot_ids):
        slam = {"lockstep": cfg.lockstep, "seed": cfg.seed * 100 + i, **extra("slam")}
        if cfg.particles is not None:
            slam["particles"] = int(cfg.particles)
        specs.append(NodeSpec("slam", "sar_slam.slam_node", namespace=f"/{rid}",
                              parameter_files=files("sar_slam", "slam.yaml"), parameters=slam,
                              restart=cfg.restart, env=logs))
        specs.append(NodeSpec(
            "explore", "sar_explore.explore_node", namespace=f"/{rid}",
            parameter_files=files("sar_explore", "explore.yaml"),
            parameters={"lockstep": cfg.lockstep, "strategy": cfg.strategy,
                        "robot_id": rid, "seed": cfg.seed * 100 + i, **extra("explore")},
            restart=cfg.restart, env=logs))
    if cfg.merge:
        specs.append(NodeSpec(
            "merge", "sar_merge.merge_node", parameter_files=files("sar_merge", "merge.yaml"),
            parameters={**sim_time, "robot_ids": cfg.robot_ids, "lockstep": cfg.lockstep,
                        "seed": cfg.seed, **known_starts(cfg, scenario), **extra("merge")},
            restart=cfg.restart, env=logs))
    specs.append(NodeSpec(
        "monitor", "sar_bringup.nodes.monitor_node",
        parameters={"robot_ids": cfg.robot_ids, "time_limit": float(cfg.time_limit),
                    "lockstep": cfg.lockstep,
                    "report_dir": os.path.abspath(cfg.out_dir),
                    "victims_xy": [float(v) for v in cfg.victims_xy] or [0.0],
                    "search_range": search_range(cfg, scenario)},
        restart=cfg.restart, env=logs))
    if cfg.foxglove_port is not None:
        specs.append(NodeSpec("foxglove_bridge", "sar_bringup.nodes.foxglove_bridge",
                              parameters={"use_sim_time": True, "port": int(cfg.foxglove_port)},
                              restart=cfg.restart, env=logs))
    return specs
