"""The default 3-robot radio mission is reproducible: the ROS graph run twice with one seed gives
the same report and the same trajectories, and the experiments' in-process runner
(sar_bringup.mission_core, the same components on an in-memory bus) gives that mission too.

The world is `./sar run`'s default (25 m, density 0.5, 3 robots, radio range 10 m, seed 1);
the time limit is cut to TIME_LIMIT s of sim time, which still covers radio hand-overs (links
that drop and come back), accepted ground-station merges and relayed team goals (each is
checked below). The default mission forked at r1's command of 58.5 s before the exact
distance transform was made repeatable (sar_common.distance).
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

SEED = 1
TIME_LIMIT = 70.0
REPORT_KEYS = ("state", "sim_time_s", "time_to_victim_s", "reached_by", "total_path_length_m",
               "coverage", "redundant_coverage", "collisions", "merges_accepted",
               "merges_rejected")


def _read(bag: Path, topics: list[str]) -> dict[str, list]:
    from rclpy.serialization import deserialize_message

    from sar_common.bag import BagReader, import_message_type

    out: dict[str, list] = {t: [] for t in topics}
    for m in BagReader(bag).read_all(topics):
        out[m.topic].append(deserialize_message(m.data, import_message_type(m.type)))
    return out


def _truth(msgs: list) -> dict[int, tuple[float, float, float, float]]:
    """Ground truth by stamp (ns) up to the time limit (the simulator steps on until it is
    stopped): x, y and the quaternion's z, w."""
    out = {}
    for o in msgs:
        ns = o.header.stamp.sec * 1_000_000_000 + o.header.stamp.nanosec
        if ns <= round(TIME_LIMIT * 1e9):
            out[ns] = (o.pose.pose.position.x, o.pose.pose.position.y,
                       o.pose.pose.orientation.z, o.pose.pose.orientation.w)
    return out


def test_default_mission_repeats_and_the_runner_gives_the_same(tmp_path, ros_domain):
    scenario = generate_world_files(tmp_path / "world", density=0.5, seed=SEED, n_robots=3,
                                    size=25.0, radio_range=10.0)
    sc = load_scenario(scenario)
    ids = [r.id for r in sc.robots]
    reports, truths = [], []
    for name in ("a", "b"):
        cfg = MissionConfig(scenario=str(scenario), robot_ids=ids,
                            out_dir=str(tmp_path / name), lockstep=True, merge=True,
                            record=True, time_limit=TIME_LIMIT, seed=SEED,
                            victims_xy=[x for v in sc.victims for x in (v.x, v.y)])
        reports.append(run(cfg, quiet=True, wall_limit=600))
        assert reports[-1]["state"] in ("success", "timeout"), reports[-1]
        bag = _read(Path(cfg.out_dir) / "run.mcap",
                    [f"/{r}/ground_truth" for r in ids] + ["/sim/radio"]
                    + [f"/{r}/team_goals" for r in ids])
        truths.append({r: _truth(bag[f"/{r}/ground_truth"]) for r in ids})

    # What the shortened mission exercises.
    graphs = [(tuple(sorted(g.reachable_ground)), len(g.links)) for g in bag["/sim/radio"]]
    assert len(set(graphs)) > 1, "the radio links never changed"
    assert reports[0]["merges_accepted"] >= 1, "no merge was accepted"
    assert sum(len(bag[f"/{r}/team_goals"]) for r in ids) > 0, "no team goal was relayed"

    # The same seed twice: the same report and the same trajectories, bit for bit.
    a, b = reports
    for key in REPORT_KEYS:
        assert a.get(key) == b.get(key), (key, a.get(key), b.get(key))
    for rid in ids:
        assert a["robots"][rid]["path_length_m"] == b["robots"][rid]["path_length_m"], rid
        assert truths[0][rid] == truths[1][rid], f"{rid}'s trajectory differs between runs"
        assert len(truths[0][rid]) >= int(TIME_LIMIT / 0.1) - 2

    # The in-process runner: the same mission, step for step.
    core = CoreMission(scenario, comm="radio", merge=True, seed=SEED, time_limit=TIME_LIMIT)
    core.trace = []
    c = core.run()
    assert c["state"] == a["state"], (c["state"], a["state"])
    for rid, length in zip(ids, c["path_length_per_robot"], strict=True):
        assert math.isclose(length, a["robots"][rid]["path_length_m"], abs_tol=1e-9), rid
        rows = [row for row in core.trace if row[1] == rid]
        graph = truths[0][rid]
        compared = 0
        for ns, _, pose, *_ in rows:
            g = graph.get(ns)
            if g is None:
                continue
            compared += 1
            assert (g[0], g[1]) == (pose[0], pose[1]), (
                f"{rid}: runner and graph differ first at t={ns * 1e-9:.1f} s")
        assert compared >= len(rows) - 2, (rid, compared, len(rows))
    assert c["merges_accepted"] == a["merges_accepted"]
