"""The experiments' core runner (sar_bringup.mission_core) against the real ROS graph.

Same scenario, same seed: once through CoreMission (the nodes' cores in one process) and once
through `./sar run`'s graph (separate node processes, lockstep). Both must end the same way, at
the same sim time (within one step), with the same path lengths (within one step of travel per
robot). When they differ the failure names the first step at which the commands diverged and
the graph's lockstep warnings, which is where the cause has been every time so far.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

pytest.importorskip("rclpy")

from sar_bringup.mission.graph import MissionConfig  # noqa: E402
from sar_bringup.mission.run_mission import generate_world_files, run  # noqa: E402
from sar_bringup.mission_core import CoreMission  # noqa: E402
from sar_sim.scenario import load_scenario  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.system]

STEP = 0.1          # s, the simulator's step_dt
STEP_TRAVEL = 0.05  # m, v_max * step_dt: one step of motion of one robot


def _graph_truth(bag: Path, rid: str) -> dict[int, tuple[float, float]]:
    """Ground-truth positions of the graph run by stamp (ns)."""
    from rclpy.serialization import deserialize_message

    from sar_common.bag import BagReader, import_message_type

    out = {}
    for m in BagReader(bag).read_all([f"/{rid}/ground_truth"]):
        od = deserialize_message(m.data, import_message_type(m.type))
        ns = od.header.stamp.sec * 1_000_000_000 + od.header.stamp.nanosec
        out[ns] = (od.pose.pose.position.x, od.pose.pose.position.y)
    return out


def _diagnose(core: CoreMission, cfg: MissionConfig) -> str:
    """First step at which each robot's true pose differs, and the sim's lockstep warnings."""
    out = Path(cfg.out_dir)
    lines = []
    sim_log = out / "logs" / "sim.log"
    if sim_log.is_file():
        lines += [ln for ln in sim_log.read_text().splitlines() if "WARN" in ln][:5]
    bag = out / "run.mcap"
    if bag.is_file():
        for rid in cfg.robot_ids:
            truth = _graph_truth(bag, rid)
            rows = [row for row in core.trace if row[1] == rid]
            for k, (ns, _, pose, _est, _cmd, _map) in enumerate(rows):
                g = truth.get(ns)
                if g is not None and (g[0], g[1]) != (pose[0], pose[1]):
                    prev = rows[k - 1][4] if k else None
                    lines.append(f"{rid}: true poses differ first at t={ns * 1e-9:.1f} s "
                                 f"(core {pose[:2]}, graph {g}); the core's command of the "
                                 f"step before was {prev}")
                    break
            else:
                lines.append(f"{rid}: true poses equal at all {len(rows)} core steps")
    return "\n".join(lines)


@pytest.mark.parametrize("robots, merge, time_limit, comm", [
    (1, True, 40.0, "radio"), (2, True, 30.0, "radio"),
    (2, True, 25.0, "unlimited")])   # ./sar run --comm unlimited (fig. 5.9's setting)
def test_core_runner_matches_the_ros_graph(tmp_path, ros_domain, robots, merge, time_limit,
                                           comm):
    seed = 1
    scenario = generate_world_files(tmp_path / "world", density=0.5, seed=seed,
                                    n_robots=robots, size=12.0, radio_range=10.0)
    sc = load_scenario(scenario)
    ids = [r.id for r in sc.robots]
    core = CoreMission(scenario, strategy="percolator", comm=comm, merge=merge, seed=seed,
                       time_limit=time_limit)
    core.trace = []
    c = core.run()
    cfg = MissionConfig(scenario=str(scenario), robot_ids=ids, out_dir=str(tmp_path / "run"),
                        lockstep=True, strategy="percolator", merge=merge, comm=comm,
                        record=True,
                        time_limit=time_limit, seed=seed,
                        victims_xy=[x for v in sc.victims for x in (v.x, v.y)])
    g = run(cfg, quiet=True, wall_limit=150)
    assert g["state"] in ("success", "timeout"), g
    why = _diagnose(core, cfg)
    summary = (f"core: {c['state']} t={c['time_to_victim']} path={c['path_length_per_robot']}; "
               f"graph: {g['state']} t={g['time_to_victim_s']} "
               f"path={[g['robots'][r]['path_length_m'] for r in ids]} "
               f"late_inputs={g['late_inputs']} late_local_inputs={g['late_local_inputs']}"
               f"\n{why}")
    assert c["late_local_inputs"] == 0, summary   # the runner hands the own map over at once
    assert (c["state"] == "success") == (g["state"] == "success"), summary
    if c["success"]:
        assert abs(c["time_to_victim"] - g["time_to_victim_s"]) <= STEP + 1e-6, summary
    for rid, core_len in zip(ids, c["path_length_per_robot"], strict=True):
        graph_len = g["robots"][rid]["path_length_m"]
        assert math.isclose(core_len, graph_len, abs_tol=STEP_TRAVEL), summary
    assert c["merges_accepted"] == g["merges_accepted"], summary
